"""reglab's C plugins (reglab.fourtank, reglab.dcmotor): physics, engine integration, robustness, loading."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import mujoco
import numpy as np
import pytest
import scipy.integrate
from mujoco import rollout
from reglab.labs.dc_motor import DCMotorLab
from reglab.labs.tanks import TanksLab, tank_dynamics

import reglab
import reglab.model.plugins
from reglab.model.lab import compiler_message
from reglab.simulation.plants import MujocoSingle

ROOT = Path(__file__).resolve().parents[1]


def tank_data(lab, levels, pumps):
    d = mujoco.MjData(lab.model)
    d.act[:] = levels
    d.ctrl[:] = pumps
    return d


@pytest.mark.parametrize(
    ("params", "dt", "tolerance"),
    [
        # RK4's local error ~ (dt / T)^5 per step on time constants T of 20-90 s: ~1e-9 of a level at 0.1 s,
        # and about 10^4 / 10 times that at the lab's 1 s (fewer steps).
        ("thesis", 0.1, 1e-9),
        ("johansson-minimum-phase", 0.1, 1e-9),
        ("johansson-non-minimum-phase", 0.1, 1e-9),
        ("thesis", 1.0, 2e-7),
    ],
)
def test_fourtank_matches_the_ode_solved_by_scipy(params, dt, tolerance):
    lab = TanksLab(params, {"timestep": dt})
    x_start, u = 0.5 * lab.plant.x0, 1.2 * lab.plant.u0
    d = tank_data(lab, x_start, u)
    steps = round(200 / dt)
    levels = np.empty((steps, 4))
    for k in range(steps):
        mujoco.mj_step(lab.model, d)
        levels[k] = d.act
    t = np.arange(1, steps + 1) * lab.model.opt.timestep
    f = tank_dynamics(lab.params)
    ref = scipy.integrate.solve_ivp(
        lambda t, x: f(t, x, u),
        (0, t[-1]),
        x_start,
        t_eval=t,
        rtol=1e-12,
        atol=1e-14 * lab.plant.x0.max(),
        method="DOP853",
    )
    assert np.abs(levels - ref.y.T).max() < tolerance * lab.plant.x0.max()


def test_fourtank_transition_fd_is_the_thesis_linearization():
    # Under Euler, mjd_transitionFD's A = I + dt A_c and B = dt B_c exactly: the thesis's (3.12).
    lab = TanksLab("thesis")
    m = copy.copy(lab.model)
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    d = tank_data(lab, lab.plant.x0, lab.plant.u0)
    A, B = np.zeros((4, 4)), np.zeros((4, 2))
    mujoco.mjd_transitionFD(m, d, 1e-7, True, A, B, None, None)
    dt = m.opt.timestep
    A_312 = [[-0.03924, 0, 0.056057, 0], [0, -0.03924, 0, 0.056057], [0, 0, -0.056057, 0], [0, 0, 0, -0.056057]]
    B_312 = [[0.03, 0], [0, 0.03], [0, 0.07], [0.07, 0]]
    assert np.allclose((A - np.eye(4)) / dt, A_312, atol=1e-5)
    assert np.allclose(B / dt, B_312, atol=1e-7)


def test_levels_never_go_negative_nor_nan():
    # Pumps off, tanks nearly empty, and a time step far too large for RK4: still no NaN, no negative level.
    lab = TanksLab("thesis", {"timestep": 10.0})
    d = tank_data(lab, [1e-3, 0.0, 2.0, 1e-9], [0.0, 0.0])
    for _ in range(500):
        mujoco.mj_step(lab.model, d)
        assert np.all(np.isfinite(d.act)) and np.all(d.act >= 0)
    assert np.allclose(d.act, 0.0)
    # Water still flows into an empty tank: pump 1 fills tanks 1 and 4 (and 4 drains into 2); 3 stays dry.
    d.ctrl[:] = [1.0, 0.0]
    mujoco.mj_step(lab.model, d)
    assert d.act[0] > 0 and d.act[3] > 0 and d.act[1] >= 0 and d.act[2] == 0


def test_control_is_clamped_to_ctrlrange():
    lab = TanksLab("thesis")
    results = []
    for pumps in ([10.0, 0.0], [50.0, -5.0]):
        d = tank_data(lab, lab.plant.x0, pumps)
        for _ in range(100):
            mujoco.mj_step(lab.model, d)
        results.append(d.act.copy())
    assert np.array_equal(results[0], results[1])
    assert np.allclose(lab.physics().named.model.actuator_ctrlrange["pump1"], [0, 10])


@pytest.mark.parametrize("integrator", ["EULER", "RK4"])
def test_delay_is_honoured(integrator):
    # delay = 2 s on both pumps (20 steps of 0.1 s), the buffer pre-filled with u0, then a pump step at t = 0.
    lab = TanksLab("thesis", {"timestep": 0.1})
    spec = mujoco.MjSpec.from_file(str(reglab.model.assets.mjcf_path("tanks.xml")))
    spec.option.timestep = 0.1
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator}")
    for name in ("pump1", "pump2"):
        spec.actuator(name).delay = 2.0
        spec.actuator(name).nsample = 25
    delayed = spec.compile()
    plain_model = copy.copy(lab.model)
    plain_model.opt.integrator = delayed.opt.integrator
    runs = []
    for model in (plain_model, delayed):
        # reglab's plant: its reset fills the delay buffers with the control it starts under.
        plant = MujocoSingle(model, lab.plant.output_map())
        plant.reset(0, lab.plant.x0, lab.plant.u0)
        X, U = np.zeros((1, 101, 4)), np.tile([3.0, 0.5], (1, 101, 1))
        _, advance = plant.bind(X, U, [0.1 * k for k in range(101)], 1)
        levels = []
        for k in range(100):
            assert not advance(k, slice(None))
            levels.append(plant.data.act.copy())
        runs.append(np.array(levels))
    plain, late = runs
    assert np.allclose(late[:19], lab.plant.x0, atol=1e-12), "nothing happens before the delay has passed"
    if integrator == "EULER":
        # One control read per step: the delayed run is the plain one, 20 steps late, exactly.
        assert np.array_equal(late[20:], plain[:-20])
    else:
        # RK4 reads the buffer at its stage times (as for native actuators), so the switch lands half a step
        # early within step 19: the shifted runs differ by less than one step's change of the levels.
        step_change = np.abs(np.diff(plain, axis=0)).max()
        assert np.abs(late[20:] - plain[:-20]).max() < step_change


def test_copy_is_independent_and_rollout_matches_mj_step():
    lab = TanksLab("thesis")
    d = tank_data(lab, lab.plant.x0, [2.0, 0.5])
    mujoco.mj_step(lab.model, d)
    twin = copy.copy(d)
    for _ in range(20):
        mujoco.mj_step(lab.model, d)
        mujoco.mj_step(lab.model, twin)
    assert np.array_equal(d.act, twin.act)
    before = twin.act.copy()
    for _ in range(5):
        mujoco.mj_step(lab.model, d)
    assert np.array_equal(twin.act, before) and not np.array_equal(d.act, before)
    del twin  # the copy frees its own plugin data

    state0 = np.empty(mujoco.mj_stateSize(lab.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    start = tank_data(lab, lab.plant.x0, [0.0, 0.0])
    mujoco.mj_getState(lab.model, start, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    controls = np.tile([2.0, 0.5], (50, 1))
    states, _ = rollout.rollout(lab.model, mujoco.MjData(lab.model), state0, controls[None])
    loop = tank_data(lab, lab.plant.x0, [2.0, 0.5])
    for k in range(50):
        mujoco.mj_step(lab.model, loop)
        assert np.array_equal(states[0, k, -4:], loop.act)


def _with_config(key, value):
    spec = mujoco.MjSpec.from_file(str(reglab.model.assets.mjcf_path("tanks.xml")))
    config = dict(spec.plugins[0].config)
    if value is None:
        del config[key]
    else:
        config[key] = value
    spec.plugins[0].config = config
    return spec


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda: _with_config("A1", "-1"), "config key 'A1' = -1 is out of range; give a number > 0"),
        (lambda: _with_config("a3", "-0.1"), "config key 'a3' = -0.1 is out of range; give a number >= 0"),
        (lambda: _with_config("gamma2", "1.5"), "config key 'gamma2' = 1.5 is out of range; give a number in [0, 1]"),
        (lambda: _with_config("g", "lots"), "config key 'g' = 'lots' is not a number"),
        (lambda: _with_config("k1", None), "config key 'k1' is missing"),
        (lambda: _with_config("height", "20"), "unrecognized attribute 'plugin:height'"),
    ],
)
def test_fourtank_config_is_validated_at_compile_time(edit, message):
    spec = edit()
    with pytest.raises(ValueError) as info:
        spec.compile()
    assert message in compiler_message(info.value)


def test_fourtank_actdim_is_validated():
    spec = mujoco.MjSpec.from_file(str(reglab.model.assets.mjcf_path("tanks.xml")))
    spec.actuator("pump1").actdim = 1
    spec.delete(spec.key("x0"))  # its four levels would not fit three act entries either
    with pytest.raises(ValueError) as info:
        spec.compile()
    assert "actdim of its two actuators must add up to 4 (the levels x1..x4); got 1 + 2" in compiler_message(info.value)


def _dc_motor_spec() -> mujoco.MjSpec:
    """The DC motor's MJCF with its motor made the plugin (as the lab does), not yet compiled."""
    reglab.model.plugins.load_plugins()
    spec = mujoco.MjSpec.from_file(str(reglab.model.assets.mjcf_path("dc_motor.xml")))
    reglab.model.plugins.make_dc_motor(spec, "motor", resistance=1.0, inductance=0.5, motorconst=0.01)
    return spec


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("resistance", "0", "config key 'resistance' = 0 is out of range; give a number > 0"),
        ("inductance", "-1", "config key 'inductance' = -1 is out of range; give a number > 0"),
        ("motorconst", "-0.01", "config key 'motorconst' = -0.01 is out of range; give a number >= 0"),
    ],
)
def test_dcmotor_config_is_validated(key, value, message):
    spec = _dc_motor_spec()
    config = dict(spec.plugins[0].config)
    config[key] = value
    spec.plugins[0].config = config
    with pytest.raises(ValueError) as info:
        spec.compile()
    assert message in compiler_message(info.value)


