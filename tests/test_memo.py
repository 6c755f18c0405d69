"""reglab.simulation.memo: a sweep's designs and linearizations are computed once per distinct input, and only then."""

from __future__ import annotations

import numpy as np
import pytest

from reglab.simulation.engine import Member, run_members
from reglab.simulation.memo import design_memo, memoized

calls: list[tuple] = []


@memoized
def scaled(A, factor, *, plant=None):
    calls.append((A.copy(), factor))
    return {"A": A * factor}


@pytest.fixture(autouse=True)
def fresh():
    calls.clear()


def test_outside_a_memo_every_call_computes():
    A = np.eye(2)
    scaled(A, 2.0)
    scaled(A, 2.0)
    assert len(calls) == 2


def test_inside_a_memo_equal_arguments_compute_once_and_each_caller_gets_its_own_copy():
    A = np.eye(2)
    with design_memo():
        first = scaled(A, 2.0)
        first["A"][0, 0] = 99.0  # the caller's copy; the remembered result is untouched
        second = scaled(A.copy(), 2.0)
        assert len(calls) == 1 and second["A"][0, 0] == 2.0
        # Values that differ in their last bit, or only in the sign of a zero, are other arguments.
        scaled(A, np.nextafter(2.0, 3.0))
        scaled(np.array([[-0.0, 0.0], [0.0, 1.0]]) + A, 2.0)
        scaled(-0.0 * A, 2.0)
        scaled(0.0 * A, 2.0)
        assert len(calls) == 5
    scaled(A, 2.0)  # the memo is gone with its block
    assert len(calls) == 6


def test_an_argument_that_cannot_be_a_key_is_computed_every_time():
    A = np.eye(2)
    with design_memo():
        scaled(A, 2.0, plant=object())
        scaled(A, 2.0, plant=object())
    assert len(calls) == 2


def test_a_gain_sweep_linearizes_once_and_designs_the_kalman_filter_once():
    # The engine's memo joins an outer one: its store then shows what was computed, one entry per computation.
    members = [Member(overrides={"q_theta": q}, seed=k) for k, q in enumerate((500.0, 1000.0, 2000.0))]
    with design_memo() as store:
        results = run_members("pendulum", members)
    assert all(r.error is None for r in results)
    computed = [key[1] for key in store]
    assert computed.count("linearize") == 1  # one plant, one operating point
    assert computed.count("sampled_kalman") == 1  # one noise model
    assert computed.count("sampled_lq") == 3  # one per weight


def model_bytes(model) -> bytes:
    import mujoco

    buffer = np.empty(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return buffer.tobytes()


def test_a_sweep_compiles_a_model_once_per_value_of_the_parameters_it_is_made_from():
    from reglab.model.registry import load_lab

    with design_memo() as store:
        gains = [load_lab("pendulum", None, {"q_theta": q}) for q in (500.0, 1000.0)]  # not in the model
        masses = [load_lab("pendulum", None, {"m": m}) for m in (0.9, 1.1)]  # in the model
        again = load_lab("pendulum", None, {"m": 1.1, "q_theta": 700.0})
    assert gains[0].model is gains[1].model
    assert masses[0].model is not masses[1].model and again.model is masses[1].model
    assert sum(1 for key in store if "model" in key) == 3
    for lab in (*gains, *masses, again):  # each the model a build outside any memo makes
        fresh = load_lab("pendulum", None, lab.params.as_dict())
        assert model_bytes(lab.model) == model_bytes(fresh.model)


def test_each_path_through_a_labs_model_edit_is_told_apart():
    # The Furuta's drive changes which parameters its model is made from (the motor's only with a motor).
    from reglab.model.registry import load_lab

    with design_memo():
        labs = [load_lab("furuta", s, o) for s in ("thesis", "qube-servo-2") for o in ({}, {"motor_resistance": 9.0})]
    for lab in labs:
        fresh = load_lab("furuta", lab.parameter_set, lab.params.as_dict())
        assert model_bytes(lab.model) == model_bytes(fresh.model)
    assert labs[0].model is labs[1].model  # the thesis's torque drive does not read the motor
    assert labs[2].model is not labs[3].model


def test_labs_whose_definitions_read_none_of_their_differences_share_one():
    # The pendulum's ports and scenarios are made from its plant parameters; an LQ weight only reaches
    # the controller's design, later.
    from reglab.model.registry import load_lab

    with design_memo():
        gains = [load_lab("pendulum", None, {"q_theta": q}) for q in (500.0, 1000.0)]
        masses = [load_lab("pendulum", None, {"m": m}) for m in (0.9, 1.1)]
    assert gains[0].scenario(None) is gains[1].scenario(None) and gains[0].outputs is gains[1].outputs
    gains[0].scenarios["mine"] = gains[0].scenario(None)  # each lab has its own mapping
    assert "mine" not in gains[1].scenarios
    with design_memo():  # the one a later lab shares is the definition's, not the first lab's
        first = load_lab("pendulum", None, {"q_theta": 500.0})
        first.scenarios["mine"] = first.scenario(None)
        assert "mine" not in load_lab("pendulum", None, {"q_theta": 900.0}).scenarios
    del gains[0].scenarios["mine"]
    assert masses[0].scenario(None) is not masses[1].scenario(None)
    for lab in (*gains, *masses):  # each what a lab made outside any memo has
        fresh = load_lab("pendulum", None, lab.params.as_dict())
        assert lab.scenarios == fresh.scenarios
        assert [p.name for p in lab.outputs] == [p.name for p in fresh.outputs]
        assert np.array_equal(lab.initial_state(lab.scenario(None)), fresh.initial_state(fresh.scenario(None)))
    # A scenario made from a parameter that differs is not shared: the far step of the tanks.
    with design_memo():
        near, far = (load_lab("tanks", None, {"far_reference": r}) for r in (0.5, 0.6))
    assert near.scenarios != far.scenarios
    assert far.scenarios == load_lab("tanks", None, {"far_reference": 0.6}).scenarios


def test_a_parameters_method_counts_as_reading_every_parameter():
    from reglab.labs.tanks import TanksParameters

    from reglab.simulation.memo import ReadRecorder

    recorder = ReadRecorder(TanksParameters())
    assert recorder.A1 > 0
    assert recorder.names == {"A1"} and not recorder.everything
    recorder.check()  # it reads what it likes
    assert recorder.everything
    outer = ReadRecorder(TanksParameters())
    inner = ReadRecorder(outer)
    assert inner.a2 > 0
    assert inner.names == outer.names == {"a2"}


def test_labs_sharing_a_definition_share_its_linearization_each_with_its_own_copy():
    from reglab.model.registry import load_lab

    with design_memo() as store:
        first, second = (load_lab("tanks", None, {"q_level": q}) for q in (1.0, 2.0))
        a = first.linearize("x0")
        a.A[0, 0] = 99.0  # the caller's copy
        b = second.linearize("x0")
        discrete = second.linearize("x0", dt=1.0)
    assert sum(1 for key in store if key[0] == "lab linearization") == 2
    fresh = load_lab("tanks", None, {"q_level": 2.0})
    for shared, made in ((b, fresh.linearize("x0")), (discrete, fresh.linearize("x0", dt=1.0))):
        for name in "ABCD":
            assert np.array_equal(getattr(shared, name), getattr(made, name))
        assert shared.dt == made.dt
