"""Loading reglab's MuJoCo engine plugins (``reglab.fourtank``, ``reglab.dcmotor``).

The plugins are C code in ``plugins/``, compiled by the package build
(CMakeLists.txt) into ``libreglab_plugins.so`` inside the installed ``reglab``
package.  A lab whose model names them calls :func:`load_plugins` before
compiling (``Lab.plugins = True`` does that).  The library refuses to run in a
MuJoCo other than the one it was compiled against: this module checks first
and says so in one line, naming both versions.
"""

from __future__ import annotations

import ctypes
import importlib.resources
import os
from pathlib import Path

import mujoco

from reglab.errors import ReglabError

__all__ = ["LIBRARY_NAME", "load_plugins", "make_dc_motor", "plugin_library_path", "version_text"]

LIBRARY_NAME = "libreglab_plugins.so"
_loaded: Path | None = None


def version_text(version: int) -> str:
    """MuJoCo's integer version (4000001) as text (4.0.1)."""
    return f"{version // 1000000}.{version // 1000 % 1000}.{version % 1000}"


def _candidates() -> list[Path]:
    found = []
    override = os.environ.get("REGLAB_PLUGIN_LIBRARY")
    if override:
        found.append(Path(override))
    try:
        found.append(Path(str(importlib.resources.files("reglab") / LIBRARY_NAME)))
    except (ModuleNotFoundError, TypeError):
        pass
    found.append(Path(__file__).resolve().parents[1] / LIBRARY_NAME)  # reglab/, beside model/
    return found


def plugin_library_path() -> Path:
    """The compiled plugin library; ReglabError saying how to build it when there is none."""
    candidates = _candidates()
    for path in candidates:
        if path.is_file():
            return path
    raise ReglabError(
        f"reglab's MuJoCo plugins ({LIBRARY_NAME}) are not built; build them by installing reglab from its "
        f"checkout: `make test` or `pip install -e .` (looked in {', '.join(str(p.parent) for p in candidates)})"
    )


def load_plugins() -> Path:
    """Register reglab's plugins with MuJoCo (once per process) and return the library's path."""
    global _loaded
    if _loaded is not None:
        return _loaded
    path = plugin_library_path()
    try:
        library = ctypes.CDLL(str(path))
    except OSError as exc:
        raise ReglabError(f"reglab's plugin library {path} does not load: {exc}; rebuild it (make)") from None
    built, running = library.reglab_plugins_mujoco_version(), mujoco.mj_version()
    if built != running:
        raise ReglabError(
            f"reglab's plugins were built against MuJoCo {version_text(built)} but MuJoCo {version_text(running)} "
            "is loaded; rebuild them against the MuJoCo you run (make, or pip install -e .)"
        )
    mujoco.mj_loadPluginLibrary(str(path))
    _loaded = path
    return path


def make_dc_motor(
    spec: mujoco.MjSpec, actuator: str, *, resistance: float, inductance: float, motorconst: float, kind: str = "plugin"
) -> None:
    """Make ``actuator`` a DC motor whose control is its terminal voltage (V), in place.

    ``L di/dt = V - R i - K w``, torque ``K i``, the current ``i`` an act entry
    of the actuator.  ``kind = "plugin"``: reglab's ``reglab.dcmotor`` (load
    the library before compiling: ``Lab.plugins``); ``"native"``: MuJoCo 4's
    ``<dcmotor>`` with the same R, K and L.  ``actuator`` may be a plain
    motor or a native DC motor already.  The actuator keeps its name,
    transmission, gear and ctrlrange (the supply), so sensors naming it still do.
    """
    drive = spec.actuator(actuator)
    if kind == "native":
        drive.set_to_dcmotor(motorconst=[motorconst, motorconst], resistance=resistance, inductance=[inductance, 0.0])
        return
    if kind != "plugin":
        raise ReglabError(f"a DC motor is 'plugin' or 'native'; got {kind!r}")
    # The plugin does the electrics: the actuator itself becomes a plain force of gain 1 (whatever the
    # MJCF declared, a native <dcmotor> included), applied in the step it is computed.
    drive.set_to_motor()
    drive.actearly = False
    spec.activate_plugin("reglab.dcmotor")
    # An explicit instance: setting .config on an actuator's implicit plugin crashes MuJoCo 4.0.1's
    # bindings (a segfault) when the MJCF gave it none.
    circuit = spec.add_plugin(name=f"{actuator}_circuit", plugin_name="reglab.dcmotor", active=True)
    circuit.config = {
        "resistance": repr(float(resistance)),
        "inductance": repr(float(inductance)),
        "motorconst": repr(float(motorconst)),
    }
    drive.plugin = circuit
    drive.actdim = 1