def test_dcmotor_actdim_is_validated():
    spec = _dc_motor_spec()
    spec.actuator("motor").actdim = 2
    with pytest.raises(ValueError) as info:
        spec.compile()
    assert "actdim must be 1 (the armature current); got 2" in compiler_message(info.value)


def test_bad_plugin_config_through_a_lab_is_one_line(monkeypatch):
    class BrokenPlant(TanksLab.plant_type):  # type: ignore[name-defined]
        def edit_model(self, mjcf):
            super().edit_model(mjcf)
            config = dict(mjcf.plugins[0].config)
            config["gamma1"] = "2"
            mjcf.plugins[0].config = config

    class BrokenTanks(TanksLab):
        plant_type = BrokenPlant

    with pytest.raises(reglab.ReglabError) as info:
        BrokenTanks()
    text = str(info.value)
    assert "\n" not in text
    assert text == (
        "the MJCF of lab tanks (tanks.xml) does not compile: reglab.fourtank: config key 'gamma1' = 2 is "
        "out of range; give a number in [0, 1]"
    )


def _voltage_step(motor: str, dt: float, T: float = 2.0):
    lab = DCMotorLab(None, {"motor": motor, "timestep": dt})
    d = mujoco.MjData(lab.model)
    d.ctrl[0] = 10.0
    speeds = []
    for _ in range(round(T / dt)):
        mujoco.mj_step(lab.model, d)
        speeds.append(d.qvel[0])
    p = lab.params

    def rhs(_, x):
        i, w = x
        return [(10.0 - p.R * i - p.K * w) / p.L, (p.K * i - p.b * w) / p.J]

    t = np.arange(1, len(speeds) + 1) * dt
    ref = scipy.integrate.solve_ivp(rhs, (0, T), [0.0, 0.0], t_eval=t, rtol=1e-12, atol=1e-14, method="DOP853")
    return np.abs(np.array(speeds) - ref.y[1]).max()


