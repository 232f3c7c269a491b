"""The workspace limits (studies/workspace/reach.py) against the scalar kinematics of fmus.common."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from fmus.common.kinematics import Geometry, inverse_kinematics, jacobian_H
from fmus.common.parameters import REFERENCE
from studies.workspace import reach as ws

GEOM = Geometry.reference()
CYL = REFERENCE.cylinder


def _max_length(z: float) -> float:
    return float(inverse_kinematics(GEOM, np.array([0.1, 0.05, z, 0.0, 0.0, 0.0])).length.max())


def _min_length(z: float) -> float:
    return float(inverse_kinematics(GEOM, np.array([0.1, 0.05, z, 0.0, 0.0, 0.0])).length.min())


@pytest.mark.parametrize("limit", ["upper", "lower"])
def test_a_pose_just_inside_a_stroke_limit_is_in_just_outside_is_out(limit):
    # the height at which the longest (shortest) limb reaches its end stop, from the scalar kinematics
    if limit == "upper":
        z_stop = brentq(lambda z: _max_length(z) - (CYL.b1 + CYL.b2), 1.4, 2.2, xtol=1e-14)
        inner, outer = z_stop - 1e-6, z_stop + 1e-6
    else:
        z_stop = brentq(lambda z: _min_length(z) - CYL.b2, 0.7, 1.4, xtol=1e-14)
        inner, outer = z_stop + 1e-6, z_stop - 1e-6
    poses = np.array([[0.1, 0.05, z, 0.0, 0.0, 0.0] for z in (inner, outer)])
    r = ws.reach(poses)
    assert list(r.stroke_ok) == [True, False]
    assert list(r.inside) == [True, False]
    assert r.joints_ok.all() and r.cond_ok.all()  # the stroke, and only it, decides here


def test_rotation_about_z_by_90_deg_is_singular_and_out():
    pose = np.array([0.0, 0.0, 1.4, 0.0, 0.0, np.pi / 2])
    assert np.linalg.cond(jacobian_H(GEOM, pose)) > 1e10  # the scalar Jacobian agrees: singular
    r = ws.reach(pose[None])
    assert not r.cond_ok[0] and not r.inside[0]
    # and near it, the conditioning limit (not only the joints) removes a band of poses
    near = np.array([[0.0, 0.0, 1.4, 0.0, 0.0, g] for g in np.linspace(1.3, 1.84, 40)])
    rn = ws.reach(near)
    assert np.any(~rn.cond_ok) and np.all(rn.cond[~rn.cond_ok] >= ws.COND_LIMIT)


def test_vectorised_limits_agree_with_the_scalar_kinematics():
    rng = np.random.default_rng(3)
    poses = ws.sample_box(50, rng)
    r = ws.reach(poses)
    scale = np.diag([1, 1, 1, *(3 * [1 / REFERENCE.joints.top_radius])])
    for i, p in enumerate(poses):
        kin = inverse_kinematics(GEOM, p)
        np.testing.assert_allclose(r.lengths[i], kin.length, rtol=1e-12)
        np.testing.assert_allclose(np.cos(r.base_angle[i]), kin.unit[:, 2], atol=1e-12)
        np.testing.assert_allclose(np.cos(r.top_angle[i]), kin.unit @ kin.R_base_top[:, 2], atol=1e-12)
        assert r.cond[i] == pytest.approx(np.linalg.cond(scale @ jacobian_H(GEOM, p)), rel=1e-9)


def test_joint_angle_limit_is_decisive_somewhere():
    # a strong tilt keeps the limbs in stroke but bends some joints beyond the limit
    pose = np.array([[0.0, 0.0, 1.4, 0.75, 0.0, 0.0]])
    r = ws.reach(pose)
    assert r.stroke_ok[0] and not r.joints_ok[0]
    assert np.degrees(max(r.base_angle.max(), r.top_angle.max())) > ws.JOINT_LIMIT_DEG


def test_the_sampling_box_contains_the_workspace():
    rng = np.random.default_rng(4)
    for k in range(6):
        for side in (ws.BOX_LOW[k], ws.BOX_HIGH[k]):
            face = ws.sample_box(20000, rng)
            face[:, k] = side
            assert not ws.inside(face).any(), f"workspace touches the box face {ws.POSE_NAMES[k]} = {side}"


def test_volume_estimates_agree_within_their_standard_errors():
    a = ws.volume(100_000, np.random.default_rng(5), orientation_fixed=True)
    b = ws.volume(100_000, np.random.default_rng(6), orientation_fixed=True)
    assert 0 < a.fraction < 1
    assert abs(a.value - b.value) < 4 * np.hypot(a.std_error, b.std_error)
    # the nominal pose is inside and uniform samples inside the workspace are all inside
    assert ws.inside(np.array([REFERENCE.nominal_pose]))[0]
    assert ws.inside(ws.sample_inside(200, np.random.default_rng(7))).all()
