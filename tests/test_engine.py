"""The lock-step engine (reglab.simulation.engine): each member is, bit for bit, the single run with its settings.

Each member is compared with :func:`reglab.run` with the member's overrides, true plant, initial states and seed.  The
members are drawn as ``reglab check`` draws its variations (the lab's declared plant spread, initial-state
bands and noise seeds), plus parameter values the controller is told, so every lab's batch runs members
whose models, plugin configs, designs and noise all differ.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import reglab
from reglab.model.registry import lab_names, load_lab
from reglab.simulation.engine import Member, run_members
from reglab.teaching.check import draw_variations

# Every registered lab with a MuJoCo model, and the knob its task declares (a parameter the controller is told).
MUJOCO_LABS = [name for name in lab_names() if load_lab(name).model is not None]


def told(lab: str) -> tuple[str, tuple[float, float]]:
    tuning = load_lab(lab).task.tuning
    assert tuning is not None, f"lab {lab}: its task declares no tuning (reglab.Tuning), which this test varies"
    return tuning.parameter, (tuning.low, tuning.high)


def assert_same_as_single_run(lab: str, scenario: str | None, result, **single) -> None:
    alone = reglab.run(lab, scenario, **single)
    assert result.error is None, result.error
    assert result.metrics == alone.metrics
    assert result.passed == alone.passed
    assert [r.passed for r in result.spec] == [r.passed for r in alone.spec]
    assert result.trajectory is not None
    assert list(result.trajectory.keys()) == list(alone.trajectory.keys())
    for key in alone.trajectory.keys():
        np.testing.assert_array_equal(result.trajectory[key], alone.trajectory[key], err_msg=key)


@pytest.mark.parametrize("lab", lab_names())
def test_every_registered_lab_declares_a_tuning_the_controller_is_told(lab):
    name, _ = told(lab)
    assert name in load_lab(lab).parameter_type.declaration(), (lab, name)


@pytest.mark.parametrize("lab", MUJOCO_LABS)
def test_random_members_are_their_single_runs_bit_for_bit(lab):
    nominal = load_lab(lab)
    scenario = nominal.default_scenario
    parameter, values = told(lab)
    variations = draw_variations(nominal, scenario, 3, 11)
    members = [
        Member(overrides={parameter: values[k % 2]} if k else {}, plant=v.plant, initial=v.initial, seed=v.seed)
        for k, v in enumerate(variations)
    ]
    results = run_members(lab, members, scenario=scenario, keep_trajectories=True, nthread=2)
    assert [r.index for r in results] == list(range(len(members)))
    for member, result in zip(members, results, strict=True):
        assert result.member is member
        assert_same_as_single_run(
            lab,
            scenario,
            result,
            overrides=dict(member.overrides) or None,
            plant=dict(member.plant) or None,
            initial=dict(member.initial) or None,
            seed=member.seed,
        )


def test_the_other_scenarios_and_a_lab_without_mujoco():
    cases = [("tanks", "integral"), ("fivebar", "waypoints"), ("furuta", "balance"), ("feedforward", None)]
    for lab, scenario in cases:
        members = [Member(seed=3), Member(seed=4)]
        results = run_members(lab, members, scenario=scenario, keep_trajectories=True)
        for member, result in zip(members, results, strict=True):
            assert_same_as_single_run(lab, scenario, result, seed=member.seed)


def test_chunks_and_thread_counts_do_not_change_a_member():
    members = [Member(seed=s, plant={"gamma1": 0.6 + 0.02 * s}) for s in range(5)]
    whole = run_members("tanks", members, keep_trajectories=True, nthread=1)
    parts = run_members("tanks", members, keep_trajectories=True, nthread=2, chunk=2)
    for a, b in zip(whole, parts, strict=True):
        assert a.metrics == b.metrics
        np.testing.assert_array_equal(a.trajectory.values("state"), b.trajectory.values("state"))
    # The plugin's per-member config is what moves the levels (gamma1 only reaches the C plugin).
    levels = [r.trajectory["state.x1"][-1] for r in whole]
    assert len(set(levels)) == len(levels)


def test_members_with_another_physics_step_run_in_their_own_batch():
    members = [Member(seed=0), Member(overrides={"timestep": 0.0005}, seed=0), Member(seed=1)]
    results = run_members("pendulum", members, keep_trajectories=True)
    for member, result in zip(members, results, strict=True):
        assert_same_as_single_run("pendulum", None, result, overrides=dict(member.overrides) or None, seed=member.seed)


def test_a_failing_member_is_flagged_with_its_error_and_the_others_go_on(tmp_path):
    source = tmp_path / "picky.py"
    source.write_text(
        textwrap.dedent(
            """
            import numpy as np

            class Picky:
                '''Applies no torque, but raises at t = 0.5 s for a heavy pendulum and returns NaN for a light one.'''

                sample_time = 0.01

                def __init__(self, lab):
                    self.m = lab.params.m

                def step(self, t, y, r):
                    if self.m > 1.1 and t >= 0.5:
                        raise RuntimeError("too heavy")
                    if self.m < 0.9 and t >= 0.3:
                        return np.array([np.nan])
                    return np.array([0.0])
            """
        )
    )
    controller = f"{source}:Picky"
    nominal_m = load_lab("pendulum").params.m
    members = [
        Member(seed=0),
        Member(overrides={"m": 1.2}, seed=0),
        Member(overrides={"m": 0.8}, seed=0),
        Member(overrides={"m": -1.0}, seed=0),  # refused when the member is made
        Member(seed=1),
    ]
    assert 0.9 <= nominal_m <= 1.1
    results = run_members("pendulum", members, controller=controller, keep_trajectories=True)
    for k in (0, 4):
        assert_same_as_single_run("pendulum", None, results[k], controller=controller, seed=members[k].seed)
    for k in (1, 2, 3):
        assert not results[k].passed and results[k].metrics == {}
        with pytest.raises(reglab.ReglabError) as alone:
            reglab.run("pendulum", overrides=dict(members[k].overrides), controller=controller)
        assert results[k].error == str(alone.value)
        assert results[k].error_type == type(alone.value).__name__
    assert "too heavy" in results[1].error and "non-finite" in results[2].error and "m" in results[3].error


def test_a_diverging_member_is_flagged_with_the_single_runs_message():
    # A motor of almost no inertia is too stiff for the physics step: MuJoCo resets that member mid-step.
    members = [Member(seed=0), Member(overrides={"J": 1e-9}, seed=0), Member(seed=1)]
    results = run_members("dc_motor", members, keep_trajectories=True)
    for k in (0, 2):
        assert_same_as_single_run("dc_motor", None, results[k], seed=members[k].seed)
    with pytest.raises(reglab.DivergenceError) as alone:
        reglab.run("dc_motor", overrides={"J": 1e-9})
    assert "diverged" in str(alone.value)
    assert results[1].error == str(alone.value) and results[1].error_type == "DivergenceError"


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"lab": 3.0}, "a lab must be a registered name, 'FILE.py:CLASS', 'MODULE:CLASS', a Lab subclass or a Lab"),
        ({"lab": "pendulm"}, "unknown lab 'pendulm'; use one of dc_motor, .*, or FILE.py:CLASS"),
        ({"controller": object()}, "each member gets its own"),
        ({"nthread": -1}, "nthread must be an integer >= 0"),
        ({"chunk": 0}, "chunk must be an integer >= 1"),
        ({"members": [{"seed": 1}]}, "reglab.simulation.engine.Member"),
    ],
)
def test_bad_arguments_are_refused_by_name(kwargs, words):
    arguments = {"lab": "pendulum", "members": [Member()], **kwargs}
    with pytest.raises(reglab.ReglabError, match=words):
        run_members(arguments.pop("lab"), arguments.pop("members"), **arguments)


def test_a_lab_class_or_instance_runs_the_members_the_name_does():
    from reglab.labs.pendulum import PendulumLab

    members = [Member(seed=1), Member(overrides={"q_theta": 800.0}, seed=2)]
    by_name = run_members("pendulum", members, params="physical", duration=1.0)
    by_class = run_members(PendulumLab, members, params="physical", duration=1.0)
    by_instance = run_members(PendulumLab("physical"), members, duration=1.0)
    for results in (by_class, by_instance):
        assert [r.metrics for r in results] == [r.metrics for r in by_name]
    # An instance's own overrides hold for every member, under the member's own.
    instance = run_members(PendulumLab("physical", {"m": 1.1}), members, duration=1.0)
    named = run_members(
        "pendulum", [Member({"m": 1.1, **m.overrides}, seed=m.seed) for m in members], params="physical", duration=1.0
    )
    assert [r.metrics for r in instance] == [r.metrics for r in named]
    assert [r.member for r in instance] == members
    lab = PendulumLab()
    lab.scenarios["mine"] = lab.scenarios["balance"]
    with pytest.raises(reglab.ReglabError, match=r"does not have the scenarios added .* \(mine\); make them in"):
        run_members(lab, members)
    with pytest.raises(reglab.ReglabError, match="pass params and overrides when the lab is given by name or class"):
        run_members(PendulumLab(), members, params="physical")


@pytest.mark.parametrize(
    ("lab", "scenario"),
    [
        ("pendulum", None),
        ("tanks", None),
        ("tanks", "integral"),
        ("dc_motor", None),
        ("fivebar", None),
        ("furuta", None),
        ("furuta", "balance"),
    ],
)
def test_the_labs_own_controllers_step_as_one_batch_and_stay_bit_for_bit(lab, scenario, monkeypatch):
    # One law (the controllers' step_batch) steps these members, not a loop over them.
    from reglab.simulation.loop import OneLaw

    used = []
    original = OneLaw.reset
    monkeypatch.setattr(OneLaw, "reset", lambda *a: used.append(a) or original(*a))
    parameter, values = told(lab)
    members = [
        Member(seed=7),
        Member(overrides={parameter: values[0]}, seed=8),
        Member(overrides={parameter: values[1]}, seed=9),
    ]
    results = run_members(lab, members, scenario=scenario, keep_trajectories=True)
    assert len(used) == 1
    for member, result in zip(members, results, strict=True):
        assert_same_as_single_run(lab, scenario, result, overrides=dict(member.overrides) or None, seed=member.seed)


# Each law is written once over a member axis (one controller: one member).  A stack of members is one
# object; each of its rows must be that member's own controller, stepped alone, bit for bit: stacking
# must neither mix the members' settings nor their states, whatever branches each member takes.


def stack_of(controllers):
    stacked = type(controllers[0]).stack([copy_of(c) for c in controllers])
    assert stacked is not None and stacked.size == len(controllers)
    stacked.reset()
    for c in controllers:
        c.reset()
    return stacked


def test_a_stack_of_observers_is_its_members_stepped_alone():
    from reglab.controllers.state_feedback import ObserverStateFeedback

    from reglab.simulation.run import prepare

    # Three tanks controllers with integral action (and its anti-windup), for different weights; clamped inputs.
    setups = [prepare("tanks", "integral", overrides={"q_level": q}) for q in (300.0, 1000.0, 3000.0)]
    alone = [s.controller for s in setups]
    stacked = stack_of(alone)
    assert isinstance(stacked, ObserverStateFeedback)
    rng = np.random.default_rng(0)
    ny, nr = alone[0]._sizes[2], alone[0]._sizes[3]
    for k in range(200):
        Y = rng.uniform(0.0, 2.0, size=(3, ny))
        R = np.full((3, nr), 1.0 + 0.5 * (k > 100))
        U = stacked.step_batch(k * 1.0, Y, R)
        for j, c in enumerate(alone):
            np.testing.assert_array_equal(U[j], c.step(k * 1.0, Y[j], R[j]))
            np.testing.assert_array_equal(stacked.state_estimates[j], c.state_estimate)
            np.testing.assert_array_equal(stacked.signals_batch()[j], c.signals())
    assert (U == np.stack([c.high[0] for c in alone])).any()  # the clamp was exercised


def copy_of(controller):
    import copy

    return copy.deepcopy(controller)


def test_a_stack_of_pids_is_its_members_stepped_alone():
    from reglab.controllers.pid import PID

    # Gains, filters, setpoint weights and limits that differ per member; a reference step that saturates.
    alone = [
        PID(2.0, 4.0, 0.1, sample_time=0.01, tf=0.02, b=0.8, c=0.5, u_min=-1.0, u_max=1.0),
        PID(5.0, 1.0, 0.0, sample_time=0.01, u_min=-3.0, u_max=3.0),
        PID(0.5, 0.0, 0.2, sample_time=0.01, tf=0.0, kt=3.0),
    ]
    stacked = stack_of(alone)
    rng = np.random.default_rng(1)
    saturated = False
    for k in range(300):
        Y = rng.normal(0.0, 0.3, size=(3, 1))
        R = np.full((3, 1), 2.0 if k > 50 else 0.0)
        U = stacked.step_batch(0.01 * k, Y, R)
        for j, c in enumerate(alone):
            assert U[j, 0] == c.update(float(R[j, 0]), float(Y[j, 0]))
            assert tuple(stacked.signals_batch()[j]) == tuple(c.signals())
            saturated |= U[j, 0] in (c.u_min[0], c.u_max[0])
    assert saturated  # the anti-windup path was exercised
    # A PID started bumplessly (a supervisor's switch), or on another sample time, is stepped on its own.
    bumpless = PID(1.0, 1.0, sample_time=0.01)
    bumpless.reset(u0=0.5, y0=0.0, r0=0.0)
    assert PID.stack([bumpless, PID(1.0, sample_time=0.01)]) is None
    assert PID.stack([PID(1.0, sample_time=0.01), PID(1.0, sample_time=0.02)]) is None


@pytest.mark.parametrize("mapping", ["thesis", "jacobian"])
def test_a_stack_of_task_space_pids_is_its_members_stepped_alone(mapping):
    from reglab.simulation.run import prepare

    setups = [prepare("fivebar", overrides={"controller": mapping, "K2": k}) for k in (1920.0, 2400.0, 2880.0)]
    alone = [s.controller for s in setups]
    stacked = stack_of(alone)
    rng = np.random.default_rng(2)
    base = np.array([0.0, 0.25, 0.1, 0.25, 0.05, 0.4])  # elbows and tip (m), jittered around a pose
    for k in range(400):
        Y = base + rng.normal(0.0, 0.05, size=(3, 6))
        if k % 50 == 0:
            Y[0, 4:6] = Y[0, 2:4]  # the tip on an elbow: a singular matrix
        R = np.tile([0.1, 0.35], (3, 1))
        U = stacked.step_batch(0.01 * k, Y, R)
        for j, c in enumerate(alone):
            np.testing.assert_array_equal(U[j], c.step(0.01 * k, Y[j], R[j]))
            np.testing.assert_array_equal(stacked.signals_batch()[j], c.signals())
    # The damped inverse and the torque bound (with the integrators' back-calculation) were exercised, and
    # each row of the stack counted its own.
    assert all(c.damped_samples[0] > 0 and c.saturated_samples[0] > 0 for c in alone)
    assert list(stacked.damped_samples) == [c.damped_samples[0] for c in alone]
    assert list(stacked.saturated_samples) == [c.saturated_samples[0] for c in alone]


@pytest.mark.parametrize(("params", "literal"), [("thesis", False), ("qube-servo-2", False), ("thesis", True)])
def test_a_stack_of_swing_up_supervisors_is_its_members_stepped_alone(params, literal):
    from reglab.simulation.run import prepare

    told = ({}, {"q_pendulum": 80.0}, {"controllerswitchvalue": 0.3, "swingup_energy": "available"})
    alone = [prepare("furuta", params=params, overrides=o).controller for o in told]
    if literal:  # the thesis's text read literally, in every member
        for c in alone:
            c.swing_up.literal = True
    stacked = stack_of(alone)
    # The outputs a swing-up meets: each member's own run, jittered; knocked over halfway, to fall and recover.
    runs = [reglab.run("furuta", params=params, overrides=o or None).trajectory.values("output") for o in told]
    n = min(len(r) for r in runs)
    rng = np.random.default_rng(0)
    for i in range(n):
        Y = np.stack([r[i] for r in runs]) + rng.normal(0.0, 0.02, size=(3, runs[0].shape[1]))
        if n // 2 <= i < n // 2 + 40:
            Y[:, 1] += 1.5  # rad: past the fall angle
        U = stacked.step_batch(0.005 * i, Y, np.zeros((3, 0)))
        for j, c in enumerate(alone):
            np.testing.assert_array_equal(U[j], c.step(0.005 * i, Y[j], np.zeros(0)))
            np.testing.assert_array_equal(stacked.signals_batch()[j], c.signals())
    assert all(c.falls[0] >= 1 and c.captures[0] >= 2 for c in alone)  # caught, fell, caught again
    assert list(stacked.falls) == [c.falls[0] for c in alone]


def test_the_one_member_views_write_through_and_refuse_what_would_be_a_copy():
    """One member's samples go through flat memoryviews of the trajectory blocks (reglab.simulation.plants.flat_view):
    a write lands in the block, and an array whose flat view numpy would have to copy is refused, not
    silently written to a copy."""
    from reglab.simulation.plants import flat_view

    block = np.zeros((1, 3, 2))
    view = flat_view(block)
    view[3] = 2.5
    assert block[0, 1, 1] == 2.5
    with pytest.raises(RuntimeError, match="C-contiguous float64"):
        flat_view(np.zeros((3, 4))[:, ::2])
    with pytest.raises(RuntimeError, match="C-contiguous float64"):
        flat_view(np.zeros(3, dtype=np.float32))
