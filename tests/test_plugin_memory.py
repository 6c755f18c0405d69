"""reglab's C plugins and copies of mjData: no leak per copy, copies continue exactly, out of memory fails cleanly.

Each plugin keeps its configuration in a malloc'd block per mjData (d->plugin_data).  Its copy callback used
to store a fresh block in the destination without freeing the one there: 128 B of malloc'd memory per copy
for the tanks and 48-64 B for the DC motor (their configurations are 120 B and 32 B), on every
``copy.copy(MjData)`` and ``mujoco.mj_copyData``, so in every dm_control ``Physics.copy`` and batched sweep.
"""

from __future__ import annotations

import copy
import ctypes
import functools
import gc
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mujoco import rollout

import reglab.model.assets
import reglab.model.plugins

ROOT = Path(__file__).resolve().parents[1]
PLUGINS = ("tanks", "dc_motor")
FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


@functools.cache
def small_model(name: str) -> mujoco.MjModel:
    """The lab's MJCF with the plugin as the lab runs it, and a 64 KiB arena instead of MuJoCo's default 13 MiB.

    The arena only makes each new mjData cheaper; the plugins neither use it nor care.
    """
    reglab.model.plugins.load_plugins()
    spec = mujoco.MjSpec.from_file(str(reglab.model.assets.mjcf_path(f"{name}.xml")))
    if name == "dc_motor":
        reglab.model.plugins.make_dc_motor(spec, "motor", resistance=1.0, inductance=0.5, motorconst=0.01)
    spec.memory = 1 << 16
    return spec.compile()


def running_data(m: mujoco.MjModel, steps: int = 10) -> mujoco.MjData:
    d = mujoco.MjData(m)
    d.ctrl[:] = np.linspace(1.0, 2.0, m.nu)
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return d


# ---------------------------------------------------------------------------------------------- memory


def resident_bytes() -> int:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


class _MallInfo2(ctypes.Structure):
    _fields_ = [
        (name, ctypes.c_size_t)
        for name in (
            "arena",
            "ordblks",
            "smblks",
            "hblks",
            "hblkhd",
            "usmblks",
            "fsmblks",
            "uordblks",
            "fordblks",
            "keepcost",
        )
    ]


def _heap_probe() -> Callable[[], int] | None:
    """glibc's bytes in use by malloc (mallinfo2: heap + mmap'd chunks), or None off glibc >= 2.33."""
    mallinfo2 = getattr(ctypes.CDLL(None), "mallinfo2", None)
    if mallinfo2 is None:
        return None
    mallinfo2.restype = _MallInfo2

    def in_use() -> int:
        info = mallinfo2()
        return info.uordblks + info.hblkhd

    return in_use


HEAP_IN_USE = _heap_probe()


def _copiers(m: mujoco.MjModel, src: mujoco.MjData) -> dict[str, Callable[[], object]]:
    dest = mujoco.MjData(m)
    return {
        "copy.copy": lambda: copy.copy(src),  # a new mjData (init's block), the copy, then mj_deleteData
        "mj_copyData": lambda: mujoco.mj_copyData(dest, m, src),  # into the same dest, again and again
        "mj_copyData onto itself": lambda: mujoco.mj_copyData(src, m, src),
    }


# As many copies as fit in about a second each: a copy.copy costs ~0.5-1 ms in MuJoCo 4.0.1's bindings
# (making the Python MjData; mj_makeData itself takes 5 us), an mj_copyData into another mjData ~5-8 us,
# onto itself ~0.8-1.4 us (the lower figures on an idle machine).
COPIES = {"copy.copy": 2_000, "mj_copyData": 200_000, "mj_copyData onto itself": 1_000_000}


