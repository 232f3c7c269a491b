"""The compact 6x6 model against the independent 13-body Newton-Euler (78-equation) formulation."""

import numpy as np
import pytest

from fmus.common.kinematics import Geometry, inverse_kinematics
from fmus.common.parameters import REFERENCE
from fmus.platform_dynamics.reference import newton_euler as ne
from fmus.platform_dynamics.rigid_body import RigidBodyModel, RigidBodyParameters

GEOM = Geometry.reference()
PARAMS = RigidBodyParameters.from_platform(REFERENCE)
NOMINAL = np.array(REFERENCE.nominal_pose)
MODEL = RigidBodyModel(GEOM, PARAMS)


def random_states(n: int, seed: int):
    """Poses within +-0.1 m / +-0.1 rad of nominal, twists +-0.5 m/s / +-1 rad/s, forces +-5 kN."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        pose = NOMINAL + np.concatenate([rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.1, 0.1, 3)])
        twist = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-1.0, 1.0, 3)])
        yield pose, twist, rng.uniform(-5e3, 5e3, 6)


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def test_constraints_are_satisfied_by_the_body_velocities():
    pose, twist, _ = next(random_states(1, 3))
    bs = ne.bodies(GEOM, PARAMS, pose)
    G = ne.constraint_jacobian(GEOM, bs)
    assert G.shape == (72, 78)
    assert np.linalg.matrix_rank(G) == 72
    V = ne.body_velocities(GEOM, bs, twist)
    np.testing.assert_allclose(G @ V.ravel(), 0.0, atol=1e-12)
    np.testing.assert_allclose(V[0], twist)


def test_body_velocities_match_finite_differences_of_body_positions():
    """The constraint-solved velocities are the time derivatives of the body positions."""
    from fmus.common.kinematics import euler_rates_from_omega

    pose, twist, _ = next(random_states(1, 4))
    pose_dot = np.concatenate([twist[:3], euler_rates_from_omega(pose[3:], twist[3:])])
    eps = 1e-6
    x_plus = ne.bodies(GEOM, PARAMS, pose + eps * pose_dot).x
    x_minus = ne.bodies(GEOM, PARAMS, pose - eps * pose_dot).x
    V = ne.body_velocities(GEOM, ne.bodies(GEOM, PARAMS, pose), twist)
    np.testing.assert_allclose(V[:, :3], (x_plus - x_minus) / (2 * eps), atol=1e-8)


def test_compact_model_matches_brute_force_over_random_states():
    worst = 0.0
    for pose, twist, forces in random_states(100, 11):
        compact = MODEL.accelerations(pose, twist, forces)
        brute = ne.accelerations(GEOM, PARAMS, pose, twist, forces)
        worst = max(worst, rel_err(compact, brute))
    assert worst < 1e-8, worst


def test_external_wrench_matches_brute_force_over_random_states():
    """The external wrench on the top member: compact model = 13-body KKT system to round-off."""
    rng = np.random.default_rng(12)
    worst = 0.0
    for pose, twist, forces in random_states(50, 13):
        wrench = np.concatenate([rng.uniform(-5e3, 5e3, 3), rng.uniform(-1e3, 1e3, 3)])
        compact = MODEL.accelerations(pose, twist, forces, wrench)
        brute = ne.accelerations(GEOM, PARAMS, pose, twist, forces, wrench=wrench)
        worst = max(worst, rel_err(compact, brute))
        assert rel_err(compact, MODEL.accelerations(pose, twist, forces)) > 1e-4  # it matters
    assert worst < 1e-8, worst


def test_lower_part_axial_inertia_is_irrelevant():
    """Its spin is locked by the base joint, so its axial inertia cannot change anything."""
    pose, twist, forces = next(random_states(1, 5))
    a0 = ne.accelerations(GEOM, PARAMS, pose, twist, forces, J_lower_axial=0.0)
    a1 = ne.accelerations(GEOM, PARAMS, pose, twist, forces, J_lower_axial=5.0)
    assert rel_err(a1, a0) < 1e-12


@pytest.mark.parametrize(
    "name",
    ["mass", "m_lower", "b_lower", "J_lower", "m_upper", "b_upper", "J_upper", "J_upper_axial", "gravity"],
)
def test_the_comparison_is_sensitive_to_every_parameter(name):
    """A 1 % change of any one parameter in the brute force breaks the 1e-8 agreement: the check
    would catch a dropped or mis-signed term involving that parameter."""
    from dataclasses import replace

    changed = replace(PARAMS, **{name: getattr(PARAMS, name) * 1.01})
    errs = [
        rel_err(MODEL.accelerations(p, t, f), ne.accelerations(GEOM, changed, p, t, f))
        for p, t, f in random_states(3, 6)
    ]
    assert max(errs) > 1e-7  # ten times the agreement threshold


def test_gyroscopic_terms_of_the_upper_part_spin_matter():
    """The terms the paper drops (spin of the upper part x swing rates) are visible at 1e-8."""
    from dataclasses import replace

    heavy_spin = replace(PARAMS, J_upper_axial=0.05)
    model = RigidBodyModel(GEOM, heavy_spin)
    pose, twist, forces = next(random_states(1, 7))
    compact = model.accelerations(pose, twist, forces)
    assert rel_err(compact, ne.accelerations(GEOM, heavy_spin, pose, twist, forces)) < 1e-10
    assert rel_err(compact, MODEL.accelerations(pose, twist, forces)) > 1e-6


def test_brute_force_limb_kinematics_inputs_are_consistent():
    bs = ne.bodies(GEOM, PARAMS, NOMINAL)
    kin = inverse_kinematics(GEOM, NOMINAL)
    for i in range(6):
        lower, upper = bs.x[1 + 2 * i], bs.x[2 + 2 * i]
        assert np.linalg.norm(lower - GEOM.p_base_joint[i]) == pytest.approx(PARAMS.b_lower)
        assert np.linalg.norm(kin.s_top_joint[i] - upper) == pytest.approx(PARAMS.b_upper)