def test_dc_motor_plugin_native_and_analytic_agree_with_their_orders():
    # The plugin's ODE is integrated by RK4: fourth order.  MuJoCo's native <dcmotor> forces actearly and is
    # first order in dt for every integrator.  Halving dt shows each order.
    # (The plugin's order shows at coarser steps: at 1 ms its error already sits near the reference's 1e-11.)
    plugin = [_voltage_step("plugin", dt) for dt in (8e-3, 4e-3)]
    native = [_voltage_step("native", dt) for dt in (1e-3, 5e-4)]
    assert _voltage_step("plugin", 1e-3) < 1e-10
    assert 12 < plugin[0] / plugin[1] < 20  # 2^4 = 16
    assert native[0] < 2e-3  # 0.2 % of the 1 rad/s steady speed
    assert 1.8 < native[0] / native[1] < 2.2  # 2^1


def test_missing_library_says_how_to_build_it(monkeypatch, tmp_path):
    monkeypatch.setattr(reglab.model.plugins, "_loaded", None)
    monkeypatch.setattr(reglab.model.plugins, "_candidates", lambda: [tmp_path / reglab.model.plugins.LIBRARY_NAME])
    with pytest.raises(reglab.ReglabError, match=r"are not built; build them by installing reglab .*pip install -e \."):
        reglab.model.plugins.load_plugins()


