"""The Environment kernel (fmus.environment.kernel on `contact.contact_equations`, the contact's one
source), compiled and as plain Python (the no-numba path), against an independent formulation written
here (scipy's rotation, vector algebra, the pulse by interpolation through its corners) over random
planes, tools, pushes, poses and twists; `environment_wrench` (the numpy-facing API) gives the same;
the same error for a non-finite state. The FMU against fmus/environment/reference/result.py:
tests/fmu/test_reference_results.py."""

import math

import numpy as np
import pytest

from fmus.common.errors import ModelError
from fmus.environment import kernel
from fmus.environment.contact import PlaneContact, Push, environment_wrench
from fmus.environment.kernel import (
    FRICTION_FORCE,
    NORMAL_FORCE,
    OUTPUT_SIZE,
    PENETRATION,
    PUSH,
    WRENCH,
    environment_outputs,
    pack,
)


def random_case(rng: np.random.Generator):
    """A plane near the tool point (in contact about half the time), a push, a time inside or
    outside the pulse, a pose and a twist."""
    pose = np.concatenate([rng.uniform(-0.1, 0.1, 2), [1.4 + rng.uniform(-0.05, 0.05)],
                           rng.uniform(-0.3, 0.3, 3)])
    tool = rng.uniform(-0.2, 0.2, 3)
    normal = rng.normal(size=3)
    contact = PlaneContact(point=tuple(pose[:3] + rng.uniform(-0.01, 0.01, 3)), normal=tuple(normal),
                           stiffness=float(rng.choice([0.0, 10 ** rng.uniform(4, 9)])),
                           damping=float(10 ** rng.uniform(1, 5)), friction=float(rng.uniform(0, 1)),
                           v_slip=float(10 ** rng.uniform(-4, -1)), tool=tuple(tool))
    duration = float(rng.uniform(0.01, 0.2))
    push = Push(magnitude=float(rng.uniform(-500, 500)), direction=tuple(rng.normal(size=3)),
                start=float(rng.uniform(0, 0.2)), duration=duration,
                rise=float(rng.choice([0.0, rng.uniform(0, 0.5 * duration)])))
    t = float(rng.uniform(0, 0.5))
    twist = np.concatenate([rng.uniform(-0.5, 0.5, 3), rng.uniform(-2, 2, 3)])
    return contact, push, t, pose, twist


def expected(contact, push, t, pose, twist) -> np.ndarray:
    """The contact and push of fmus/environment/contact.py's docstring, written independently."""
    from scipy.spatial.transform import Rotation

    n = np.asarray(contact.normal)
    r = Rotation.from_euler("ZYX", [pose[5], pose[4], pose[3]]).apply(np.asarray(contact.tool))
    sdot = twist[:3] + np.cross(twist[3:], r)
    delta = float(np.dot(np.asarray(contact.point) - (pose[:3] + r), n))
    delta_dot = -float(np.dot(sdot, n))
    v_t = sdot - np.dot(sdot, n) * n
    touching = delta > 0 and contact.stiffness > 0
    F_n = max(0.0, contact.stiffness * delta + contact.damping * delta_dot) if touching else 0.0
    F_t = -contact.friction * F_n * v_t / np.hypot(np.linalg.norm(v_t), contact.v_slip)
    F = F_n * n + F_t
    corners = (push.start, push.start + push.rise, push.start + push.duration - push.rise,
               push.start + push.duration)
    shape = float(np.interp(t, corners, (0.0, 1.0, 1.0, 0.0))) if push.rise > 0 else \
        float(push.start < t < push.start + push.duration)
    p = push.magnitude * shape * np.asarray(push.direction)
    out = np.empty(OUTPUT_SIZE)
    out[WRENCH:WRENCH + 3] = F + p
    out[WRENCH + 3:WRENCH + 6] = np.cross(r, F)
    out[PENETRATION] = delta
    out[NORMAL_FORCE] = F_n
    out[FRICTION_FORCE] = np.linalg.norm(F_t)
    out[PUSH] = np.linalg.norm(p)
    return out


def assert_round_off(got: np.ndarray, want: np.ndarray) -> None:
    """Agreement to round-off, relative to the largest entry (a stiff contact amplifies the
    penetration's rounding by k)."""
    scale = max(1.0, float(np.max(np.abs(want))))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * scale)


KERNELS = {"compiled": kernel._outputs, "python": getattr(kernel._outputs, "py_func", kernel._outputs)}


@pytest.mark.parametrize("which", sorted(KERNELS))
def test_kernel_matches_the_reference_over_random_cases(which):
    rng = np.random.default_rng(13)
    in_contact = pushed = 0
    for _ in range(400):
        contact, push, t, pose, twist = random_case(rng)
        want = expected(contact, push, t, pose, twist)
        got = np.full(OUTPUT_SIZE, np.nan)
        assert KERNELS[which](pack(contact, push), t, pose, twist, got)
        assert_round_off(got, want)
        api = environment_wrench(contact, push, t, pose, twist)
        np.testing.assert_array_equal(api.wrench, got[WRENCH:WRENCH + 6])
        assert api.contact.normal_force == got[NORMAL_FORCE]
        in_contact += want[NORMAL_FORCE] > 0.0
        pushed += want[PUSH] > 0.0
    assert in_contact > 50 and pushed > 50  # both branches exercised


def test_environment_outputs_refuses_a_non_finite_state_like_the_reference():
    rng = np.random.default_rng(1)
    contact, push, t, pose, twist = random_case(rng)
    twist[4] = math.nan
    with pytest.raises(ModelError) as ref:
        environment_wrench(contact, push, t, pose, twist)
    with pytest.raises(ModelError) as got:
        environment_outputs(pack(contact, push), t, pose, twist, np.empty(OUTPUT_SIZE))
    assert str(got.value) == str(ref.value)
