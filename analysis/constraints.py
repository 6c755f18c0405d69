"""What MuJoCo's soft equality constraints add to a linearization: poles of the constraint's own stabilization.

The one MuJoCo-specific module of the linearization report (:mod:`reglab.analysis.report`): a soft
equality constraint (a closed kinematic loop, a weld) is not enforced exactly but pulled back by
a spring and a damper that its ``solref`` and ``solimp`` set, so a linearization of the mechanism
has the poles of that spring-damper beside the physics' own.  :func:`soft_constraint_modes` predicts
them from the model, and the report attributes matching fast poles to the constraint::

    from reglab.analysis import linear_report, soft_constraint_modes
    report = linear_report(lab.linearize("start"), constraints=soft_constraint_modes(lab.model))
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from reglab.analysis.report_text import format_complex
from reglab.analysis.structure import sorted_values

if TYPE_CHECKING:
    import mujoco

__all__ = ["ConstraintModes", "soft_constraint_modes"]


@dataclass(frozen=True)
class ConstraintModes:
    """The poles a soft MuJoCo equality constraint gives its own violation: ``r'' + d b r' + d k r = 0``."""

    name: str
    poles: tuple[complex, complex]
    description: str


def soft_constraint_modes(model: mujoco.MjModel) -> tuple[ConstraintModes, ...]:
    """The poles each active equality constraint of ``model`` gives its own violation, from solref and solimp.

    MuJoCo's constraint acceleration obeys ``a1 + d (b v + k r) = (1 - d) a0`` with, for a positive
    solref (timeconst, dampratio), ``b = 2 / (dmax timeconst)`` and ``k = d / (dmax^2 timeconst^2
    dampratio^2)`` (timeconst at least 2 timesteps unless refsafe is disabled), for a negative one
    ``b = -solref[1] / dmax`` and ``k = -solref[0] d / dmax^2``; d is solimp's dmin at zero violation.
    The violation therefore has the poles of ``s^2 + d b s + d k`` (a double pole at -1/timeconst when
    critically damped with d = dmax): about that fast, whatever the mechanism does.
    """
    import mujoco

    modes = []
    override = bool(model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_OVERRIDE)
    refsafe = not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_REFSAFE
    for i in range(model.neq):
        if not model.eq_active0[i]:
            continue
        solref = np.array(model.opt.o_solref if override else model.eq_solref[i], dtype=float)
        solimp = np.array(model.opt.o_solimp if override else model.eq_solimp[i], dtype=float)
        d, dmax = float(solimp[0]), float(solimp[1])
        if solref[0] > 0:
            timeconst = max(float(solref[0]), 2 * float(model.opt.timestep)) if refsafe else float(solref[0])
            b = 2 / (dmax * timeconst)
            k = d / (dmax**2 * timeconst**2 * solref[1] ** 2)
            what = f"solref timeconst {timeconst:g} s, dampratio {solref[1]:g}"
        else:
            b, k = -solref[1] / dmax, -solref[0] * d / dmax**2
            what = f"solref stiffness {-solref[0]:g}, damping {-solref[1]:g}"
        disc = (d * b) ** 2 - 4 * d * k
        if abs(disc) <= 1e-9 * (d * b) ** 2:
            roots = np.array([-d * b / 2, -d * b / 2], dtype=complex)
        else:
            roots = np.roots([1.0, d * b, d * k]).astype(complex)
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_EQUALITY, i) or f"#{i}"
        kind = mujoco.mjtEq(model.eq_type[i]).name.removeprefix("mjEQ_").lower()
        poles = ", ".join(format_complex(r) for r in sorted_values(roots))
        modes.append(
            ConstraintModes(
                f"{kind} {name}",
                (complex(roots[0]), complex(roots[1])),
                f"equality constraint {kind} {name!r}: {what}, solimp d = {d:g}: violation poles {poles} 1/s",
            )
        )
    return tuple(modes)
