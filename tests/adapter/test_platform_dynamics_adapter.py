"""PlatformDynamics adapter in process: parameters, sub-stepping, outputs, error handling."""

import math

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.common.kinematics import Geometry, inverse_kinematics, limb_rates
from fmus.common.parameters import REFERENCE
from fmus.common.substeps import substeps
from fmus.common.variables import names
from fmus.platform_dynamics.platform_dynamics_fmu import PlatformDynamics
from fmus.platform_dynamics.rigid_body import RigidBodyModel, RigidBodyParameters, holding_forces
from fmus.platform_dynamics.table import VARIABLES

GEOM = Geometry.reference()
PARAMS = RigidBodyParameters.from_platform(REFERENCE)
NOMINAL = np.array(REFERENCE.nominal_pose)
STATE_NAMES = ("x", "y", "z", "alpha", "beta", "gamma", "vx", "vy", "vz", "wx", "wy", "wz")


def make(**values) -> PlatformDynamics:
    slave = PlatformDynamics(instance_name="pd")
    slave.values.update(values)
    slave.setup()
    return slave


def state_of(slave: PlatformDynamics) -> np.ndarray:
    return np.array([slave.values[n] for n in STATE_NAMES])


def test_every_real_variable_has_a_unit_and_outputs_have_no_feedthrough():
    for var in VARIABLES:
        assert var.unit, var.name
        if var.causality == "output":
            assert var.depends_on == ()
    assert {v.name for v in VARIABLES if v.causality == "input"} == {
        *names("F", 6), "f_ext_x", "f_ext_y", "f_ext_z", "m_ext_x", "m_ext_y", "m_ext_z"}


def test_default_parameters_reproduce_the_reference_geometry():
    slave = make()
    np.testing.assert_allclose(slave.model.geometry.p_base_joint, GEOM.p_base_joint, atol=1e-15)
    np.testing.assert_allclose(slave.model.geometry.q_top_joint, GEOM.q_top_joint, atol=1e-15)
    np.testing.assert_allclose(slave.vec("L", 6), inverse_kinematics(GEOM, NOMINAL).length)
    np.testing.assert_allclose(state_of(slave)[:6], NOMINAL)
    np.testing.assert_allclose(slave.vec("Ldot", 6), 0.0)


def test_holding_forces_hold_the_pose():
    slave = make()
    slave.set_vec("F", holding_forces(GEOM, PARAMS, NOMINAL))
    t = 0.0
    for _ in range(100):
        slave.step(t, 1e-3)
        t += 1e-3
    np.testing.assert_allclose(state_of(slave)[:6], NOMINAL, atol=1e-9)


@pytest.mark.parametrize(("h", "h_internal", "n"), [(1e-3, 1e-3, 1), (3e-3, 1e-3, 3), (1e-3, 4e-4, 3),
                                                     (1.1e-3, 1e-4, 11), (0.7, 0.1, 7), (1e-4, 1e-3, 1)])
def test_substeps_are_ceil_of_the_ratio(h, h_internal, n):
    assert substeps(h, h_internal) == n


