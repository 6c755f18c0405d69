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


def test_a_gain_sweep_shares_one_plant_model_and_designs_the_kalman_filter_once(monkeypatch):
    # Members that differ in a controller parameter share the plant model (its model, ports, operating points
    # and linearizations: one linearization for all) and its scenarios; the Kalman design (the same
    # linearization and noise) is remembered by value, each LQ design made anew.
    from reglab.labs.pendulum import PendulumPlant

    from reglab.model.plant_model import MujocoPlantModel

    built, linearized = [], []
    monkeypatch.setattr(
        PendulumPlant, "build_model", lambda self: built.append(1) or MujocoPlantModel.build_model(self)
    )
    original = PendulumPlant._linearize
    monkeypatch.setattr(PendulumPlant, "_linearize", lambda self, *a: linearized.append(a) or original(self, *a))
    members = [Member(overrides={"q_theta": q}, seed=k) for k, q in enumerate((500.0, 1000.0, 2000.0))]
    with design_memo() as store:
        results = run_members("pendulum", members)
        assert all(r.error is None for r in results)
        assert len(built) == 1 and len(linearized) == 1
        kalman = [k for k in store if k[1] == "sampled_kalman"]
        lq = [k for k in store if k[1] == "sampled_lq"]
        assert len(kalman) == 1 and len(lq) == 3


def test_a_sweep_makes_a_plant_model_once_per_value_of_the_plant_parameters():
    from reglab.labs.tanks import TanksLab

    from reglab.simulation.run import SetupCache

    cache = SetupCache()
    labs = [cache.lab(TanksLab, None, values) for values in ({}, {"q_level": 10.0}, {"gamma1": 0.35}, {"gamma1": 0.35})]
    # Equal plant parameters, one plant model (and one compiled MjModel); a plant parameter makes another.
    assert labs[0].plant is labs[1].plant and labs[2].plant is labs[3].plant and labs[0].plant is not labs[2].plant
    # The operating point's pumps are read by the model's keyframe (the plant model's also_reads).
    pumped = cache.lab(TanksLab, None, {"pump1_op": 3.5})
    assert pumped.plant is not labs[0].plant
    assert pumped.plant.x0[0] != labs[0].plant.x0[0]
    # Every piece shared is the one a lab made on its own would have.
    for made in labs:
        alone = TanksLab(None, dict(made.params.as_dict()))
        assert made.plant.states.names == alone.plant.states.names
        np.testing.assert_array_equal(made.plant.x0, alone.plant.x0)
        assert made.scenarios.keys() == alone.scenarios.keys()
        assert made.scenario("far") == alone.scenario("far")


def test_labs_sharing_scenarios_each_have_their_own_mapping():
    from reglab.labs.pendulum import PendulumLab

    from reglab.simulation.run import SetupCache

    cache = SetupCache()
    first, second = cache.lab(PendulumLab, None, {}), cache.lab(PendulumLab, None, {"q_theta": 10.0})
    assert first.scenario("balance") is second.scenario("balance")  # shared: one made
    first.scenarios["mine"] = first.scenario("balance")  # a script adds a scenario to one lab
    assert "mine" not in second.scenarios and "mine" not in cache.lab(PendulumLab, None, {}).scenarios
    # The tanks' scenarios read far_reference (a scenario parameter): another value, other scenarios.
    from reglab.labs.tanks import TanksLab

    near, far = cache.lab(TanksLab, None, {}), cache.lab(TanksLab, None, {"far_reference": 1.0})
    assert near.plant is far.plant and near.scenario("far") != far.scenario("far")


def test_linearizations_are_made_once_per_plant_model_and_each_caller_gets_its_own_copy():
    from reglab.labs.pendulum import PendulumLab

    from reglab.simulation.run import SetupCache

    cache = SetupCache()
    first, second = cache.lab(PendulumLab, None, {}), cache.lab(PendulumLab, None, {"q_theta": 10.0})
    a, b = first.linearize("upright"), second.linearize("upright")
    assert a is not b and np.array_equal(a.A, b.A)
    a.A[0, 0] = 99.0  # the caller's copy
    assert second.linearize("upright").A[0, 0] == 0.0
    fresh = PendulumLab().linearize("upright")
    for m in "ABCD":
        np.testing.assert_array_equal(getattr(b, m), getattr(fresh, m))
