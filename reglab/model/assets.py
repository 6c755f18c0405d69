"""Where the MJCF models are, in a source checkout and in an installed reglab.

A wheel carries ``assets/mjcf`` inside the ``reglab`` package as ``reglab/_assets/mjcf``
(see CMakeLists.txt); a source checkout or an editable install uses the
repository's ``assets/mjcf`` directly, so an edited model takes effect at once.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

from reglab.errors import ReglabError

__all__ = ["mjcf_dir", "mjcf_path"]


def mjcf_dir() -> Path:
    """The directory holding the labs' MJCF files."""
    package = Path(__file__).resolve().parents[1]  # reglab/, this file being reglab/model/assets.py
    candidates = [package / "_assets" / "mjcf", package.parent / "assets" / "mjcf"]
    try:
        candidates.append(Path(str(importlib.resources.files("reglab") / "_assets" / "mjcf")))
    except (ModuleNotFoundError, TypeError):
        pass
    for candidate in candidates:
        if candidate.is_dir():
            return candidate
    raise ReglabError(
        "reglab's MJCF assets are missing (looked in " + ", ".join(map(str, candidates)) + "); reinstall reglab"
    )


def mjcf_path(filename: str) -> Path:
    """The full path of one MJCF file, e.g. ``mjcf_path("pendulum.xml")``; an absolute path is used as it is."""
    path = Path(filename) if Path(filename).is_absolute() else mjcf_dir() / filename
    if not path.is_file():
        raise ReglabError(f"MJCF file {filename!r} is not among reglab's assets in {path.parent}")
    return path
