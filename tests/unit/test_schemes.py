"""The control schemes as values: the user-facing names parse and print unchanged, and each
scheme's connections feed exactly the inputs its controller FMU and the actuators declare."""

from __future__ import annotations

import pytest

from fmus.common import vocabulary as vocab
from fmus.common.schemes import SCHEMES, Scheme
from fmus.controllers.force_controller.table import FORCE_CONTROLLER_VARIABLES
from fmus.controllers.rate_controller.table import RATE_CONTROLLER_VARIABLES
from fmus.hydraulics import valves
from fmus.hydraulics.table import VARIABLES as ACTUATOR_VARIABLES

TABLES = {vocab.RATE_CONTROLLER.name: RATE_CONTROLLER_VARIABLES,
          vocab.FORCE_CONTROLLER.name: FORCE_CONTROLLER_VARIABLES}


def _names(table, causality):
    return {v.name for v in table if v.causality == causality}


def test_the_names_are_the_contract():
    assert [str(s) for s in SCHEMES] == ["rate", "force"]
    assert Scheme.parse("force") is Scheme.FORCE and f"{Scheme.RATE}" == "rate"
    assert {"rate": 1}[Scheme.RATE] == 1 and Scheme.FORCE == "force"  # keys of tables and CSV values
    with pytest.raises(ValueError, match=r"unknown scheme 'speed' \(expected one of \['rate', 'force'\]\)"):
        Scheme.parse("speed")


def test_controller_of_each_scheme():
    assert Scheme.of_controller("RateController") is Scheme.RATE
    assert Scheme.of_controller("ForceController") is Scheme.FORCE
    with pytest.raises(ValueError, match="Setpoint"):
        Scheme.of_controller("Setpoint")


@pytest.mark.parametrize("scheme", SCHEMES)
def test_connections_feed_every_controller_input_once(scheme: Scheme):
    table = TABLES[scheme.controller.name]
    conns = scheme.connections()
    fed = [c.dst_var for c in conns if c.dst == vocab.CONTROLLER]
    assert len(fed) == len(set(fed))
    # every input but the commanded wrench (a force_command component's, when present)
    assert set(fed) == _names(table, "input") - set(vocab.COMMANDED_WRENCH)
    assert {c.src_var for c in conns if c.src == vocab.CONTROLLER} <= _names(table, "output")


@pytest.mark.parametrize("scheme", SCHEMES)
def test_connections_drive_the_valve_input_of_the_schemes_valve(scheme: Scheme):
    conns = scheme.connections()
    inputs = _names(ACTUATOR_VARIABLES, "input")
    for act in vocab.ACTUATORS:
        fed = {c.dst_var for c in conns if c.dst == act}
        assert fed <= inputs
        # the actuator table documents which input each valve type reads
        valve_input = "i" if scheme.valve_type == valves.SERVO else "xs_cmd"
        assert valve_input in fed and ({"i", "xs_cmd"} - {valve_input}).isdisjoint(fed)
    assert scheme.valve_type in valves.VALVE_TYPES
    # the linear models' spool states per limb: second-order servovalve, first-order proportional
    assert scheme.valve_order == (2 if scheme.valve_type == valves.SERVO else 1)


def test_connections_refuse_a_wrong_number_of_actuators():
    with pytest.raises(ValueError, match="expected 6 actuators, got 2"):
        Scheme.RATE.connections(actuators=("a", "b"))
