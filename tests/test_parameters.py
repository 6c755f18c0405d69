"""Typed parameters: a frozen declaration per lab that drives --set, reglab list and validation."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import ClassVar

import pytest
from reglab.labs.pendulum import PendulumLab, PendulumParameters

import reglab
from reglab.model.parameters import GROUPS


def test_parameters_are_typed_frozen_and_read_by_name():
    lab = reglab.load_lab("pendulum", "physical", {"m": "0.5"})
    p = lab.params
    assert isinstance(p, PendulumParameters) and p.g == 9.81 and p.m == 0.5 and isinstance(p.m, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.m = 3.0  # type: ignore[misc]
    with pytest.raises(AttributeError):
        _ = p.mass  # type: ignore[attr-defined]
    assert p.as_dict()["m"] == 0.5 and p.replace(m=1.0).m == 1.0 and p.m == 0.5


def test_every_value_is_checked_when_the_parameters_are_made():
    with pytest.raises(
        reglab.ReglabError, match=r"parameter m = -1 is not accepted; use a number in \[1e-06, 10000\] kg"
    ):
        PendulumParameters(m=-1)
    with pytest.raises(reglab.ReglabError, match=r"J = 0.5 kg m\^2 is below m \(H/2\)\^2 = 1 kg m\^2"):
        PendulumParameters(J=0.5)  # a check across parameters
    with pytest.raises(
        reglab.ReglabError, match="parameter motor = 'steam' is not accepted; use one of plugin, native"
    ):
        reglab.load_lab("dc_motor", overrides={"motor": "steam"})


def test_a_misspelt_name_in_a_parameter_set_is_an_error_when_the_lab_is_defined():
    with pytest.raises(TypeError, match=r"parameter set 'heavy': unknown parameter 'mass' for lab pendulum"):

        class Heavy(PendulumLab):
            parameter_sets: ClassVar[Mapping[str, Mapping[str, float | str]]] = {"heavy": {"mass": 2.0}}

    with pytest.raises(TypeError, match=r"parameter set 'far': parameter g = 1000 is not accepted"):

        class Far(PendulumLab):
            parameter_sets: ClassVar[Mapping[str, Mapping[str, float | str]]] = {"far": {"g": 1000}}


@pytest.mark.parametrize("name", reglab.lab_names())
def test_every_parameter_is_declared_fully_and_every_set_names_only_changes(name):
    cls = reglab.lab_class(name)
    declared = cls.parameter_type.declaration()
    for info in declared.values():
        assert info.group in GROUPS and info.description, info.name
        assert (info.choices is not None) or info.low <= info.default <= info.high, info.name
    for set_name, values in cls.parameter_sets.items():
        same = [k for k, v in values.items() if declared[k].parse(v) == declared[k].default]
        assert not same, f"{name} set {set_name} repeats defaults: {same}"
    assert cls.default_parameter_set in cls.parameter_sets
    lab = cls()
    assert set(lab.params.as_dict()) == set(declared)
