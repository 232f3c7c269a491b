"""The value table of every FMU (fmus/common/slave.py `ValueTable`) and the hot paths built on it:
Reals in one array at their value reference, the prepared accessors the export library uses, the
one-sum input check, and the FMU state taken from the table."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from fmus.common.slave import ValueTable, real_index, real_slots
from fmus.common.variables import Variable
from fmus.hydraulics.hydraulic_actuator_fmu import HydraulicActuator
from fmus.platform_dynamics.platform_dynamics_fmu import PlatformDynamics

TABLE = (
    Variable("k", "parameter", 2.0, "1", "gain"),
    Variable("mode", "parameter", 3, "", "an Integer"),
    Variable("u[1]", "input", 0.5, "1", "input 1"),
    Variable("flag", "parameter", True, "", "a Boolean"),
    Variable("u[2]", "input", -1.5, "1", "input 2"),
    Variable("y", "output", 0.0, "1", "output"),
)


def test_reals_sit_at_their_value_reference_and_read_back_as_python_floats() -> None:
    table = ValueTable(TABLE)
    assert table.reals.dtype == np.float64 and table.reals.shape == (len(TABLE),)
    for vr, var in enumerate(TABLE):
        value = table[var.name]
        assert value == var.start and type(value) is type(var.start)  # float, int, bool as declared
        if var.type == "Real":
            assert table.reals[vr] == var.start
    table["u[2]"] = 7.25
    assert table.reals[4] == 7.25 and table["u[2]"] == 7.25
    table.reals[0] = -3.0  # what the export library does in place
    assert table["k"] == -3.0 and type(table["k"]) is float
    assert list(table) == [v.name for v in TABLE] and len(table) == len(TABLE)


def test_a_deep_copy_is_a_plain_dict_and_update_restores_in_place() -> None:
    table = ValueTable(TABLE)
    reals = table.reals
    saved = copy.deepcopy(table)
    assert type(saved) is dict and saved == {v.name: v.start for v in TABLE}
    table["y"] = 99.0
    table["mode"] = 5
    table.update(saved)
    assert table.reals is reals  # the array the bridge holds is never replaced
    assert table["y"] == 0.0 and table["mode"] == 3
    with pytest.raises(TypeError):
        del table["y"]


def test_slots_are_slices_for_consecutive_reals_and_index_arrays_otherwise() -> None:
    assert real_slots(TABLE, ["y"]) == slice(5, 6)
    assert np.array_equal(real_slots(TABLE, ["u[1]", "u[2]"]), [2, 4])
    assert np.array_equal(real_index(TABLE, ["u[2]", "k"]), [4, 0])
    with pytest.raises(KeyError):
        real_slots(TABLE, ["mode"])  # not a Real


def _ready_actuator() -> HydraulicActuator:
    slave = HydraulicActuator(instance_name="limb")
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    return slave


def test_prepared_accessors_hand_out_the_array_of_reals_and_keep_the_flags() -> None:
    slave = _ready_actuator()
    vr = {var.name: i for i, var in enumerate(slave.VARIABLES)}
    hook, reals = slave.real_writer((vr["L"], vr["Ldot"]))
    assert reals is slave.values.reals
    before = slave.values["F"]
    reals[vr["Ldot"]] = 0.05  # as the bridge writes, then calls the hook
    hook()
    read, same = slave.real_reader((vr["F"],))
    assert same is reals
    read()  # feed-through: F now has the damping of the new rate, without a step
    assert slave.values["F"] == pytest.approx(before - slave.params.c * 0.05, rel=1e-12)
    assert slave.real_reader((vr["valve_type"],)) is None  # an Integer: the general path


def test_finite_inputs_whose_sum_overflows_are_not_refused() -> None:
    """The input check sums the inputs first; an overflowing sum of finite values must not refuse."""
    slave = _ready_actuator()
    slave.values["i"] = 1.5e308  # saturates the servovalve: a legal, finite command
    slave.values["xs_cmd"] = 1.5e308  # unused by the servovalve
    assert slave.do_step(0.0, 1e-4)
    assert math.isfinite(slave.values["F"])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_input_is_named_and_the_step_refused(bad: float) -> None:
    slave = PlatformDynamics(instance_name="platform")
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    y = slave.y.copy()
    slave.values["m_ext_y"] = bad
    assert not slave.do_step(0.0, 1e-4)
    assert np.array_equal(slave.y, y)  # state kept
    message = slave.log_queue[-1].msg
    assert f"input m_ext_y is not finite ({bad})" in message


def test_fmu_state_round_trip_restores_the_array_in_place() -> None:
    slave = _ready_actuator()
    reals = slave.reals
    state = slave._get_fmu_state()
    before = reals.copy()
    slave.values["i"] = 0.01
    for k in range(5):
        slave.do_step(k * 1e-4, 1e-4)
    assert not np.array_equal(reals, before)
    slave._set_fmu_state(slave._fmu_state_from_bytes(slave._fmu_state_to_bytes(state)))
    assert slave.reals is reals and np.array_equal(reals, before)
    assert slave.state_values == state["model.state_values"]
