"""The Environment's per-step arithmetic as one compiled kernel (numba through `fmus.common.jit`).

`environment_outputs` computes what `fmus.environment.contact.environment_wrench` computes (the
readable numpy reference, kept as the specification and compared in tests/unit/test_environment.py)
plus the adapter's four scalar outputs, on the constants packed once by `pack` when the parameters
are set. Same operations in the same order as the reference; without numba (STEWART_NO_NUMBA=1) the
kernel runs as plain Python.
"""

from __future__ import annotations

import math

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.jit import stable_cache_jit
from fmus.common.limb_kernel import rotation
from fmus.environment.contact import PlaneContact, Push

# packed constants: layout of `pack`
_POINT, _NORMAL, _K, _C, _MU, _VSLIP2, _TOOL, _MAG, _DIR, _START, _DURATION, _RISE = (
    0, 3, 6, 7, 8, 9, 10, 13, 14, 17, 18, 19)
PACKED_SIZE = 20
# outputs: layout of `environment_outputs`
WRENCH, PENETRATION, NORMAL_FORCE, FRICTION_FORCE, PUSH = 0, 6, 7, 8, 9
OUTPUT_SIZE = 10


def pack(contact: PlaneContact, push: Push) -> np.ndarray:
    """The validated contact and push as the kernel reads them (PACKED_SIZE,)."""
    return np.array([*contact.point, *contact.normal, contact.stiffness, contact.damping,
                     contact.friction, contact.v_slip**2, *contact.tool, push.magnitude,
                     *push.direction, push.start, push.duration, push.rise], dtype=float)


@stable_cache_jit
def _outputs(P, t, pose, twist, out):  # pragma: no cover - compiled
    """Wrench [f; m] into out[0:6], penetration, normal force, |friction|, |push| into out[6:10];
    False (out untouched) when pose or twist is not finite."""
    for k in range(6):
        if not (math.isfinite(pose[k]) and math.isfinite(twist[k])):
            return False
    # R_base_top (limb_kernel.rotation), r = R tool. The dot products go through np.dot (BLAS, as
    # the reference's `@`), so the results are bit-identical.
    R = np.empty((3, 3))
    rotation(pose[3], pose[4], pose[5], R)
    r = np.dot(R, P[_TOOL:_TOOL + 3])
    r0, r1, r2 = r[0], r[1], r[2]
    w0, w1, w2 = twist[3], twist[4], twist[5]
    # sdot = v + omega x r
    v = np.empty(3)
    v[0] = twist[0] + (w1 * r2 - w2 * r1)
    v[1] = twist[1] + (w2 * r0 - w0 * r2)
    v[2] = twist[2] + (w0 * r1 - w1 * r0)
    n = P[_NORMAL:_NORMAL + 3]
    d = np.empty(3)
    for i in range(3):
        d[i] = pose[i] + r[i] - P[_POINT + i]
    delta = -np.dot(d, n)
    delta_dot = -np.dot(v, n)
    slip = np.empty(3)
    for i in range(3):
        slip[i] = v[i] + delta_dot * n[i]
    normal = 0.0
    k = P[_K]
    if delta > 0.0 and k > 0.0:
        normal = max(0.0, k * delta + P[_C] * delta_dot)
    den = math.sqrt(np.dot(slip, slip) + P[_VSLIP2])
    gain = -P[_MU] * normal
    fr = np.empty(3)
    for i in range(3):
        fr[i] = gain * slip[i] / den
    f0 = normal * n[0] + fr[0]
    f1 = normal * n[1] + fr[1]
    f2 = normal * n[2] + fr[2]
    # push: trapezoid(t, start, duration, rise) * magnitude * direction
    tau = t - P[_START]
    duration, rise = P[_DURATION], P[_RISE]
    shape = 0.0
    if not (tau <= 0.0 or tau >= duration):
        shape = 1.0 if rise <= 0.0 else min(1.0, min(tau / rise, (duration - tau) / rise))
    scale = P[_MAG] * shape
    p = np.empty(3)
    for i in range(3):
        p[i] = scale * P[_DIR + i]
    out[0] = f0 + p[0]
    out[1] = f1 + p[1]
    out[2] = f2 + p[2]
    out[3] = r1 * f2 - r2 * f1
    out[4] = r2 * f0 - r0 * f2
    out[5] = r0 * f1 - r1 * f0
    out[6] = delta
    out[7] = normal
    out[8] = math.sqrt(np.dot(fr, fr))
    out[9] = math.sqrt(np.dot(p, p))
    return True


def environment_outputs(packed: np.ndarray, t: float, pose: np.ndarray, twist: np.ndarray,
                        out: np.ndarray) -> np.ndarray:
    """Fill `out` (OUTPUT_SIZE,) for time t and the top member's pose and twist (6,) float arrays;
    ModelError (the reference's message) when they are not finite."""
    if not _outputs(packed, t, pose, twist, out):
        raise ModelError(f"environment: pose or twist is not finite ({pose.tolist()}, {twist.tolist()})")
    return out
