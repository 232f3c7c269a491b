"""The Environment FMU's per-step arithmetic as one compiled entry point (numba through `fmus.common.jit`).

`environment_outputs` evaluates the contact equations (`fmus.environment.contact.contact_equations`)
and the push pulse (`contact.trapezoid`), the one source of both, on the constants packed once by
`pack` when the parameters are set, and fills the adapter's outputs: the wrench and four scalars.
Without numba (STEWART_NO_NUMBA=1) it runs as plain Python. Its independent check is the Environment's
reference (fmus/environment/reference/result.py) and the analytic cases of tests/unit/test_environment.py.
"""

from __future__ import annotations

import math

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.jit import stable_cache_jit
from fmus.environment.contact import (
    CONTACT_OUTPUTS,
    CONTACT_SIZE,
    FORCE,
    FRICTION,
    MOMENT,
    NORMAL,
    PlaneContact,
    Push,
    contact_equations,
    dot3,
    pack_contact,
    trapezoid,
)
from fmus.environment.contact import PENETRATION as CONTACT_PENETRATION

# packed constants: the contact (`contact.pack_contact`), then the push
_MAG, _DIR, _START, _DURATION, _RISE = CONTACT_SIZE, CONTACT_SIZE + 1, CONTACT_SIZE + 4, CONTACT_SIZE + 5, \
    CONTACT_SIZE + 6
PACKED_SIZE = CONTACT_SIZE + 7
# outputs: layout of `environment_outputs`
WRENCH, PENETRATION, NORMAL_FORCE, FRICTION_FORCE, PUSH = 0, 6, 7, 8, 9
OUTPUT_SIZE = 10


def pack(contact: PlaneContact, push: Push) -> np.ndarray:
    """The validated contact and push as the kernel reads them (PACKED_SIZE,)."""
    return np.concatenate([pack_contact(contact), [push.magnitude, *push.direction, push.start,
                                                   push.duration, push.rise]])


@stable_cache_jit
def _outputs(P, t, pose, twist, out):  # pragma: no cover - compiled
    """Wrench [f; m] into out[0:6], penetration, normal force, |friction|, |push| into out[6:10];
    False (out untouched) when pose or twist is not finite."""
    c = np.empty(CONTACT_OUTPUTS)
    if not contact_equations(P[:CONTACT_SIZE], pose, twist, c):
        return False
    scale = P[_MAG] * trapezoid(t, P[_START], P[_DURATION], P[_RISE])
    p = np.empty(3)
    for i in range(3):
        p[i] = scale * P[_DIR + i]
    fr = c[FRICTION:FORCE]
    for i in range(3):
        out[i] = c[FORCE + i] + p[i]
        out[3 + i] = c[MOMENT + i]
    out[6] = c[CONTACT_PENETRATION]
    out[7] = c[NORMAL]
    out[8] = math.sqrt(dot3(fr, fr))
    out[9] = math.sqrt(dot3(p, p))
    return True


def environment_outputs(packed: np.ndarray, t: float, pose: np.ndarray, twist: np.ndarray,
                        out: np.ndarray) -> np.ndarray:
    """Fill `out` (OUTPUT_SIZE,) for time t and the top member's pose and twist (6,) float arrays;
    ModelError (`contact.contact_force`'s message) when they are not finite."""
    if not _outputs(packed, t, pose, twist, out):
        raise ModelError(f"environment: pose or twist is not finite ({pose.tolist()}, {twist.tolist()})")
    return out
