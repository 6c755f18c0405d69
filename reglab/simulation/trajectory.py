"""A run's record: named numpy columns at the control samples."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from reglab.errors import ReglabError

__all__ = ["GROUPS", "Trajectory"]

#: The column groups, in the order they are listed.
GROUPS = ("state", "estimate", "reference", "input", "output", "signal", "derived")


@dataclass
class _Group:
    names: list[str]
    units: list[str]
    values: np.ndarray  # (samples, len(names))


class Trajectory:
    """Named columns of one run, one row per control sample.

    Columns are addressed as ``"time"`` (s) or ``"GROUP.NAME"`` with GROUP one of
    ``state`` (true physics state), ``estimate`` (the controller's state
    estimate), ``reference``, ``input`` (as applied, after the actuator's
    limits), ``output`` (measured, with noise), ``signal`` (whatever the
    controller reports) and ``derived`` (quantities the lab computes from the
    true state, such as energies or a constraint's violation)::

        traj["state.theta"], traj["input.torque"], traj.units["state.theta"]

    Row ``i`` holds the state and measurement at ``time[i]`` and the input the
    controller chose from them, held until ``time[i + 1]``.
    """

    def __init__(self, time: np.ndarray, groups: dict[str, _Group], sample_time: float):
        self.time = time
        self._groups = groups
        self.sample_time = sample_time

    @classmethod
    def allocate(
        cls, n_samples: int, sample_time: float, layout: Mapping[str, tuple[Sequence[str], Sequence[str]]]
    ) -> Trajectory:
        """Empty (NaN-filled) buffers for ``n_samples`` rows; ``layout`` maps group to (names, units)."""
        groups = {
            g: _Group(list(names), list(units), np.full((n_samples, len(names)), np.nan))
            for g, (names, units) in layout.items()
        }
        return cls(np.arange(n_samples) * sample_time, groups, sample_time)

    @classmethod
    def allocate_many(
        cls, count: int, n_samples: int, sample_time: float, layout: Mapping[str, tuple[Sequence[str], Sequence[str]]]
    ) -> tuple[list[Trajectory], dict[str, np.ndarray]]:
        """``count`` trajectories whose buffers are rows of one (count, n_samples, columns) block per group.

        For the lock-step engine: a sample of every member is then one assignment.  Returns the
        trajectories and the blocks ``{group: array}``.
        """
        blocks = {g: np.full((count, n_samples, len(names)), np.nan) for g, (names, _) in layout.items()}
        time = np.arange(n_samples) * sample_time
        out = []
        for j in range(count):
            groups = {g: _Group(list(names), list(units), blocks[g][j]) for g, (names, units) in layout.items()}
            out.append(cls(time.copy(), groups, sample_time))
        return out, blocks

    def truncated(self, n_rows: int) -> Trajectory:
        """The first ``n_rows`` rows (views, not copies)."""
        groups = {g: _Group(v.names, v.units, v.values[:n_rows]) for g, v in self._groups.items()}
        return Trajectory(self.time[:n_rows], groups, self.sample_time)

    def __len__(self) -> int:
        return self.time.size

    @property
    def groups(self) -> list[str]:
        return list(self._groups)

    def names(self, group: str) -> list[str]:
        return list(self._group(group).names)

    def values(self, group: str) -> np.ndarray:
        """All columns of ``group`` as one (rows, columns) array."""
        return self._group(group).values

    def _group(self, group: str) -> _Group:
        if group not in self._groups:
            raise ReglabError(f"this trajectory has no {group!r} columns; it has {', '.join(self._groups)}")
        return self._groups[group]

    def __getitem__(self, key: str) -> np.ndarray:
        if key == "time":
            return self.time
        group, _, name = key.partition(".")
        g = self._group(group)
        if name not in g.names:
            raise ReglabError(f"no column {key!r}; {group} columns are {', '.join(g.names)}")
        return g.values[:, g.names.index(name)]

    def __contains__(self, key: str) -> bool:
        group, _, name = key.partition(".")
        return key == "time" or (group in self._groups and name in self._groups[group].names)

    def keys(self) -> Iterator[str]:
        yield "time"
        for group, g in self._groups.items():
            for name in g.names:
                yield f"{group}.{name}"

    @property
    def units(self) -> dict[str, str]:
        units = {"time": "s"}
        for group, g in self._groups.items():
            for name, unit in zip(g.names, g.units, strict=True):
                units[f"{group}.{name}"] = unit
        return units

    def layout(self) -> dict[str, tuple[list[str], list[str]]]:
        """The column groups as ``{group: (names, units)}``, the shape :meth:`allocate` takes."""
        return {g: (list(v.names), list(v.units)) for g, v in self._groups.items()}

    def columns(self) -> dict[str, np.ndarray]:
        """Every column by name (views into the trajectory's arrays)."""
        return {key: self[key] for key in self.keys()}

    def save(self, path: str | Path) -> None:
        """Write every column to a ``.npz`` file (units under ``units``)."""
        arrays: dict[str, Any] = {k.replace(".", "__"): v for k, v in self.columns().items()}
        arrays["units"] = np.array([f"{k}={u}" for k, u in self.units.items()])
        np.savez(path, **arrays)
