"""The Environment and WrenchSetpoint FMU classes in process: outputs = the pure model, feed-through,
the push's timing, errors."""

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.common.vocabulary import ENVIRONMENT_WRENCH as WRENCH_OUTPUTS
from fmus.common.vocabulary import POSE as POSE_INPUTS
from fmus.common.vocabulary import TWIST as TWIST_INPUTS
from fmus.controllers.wrench_setpoint.table import WRENCH_SETPOINT_VARIABLES
from fmus.controllers.wrench_setpoint.wrench_setpoint_fmu import WrenchSetpoint
from fmus.environment.contact import contact_force
from fmus.environment.environment_fmu import Environment
from fmus.environment.table import ENVIRONMENT_VARIABLES, plane_contact


def start(cls, **values):
    slave = cls(instance_name="test")
    slave.enter_initialization_mode()
    for name, value in values.items():
        _var(slave, name).setter(value)
    slave.exit_initialization_mode()
    return slave


def _var(slave, name):
    return next(var for var in slave.vars.values() if var.name == name)


def get(slave, name):
    return _var(slave, name).getter()


def test_tables_have_units_and_the_wrench_depends_on_pose_and_twist():
    for var in (*ENVIRONMENT_VARIABLES, *WRENCH_SETPOINT_VARIABLES):
        assert var.unit, var.name
    deps = {v.name: set(v.depends_on) for v in ENVIRONMENT_VARIABLES if v.causality == "output"}
    for name in WRENCH_OUTPUTS:
        assert deps[name] == set(POSE_INPUTS + TWIST_INPUTS)
    assert deps["push"] == set()


def test_outputs_are_the_model_and_follow_new_inputs_at_once():
    env = start(Environment, plane_z=1.5, tool_z=0.0, tool_x=0.1)
    assert get(env, "f_z") == 0.0  # the nominal pose (z = 1.4) is 0.1 m below the plane
    pose = np.array([0.0, 0.0, 1.5003, 0.01, -0.02, 0.0])
    twist = np.array([0.01, -0.02, 0.001, 0.0, 0.1, 0.2])
    for name, value in zip(POSE_INPUTS + TWIST_INPUTS, [*pose, *twist], strict=True):
        _var(env, name).setter(float(value))
    # direct feed-through: read after the set, no step
    expected = contact_force(plane_contact(env.values), pose, twist)
    got = [get(env, n) for n in WRENCH_OUTPUTS]
    np.testing.assert_allclose(got, [*expected.force, *expected.moment], rtol=1e-14)
    assert get(env, "normal_force") == pytest.approx(expected.normal_force) and expected.normal_force > 2e3
    assert get(env, "penetration") == pytest.approx(expected.penetration)
    assert env.do_step(0.0, 1e-3)
    np.testing.assert_allclose([get(env, n) for n in WRENCH_OUTPUTS], got, rtol=1e-14)


def test_push_is_that_of_the_end_of_the_step():
    env = start(Environment, push_force=400.0, push_dir_x=1.0, push_dir_z=0.0, push_start=0.01,
                push_duration=0.02)
    assert env.do_step(0.0, 0.009) and get(env, "f_x") == 0.0
    assert env.do_step(0.009, 0.002) and get(env, "f_x") == 400.0 and get(env, "push") == 400.0
    assert env.do_step(0.011, 0.02) and get(env, "f_x") == 0.0


def test_bad_parameter_fails_the_step_with_its_name():
    env = Environment(instance_name="env")
    env.enter_initialization_mode()
    _var(env, "stiffness").setter(-5.0)
    with pytest.raises(ModelError, match="initialisation failed: .*stiffness"):
        get(env, "f_z")  # the get that runs the set-up raises: fmi2Error from that call


def test_wrench_setpoint_ramps_holds_and_releases():
    ws = start(WrenchSetpoint, f_d_z_hold=2000.0, t_start=0.1, duration=0.4, ramp=0.1)
    assert get(ws, "f_d_z") == 0.0
    for t0, h, expected in ((0.0, 0.15, 1000.0), (0.15, 0.15, 2000.0), (0.3, 0.15, 1000.0), (0.45, 0.1, 0.0)):
        assert ws.do_step(t0, h)
        assert get(ws, "f_d_z") == pytest.approx(expected)
        assert get(ws, "f_d_x") == 0.0
    with pytest.raises(ModelError, match="ramp"):
        start(WrenchSetpoint, ramp=1.0)