def test_a_library_built_for_another_mujoco_is_refused(tmp_path):
    include = Path(mujoco.__file__).parent / "include"
    library = next(Path(mujoco.__file__).parent.glob("libmujoco.so.*"))
    fake = tmp_path / "libreglab_plugins.so"
    sources = [str(ROOT / "plugins" / f) for f in ("common.c", "fourtank.c", "dcmotor.c")]
    subprocess.run(
        [
            "cc",
            "-shared",
            "-fPIC",
            "-O1",
            "-DREGLAB_BUILT_AGAINST=4000099",
            f"-I{include}",
            *sources,
            str(library),
            "-lm",
            "-o",
            str(fake),
        ],
        check=True,
        capture_output=True,
    )
    probe = textwrap.dedent(f"""
        import ctypes, mujoco, sys
        import reglab.model.plugins
        try:
            reglab.model.plugins.load_plugins()
        except Exception as exc:
            print("PYTHON:", exc)
        # Loaded behind the loader's back, the library itself registers nothing.
        ctypes.CDLL({str(fake)!r})
        try:
            mujoco.MjModel.from_xml_string('<mujoco><extension><plugin plugin="reglab.dcmotor"/></extension></mujoco>')
            print("COMPILED")
        except ValueError as exc:
            print("ENGINE:", str(exc).splitlines()[0])
    """)
    env = {**os.environ, "REGLAB_PLUGIN_LIBRARY": str(fake)}
    # In tmp_path: MuJoCo writes its warnings to MUJOCO_LOG.TXT in the working directory.
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, env=env, timeout=120, cwd=tmp_path
    )
    assert (
        f"PYTHON: reglab's plugins were built against MuJoCo 4.0.99 but MuJoCo {mujoco.__version__} is loaded"
    ) in out.stdout
    assert "COMPILED" not in out.stdout and "ENGINE:" in out.stdout
    assert "was built against MuJoCo 4.0.99 but is loaded into MuJoCo" in out.stdout + out.stderr


def test_dcmotor_clamps_to_the_supply_and_copies_cleanly():
    lab = DCMotorLab()
    runs = []
    for volts in (24.0, 100.0):  # the supply is +-24 V: 100 V must act as 24 V
        d = mujoco.MjData(lab.model)
        d.ctrl[0] = volts
        for _ in range(200):
            mujoco.mj_step(lab.model, d)
        runs.append(d)
    assert np.array_equal(runs[0].act, runs[1].act) and runs[0].act[0] > 0
    twin = copy.copy(runs[0])
    for _ in range(50):
        mujoco.mj_step(lab.model, runs[0])
        mujoco.mj_step(lab.model, twin)
    assert np.array_equal(twin.qvel, runs[0].qvel) and np.array_equal(twin.act, runs[0].act)
    # The torque is K i on the shaft.
    mujoco.mj_forward(lab.model, twin)
    assert twin.actuator_force[0] == pytest.approx(lab.params.K * twin.act[0], rel=1e-12)


def test_make_dc_motor_refuses_an_unknown_kind():
    spec = mujoco.MjSpec.from_file(str(reglab.model.assets.mjcf_path("dc_motor.xml")))
    with pytest.raises(reglab.ReglabError, match="a DC motor is 'plugin' or 'native'; got 'steam'"):
        reglab.model.plugins.make_dc_motor(spec, "motor", resistance=1.0, inductance=0.5, motorconst=0.01, kind="steam")