def test_step_equals_sub_stepped_rk4_and_lands_on_t_plus_h():
    """One 2.5 ms step with h_internal 1 ms = three RK4 steps of 2.5/3 ms of the pure model."""
    pose0 = NOMINAL + np.array([0.01, -0.02, 0.03, 0.02, -0.01, 0.05])
    slave = make(x0=pose0[0], y0=pose0[1], z0=pose0[2], alpha0=pose0[3], beta0=pose0[4], gamma0=pose0[5])
    forces = np.array([400.0, 500.0, 600.0, 450.0, 550.0, 650.0])
    slave.set_vec("F", forces)
    slave.step(0.0, 2.5e-3)
    model = RigidBodyModel(GEOM, PARAMS)
    y = np.concatenate([pose0, np.zeros(6)])
    for _ in range(3):
        y = model.rk4_step(y, forces, 2.5e-3 / 3)
    np.testing.assert_allclose(state_of(slave), y, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(slave.vec("L", 6), inverse_kinematics(GEOM, y[:6]).length, rtol=1e-14)
    np.testing.assert_allclose(slave.vec("Ldot", 6), limb_rates(GEOM, y[:6], y[6:]), rtol=1e-10, atol=1e-14)


def test_external_wrench_inputs_reach_the_model():
    """f_ext_*, m_ext_* (base frame, at the CoM) enter one step exactly as the model's wrench."""
    slave = make()
    forces = holding_forces(GEOM, PARAMS, NOMINAL)
    wrench = np.array([100.0, -200.0, 2000.0, 30.0, -40.0, 50.0])
    slave.set_vec("F", forces)
    for name, value in zip(("f_ext_x", "f_ext_y", "f_ext_z", "m_ext_x", "m_ext_y", "m_ext_z"), wrench,
                           strict=True):
        slave.values[name] = value
    slave.step(0.0, 1e-3)
    y = RigidBodyModel(GEOM, PARAMS).rk4_step(np.concatenate([NOMINAL, np.zeros(6)]), forces, 1e-3, wrench)
    np.testing.assert_allclose(state_of(slave), y, rtol=1e-13, atol=1e-15)
    assert slave.values["vz"] > 0.0  # 2 kN up on a held platform lifts it


def test_extra_force_accelerates_upward():
    slave = make()
    slave.set_vec("F", 1.1 * holding_forces(GEOM, PARAMS, NOMINAL))
    slave.step(0.0, 1e-3)
    assert slave.values["vz"] > 0.0 and slave.values["z"] > NOMINAL[2]
    assert all(v > 0 for v in slave.vec("Ldot", 6))


def test_parameters_change_the_model():
    heavy = make(top_mass=2 * REFERENCE.top.mass)
    light = make()
    for slave in (heavy, light):
        slave.set_vec("F", holding_forces(GEOM, PARAMS, NOMINAL))
        slave.step(0.0, 0.01)
    assert heavy.values["vz"] < 0.0  # the reference holding forces cannot hold twice the mass
    assert light.values["vz"] == pytest.approx(0.0, abs=1e-9)


def test_geometry_parameters_are_in_radians():
    slave = make(base_half_spread=math.radians(20.0))
    angle = math.atan2(slave.model.geometry.p_base_joint[1, 1], slave.model.geometry.p_base_joint[1, 0])
    assert angle == pytest.approx(math.radians(20.0))


@pytest.mark.parametrize(
    ("values", "word"),
    [
        ({"top_mass": -1.0}, "mass"),
        ({"top_radius": 0.0}, "top_radius"),
        ({"base_half_spread": math.radians(60.0)}, "base_half_spread"),
        ({"h_internal": 0.0}, "h_internal"),
        ({"J_upper": float("nan")}, "J_upper"),
        ({"top_Jzz": 100.0}, "triangle"),
        ({"z0": -REFERENCE.joints.top_joint_height}, "singular"),
        ({"beta0": math.pi / 2}, "beta"),
    ],
)
def test_bad_parameters_fail_with_a_message(values, word):
    slave = PlatformDynamics(instance_name="pd")
    slave.values.update(values)
    with pytest.raises(ModelError, match=f"initialisation failed: .*{word}"):
        slave.do_step(0.0, 1e-3)


def test_nan_input_fails_and_keeps_the_state():
    slave = make()
    slave.set_vec("F", holding_forces(GEOM, PARAMS, NOMINAL))
    assert slave.do_step(0.0, 1e-3)
    before = state_of(slave)
    slave.values["F[3]"] = float("nan")
    assert slave.do_step(1e-3, 1e-3) is False
    assert any("F[3]" in m.msg for m in slave.log_queue)
    np.testing.assert_array_equal(state_of(slave), before)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_overflowing_motion_fails_and_keeps_the_state():
    """Absurd forces make the state overflow within a step: the step fails, the state is kept."""
    slave = make()
    before = state_of(slave)
    slave.set_vec("F", np.full(6, 1e306))
    assert slave.do_step(0.0, 1.0) is False
    np.testing.assert_array_equal(state_of(slave), before)
    assert slave.log_queue[-1].msg.startswith("pd: t=0 s:")


def test_fmu_state_round_trip_reproduces_the_run():
    slave = make()
    slave.set_vec("F", 1.05 * holding_forces(GEOM, PARAMS, NOMINAL))
    slave.do_step(0.0, 1e-3)
    saved = slave._get_fmu_state()
    slave.do_step(1e-3, 1e-3)
    after = state_of(slave)
    slave._set_fmu_state(saved)
    slave.do_step(1e-3, 1e-3)
    np.testing.assert_array_equal(state_of(slave), after)