def measure_copies() -> dict[str, dict[str, float | None]]:
    """Growth of resident memory and of glibc's malloc'd bytes (None off glibc) over COPIES copies of each kind."""
    results = {}
    for name in PLUGINS:
        m = small_model(name)
        for how, once in _copiers(m, running_data(m)).items():
            copies = COPIES[how]
            for _ in range(max(copies // 10, 200)):  # warm-up: allocator pools, the bindings' caches
                once()
            gc.collect()
            rss, heap = resident_bytes(), HEAP_IN_USE() if HEAP_IN_USE else 0
            for _ in range(copies):
                once()
            gc.collect()
            results[f"{name} {how}"] = {
                "rss": resident_bytes() - rss,
                "heap": HEAP_IN_USE() - heap if HEAP_IN_USE else None,
            }
    return results


@functools.cache
def measured_in_a_fresh_process() -> dict[str, dict[str, float | None]]:
    # In a process of its own: after other tests have freed large blocks (a lab's mjData has a 13 MiB arena),
    # glibc's heap holds free pages never touched, and malloc/free cycles with a constant number of bytes in
    # use can wander into them: resident memory then climbs by up to the size of those free blocks (25 MiB
    # after one TanksLab) and stays there, though nothing leaks.  A fresh interpreter has no such pages.
    with tempfile.TemporaryDirectory() as cwd:  # MuJoCo would write any warning to MUJOCO_LOG.TXT there
        out = subprocess.run(
            [sys.executable, __file__], capture_output=True, text=True, timeout=300, cwd=cwd, check=False
        )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


@pytest.mark.parametrize("how", list(COPIES))
@pytest.mark.parametrize("name", PLUGINS)
def test_copies_do_not_leak(name, how):
    # Tolerances.  Resident memory (page-granular) may grow by at most 1 MiB: 1 B per copy over the 1e6
    # copies onto itself, 5 B over the 200 000 mj_copyData.  Before the fix it grew by 31-46 B (DC motor) and
    # 160 B (tanks) per copy onto itself, 160 B per tanks mj_copyData: 31-160 MB.  RSS misses leaks whose
    # blocks land in pages already resident (before the fix the DC motor's 200 000 mj_copyData and 2 000
    # copy.copy grew it by 0-1 B per copy); glibc's count of malloc'd bytes in use does not: it may grow by
    # at most 16 B per copy, half the smallest chunk malloc hands out (32 B), so losing one block per copy
    # fails it (before the fix: 48-64 B for the DC motor, 128 B for the tanks).  After the fix: 0 B per copy
    # of RSS, 0-0.2 B of malloc'd bytes (a few hundred bytes in all, the bindings' own).
    copies = COPIES[how]
    growth = measured_in_a_fresh_process()[f"{name} {how}"]
    assert growth["rss"] < 1 << 20, f"{how} of {name}: resident memory grew {growth['rss'] / copies:.1f} B per copy"
    if growth["heap"] is not None:
        assert growth["heap"] < 16 * copies, (
            f"{how} of {name}: malloc'd memory grew {growth['heap'] / copies:.1f} B/copy"
        )


# ---------------------------------------------------------------------------------------------- continuing


def physics_state(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    state = np.empty(mujoco.mj_stateSize(m, FULL))
    mujoco.mj_getState(m, d, state, FULL)
    return np.concatenate([state, d.actuator_force])


def run(m: mujoco.MjModel, d: mujoco.MjData, controls: np.ndarray) -> np.ndarray:
    states = []
    for u in controls:
        d.ctrl[:] = u
        mujoco.mj_step(m, d)
        states.append(physics_state(m, d))
    return np.array(states)


def controls_for(m: mujoco.MjModel, steps: int, seed: int) -> np.ndarray:
    low, high = m.actuator_ctrlrange.T
    return np.random.default_rng(seed).uniform(low, high, (steps, m.nu))


def _copy_into_fresh(m, src):
    fresh = mujoco.MjData(m)
    mujoco.mj_copyData(fresh, m, src)
    return fresh


def _copy_into_used(m, src):
    used = running_data(m, 3)
    mujoco.mj_copyData(used, m, running_data(m, 7))  # a dest that has been copied into and stepped before
    mujoco.mj_step(m, used)
    mujoco.mj_copyData(used, m, src)
    return used


MAKE_COPY = {
    "copy.copy": lambda m, src: copy.copy(src),
    "mj_copyData into a fresh MjData": _copy_into_fresh,
    "mj_copyData into a used MjData": _copy_into_used,
}


@pytest.mark.parametrize("how", list(MAKE_COPY))
@pytest.mark.parametrize("name", PLUGINS)
def test_a_copy_continues_exactly_like_the_original_and_on_its_own(name, how):
    m = small_model(name)
    original = running_data(m)
    twin = MAKE_COPY[how](m, original)
    assert np.array_equal(physics_state(m, twin), physics_state(m, original))
    ahead = controls_for(m, 100, seed=1)
    expected = run(m, original, ahead)
    assert np.array_equal(run(m, twin, ahead), expected)
    # Not shared: driving the original elsewhere leaves the copy where it was.
    run(m, original, controls_for(m, 20, seed=2))
    assert np.array_equal(physics_state(m, twin), expected[-1])
    assert not np.array_equal(physics_state(m, original), expected[-1])
    # The copy owns its plugin data: it outlives the original (whose mj_deleteData frees the original's).
    witness = copy.copy(twin)
    del original
    gc.collect()
    later = controls_for(m, 50, seed=3)
    assert np.array_equal(run(m, twin, later), run(m, witness, later))


@pytest.mark.parametrize("name", PLUGINS)
def test_copying_onto_itself_changes_nothing(name):
    m = small_model(name)
    d = running_data(m)
    witness = copy.copy(d)
    for _ in range(3):
        mujoco.mj_copyData(d, m, d)
    ahead = controls_for(m, 100, seed=4)
    assert np.array_equal(run(m, d, ahead), run(m, witness, ahead))


def test_rollout_from_copies_matches_stepping():
    # Three copies, one per rollout thread: each runs its share of the six rollouts like the original.
    m = small_model("tanks")
    d = running_data(m)
    state0 = np.empty(mujoco.mj_stateSize(m, FULL))
    mujoco.mj_getState(m, d, state0, FULL)
    controls = controls_for(m, 40, seed=5)
    datas = [copy.copy(d) for _ in range(3)]
    states, _ = rollout.rollout(m, datas, np.tile(state0, (6, 1)), np.tile(controls, (6, 1, 1)))
    expected = run(m, d, controls)
    for k in range(6):
        assert np.array_equal(states[k, :, -4:], expected[:, -6:-2])  # the levels (act): before run's 2 forces


# ---------------------------------------------------------------------------------------------- out of memory


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler to build the test library")
def test_out_of_memory_fails_cleanly_naming_the_plugin(tmp_path):
    include = Path(mujoco.__file__).parent / "include"
    library = next(Path(mujoco.__file__).parent.glob("libmujoco.so.*"))
    broke = tmp_path / "libreglab_plugins.so"
    sources = [str(ROOT / "plugins" / f) for f in ("common.c", "fourtank.c", "dcmotor.c")]
    flags = ["-shared", "-fPIC", "-O1", "-DREGLAB_TEST_OUT_OF_MEMORY", f"-I{include}"]
    subprocess.run(
        ["cc", *flags, *sources, str(library), "-lm", "-o", str(broke)],
        check=True,
        capture_output=True,
    )
    probe = textwrap.dedent(f"""
        import mujoco
        import reglab.model.plugins
        reglab.model.plugins.load_plugins()
        try:
            mujoco.MjModel.from_xml_path({str(reglab.model.assets.mjcf_path("tanks.xml"))!r})
            print("COMPILED")
        except ValueError as exc:
            print("REFUSED:", " / ".join(str(exc).splitlines()))
    """)
    env = {**os.environ, "REGLAB_PLUGIN_LIBRARY": str(broke)}
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, env=env, timeout=120, cwd=tmp_path
    )
    assert out.returncode == 0, out.stderr  # no crash on a NULL block
    assert "REFUSED:" in out.stdout and "plugin->init failed" in out.stdout
    assert re.search(r"reglab\.fourtank: out of memory allocating its \d+ bytes of plugin data", out.stdout)


if __name__ == "__main__":  # the measurement's own process (measured_in_a_fresh_process)
    print(json.dumps(measure_copies()))