def _trajectory(model, d, controls):
    states = []
    for u in controls:
        d.ctrl[:] = u
        mujoco.mj_step(model, d)
        states.append(np.concatenate([d.qpos, d.qvel, d.act, d.actuator_force]))
    return np.array(states)


def _bad_control_warnings(d):
    return d.warning[mujoco.mjtWarning.mjWARN_BADCTRL].number


@pytest.mark.parametrize(
    ("lab", "infinite", "limits"),
    [
        ("tanks", [np.inf, -np.inf], [10.0, 0.0]),
        ("tanks", [-np.inf, np.inf], [0.0, 10.0]),
        ("dc_motor", [np.inf], [24.0]),
        ("dc_motor", [-np.inf], [-24.0]),
    ],
)
def test_infinite_controls_act_as_the_range_limits(lab, infinite, limits):
    # As MuJoCo clamps a native actuator's control before it checks it: +-inf is out of range, not bad.
    model = (TanksLab("thesis") if lab == "tanks" else DCMotorLab()).model
    runs = []
    for u in (infinite, limits):
        d = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, d, 0)
        runs.append(_trajectory(model, d, np.tile(u, (100, 1))))
        assert _bad_control_warnings(d) == 0
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0][-1], runs[0][0])


def _motor_beside_a_native_one(clampctrl=True):
    """The DC motor plugin, and a native motor on a second flywheel: to see how each treats a bad control."""
    spec = _dc_motor_spec()
    wheel = spec.worldbody.add_body(name="second", pos=[0.5, 0, 0])
    wheel.add_joint(name="second_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1], damping=0.1)
    wheel.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.1, 0.01, 0], mass=1)
    spec.add_actuator(name="native", target="second_hinge", trntype=mujoco.mjtTrn.mjTRN_JOINT, ctrlrange=[-2, 3])
    if not clampctrl:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL
    return spec.compile()


@pytest.mark.parametrize("bad", [[np.nan, 1.0], [10.0, np.nan], [np.nan, np.nan]])
def test_a_nan_control_zeroes_every_control_as_for_native_actuators(bad):
    # MuJoCo (4.0.1) warns mjWARN_BADCTRL on a NaN control and runs that evaluation with every control at 0,
    # leaving d.ctrl as it is: the plugin's motor now does the same, whichever actuator had the NaN.
    model = _motor_beside_a_native_one()
    good = [10.0, 1.0]
    reference, d = mujoco.MjData(model), mujoco.MjData(model)
    expected = _trajectory(model, reference, [[0.0, 0.0]] * 3 + [good] * 50)
    got = _trajectory(model, d, [bad] * 3)
    assert np.array_equal(np.isnan(d.ctrl), np.isnan(bad)), "d.ctrl keeps the NaN, as for native actuators"
    assert _bad_control_warnings(d) > 0
    assert np.array_equal(got, expected[:3])
    assert np.array_equal(np.concatenate([got, _trajectory(model, d, [good] * 50)]), expected), "it recovers"


def test_a_nan_pump_voltage_stops_both_pumps():
    lab = TanksLab("thesis")
    runs = []
    for pumps in ([np.nan, 5.0], [0.0, 0.0]):
        d = tank_data(lab, lab.plant.x0, pumps)
        runs.append(_trajectory(lab.model, d, [pumps] * 10))
    assert np.array_equal(runs[0], runs[1])


def test_with_clampctrl_disabled_the_plugin_does_not_clamp_either():
    # As for native actuators: 100 V then drives 100 V, and +-inf, no longer clamped, is a bad control.
    model = _motor_beside_a_native_one(clampctrl=False)
    runs = {}
    for volts in (24.0, 100.0, np.inf):
        d = mujoco.MjData(model)
        runs[volts] = _trajectory(model, d, [[volts, 0.0]] * 20)
        assert (_bad_control_warnings(d) > 0) == np.isinf(volts)
    assert runs[100.0][-1, 4] > 4 * runs[24.0][-1, 4] > 0  # the armature current: act, after two qpos, two qvel
    assert np.array_equal(runs[np.inf], _trajectory(model, mujoco.MjData(model), [[0.0, 0.0]] * 20))
