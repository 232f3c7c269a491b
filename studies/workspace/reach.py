"""The reachable workspace: stroke limits, universal-joint angle limits and a conditioning limit on H.

Vectorised over many poses (numpy only). A pose [x, y, z, alpha, beta, gamma] (base frame, Z-Y-X
Euler angles, docs/CONVENTIONS.md) is in the workspace when

* every limb length lies inside the cylinder's stroke, b2 < l < b1 + b2 (the end stops of
  fmus/hydraulics: below b2 the cap chamber is empty, above b1 + b2 the rod side);
* every universal joint is bent by less than JOINT_LIMIT_DEG: the angle between the limb axis and
  the joint's neutral axis (the base plate's normal at a base joint, the top member's normal at a top
  joint). Catalogue cardan joints of hexapods bend 30..45 deg; at the nominal pose our limbs lean
  18..23 deg, so 40 deg leaves the platform its usable range while stopping the joints before the
  yoke hits its housing;
* the dimensionless condition number of H (moment rows divided by the top joint radius, so both row
  blocks are forces) is below COND_LIMIT: 20, five times its nominal 4.0. Near a singular pose a
  small limb error moves the platform a lot and the actuators need large forces for a small wrench.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmus.common import limb_kernel
from fmus.common.kinematics import Geometry, KinematicsError
from fmus.common.parameters import REFERENCE, PlatformParameters
from fmus.common.vocabulary import POSE

JOINT_LIMIT_DEG = 40.0
COND_LIMIT = 20.0
#: The sampling box of the Monte-Carlo volume (it contains the workspace: tested).
BOX_LOW = np.array([-0.75, -0.75, 1.0, -0.8, -0.8, -1.35])
BOX_HIGH = np.array([0.75, 0.75, 1.85, 0.8, 0.8, 1.35])
POSE_NAMES = POSE


def limbs_of_poses(poses: np.ndarray, geometry: Geometry) -> tuple[np.ndarray, ...]:
    """R_base_top (n, 3, 3), unit limb vectors u (n, 6, 3), lengths (n, 6) and H (n, 6, 6) of every
    pose (n, 6), by the limb equations of `fmus.common.limb_kernel` (KinematicsError for a non-finite
    pose or a zero-length limb)."""
    n = poses.shape[0]
    R, u, L, H = np.empty((n, 3, 3)), np.empty((n, 3, 6)), np.empty((n, 6)), np.empty((n, 6, 6))
    p, q = geometry.limb_layout
    failed = limb_kernel.limbs_of_poses(np.ascontiguousarray(poses), p, q, R, u, L, H)
    if failed >= 0:
        raise KinematicsError(f"pose {poses[failed].tolist()}: not finite, or a limb of zero length")
    return R, u.transpose(0, 2, 1), L, H


@dataclass(frozen=True)
class Reach:
    """Per pose (n,): limb lengths (n, 6), joint bend angles (rad), cond(H), and which limits hold."""

    lengths: np.ndarray
    base_angle: np.ndarray  # (n, 6)
    top_angle: np.ndarray  # (n, 6)
    cond: np.ndarray  # (n,)
    stroke_ok: np.ndarray
    joints_ok: np.ndarray
    cond_ok: np.ndarray

    @property
    def inside(self) -> np.ndarray:
        return self.stroke_ok & self.joints_ok & self.cond_ok


def reach(poses: np.ndarray, geometry: Geometry | None = None,
          params: PlatformParameters = REFERENCE) -> Reach:
    """Evaluate the three limits at every pose (n, 6)."""
    geometry = Geometry.reference() if geometry is None else geometry
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    R, u, length, H = limbs_of_poses(poses, geometry)
    base_angle = np.arccos(np.clip(u[..., 2], -1.0, 1.0))
    top_normal = R[:, :, 2]  # the top member's z axis in the base frame
    top_angle = np.arccos(np.clip(np.einsum("nki,ni->nk", u, top_normal), -1.0, 1.0))
    H[:, 3:, :] /= params.joints.top_radius  # dimensionless: moments per top-joint radius
    s = np.linalg.svd(H, compute_uv=False)
    cond = np.where(s[:, -1] > 0, s[:, 0] / np.where(s[:, -1] > 0, s[:, -1], 1.0), np.inf)
    cyl = params.cylinder
    limit = np.deg2rad(JOINT_LIMIT_DEG)
    return Reach(
        length, base_angle, top_angle, cond,
        np.all((length > cyl.b2) & (length < cyl.b1 + cyl.b2), axis=1),
        np.all((base_angle < limit) & (top_angle < limit), axis=1),
        cond < COND_LIMIT,
    )


def inside(poses: np.ndarray) -> np.ndarray:
    """Boolean (n,): the poses inside the workspace."""
    return reach(poses).inside


def sample_box(n: int, rng: np.random.Generator) -> np.ndarray:
    """n poses uniform in the sampling box."""
    return BOX_LOW + (BOX_HIGH - BOX_LOW) * rng.random((n, 6))


def sample_inside(n: int, rng: np.random.Generator, batch: int = 20000) -> np.ndarray:
    """n poses uniform in the workspace (rejection from the box)."""
    out: list[np.ndarray] = []
    got = 0
    while got < n:
        p = sample_box(batch, rng)
        p = p[inside(p)]
        out.append(p)
        got += len(p)
    return np.concatenate(out)[:n]


@dataclass(frozen=True)
class Volume:
    """Monte-Carlo volume of the workspace: estimate and standard error, with the box it sampled."""

    value: float
    std_error: float
    samples: int
    fraction: float  # inside / samples
    unit: str
    rejected_by: dict[str, float]  # fraction of the samples violating each limit


def volume(samples: int, rng: np.random.Generator, orientation_fixed: bool = False) -> Volume:
    """The 6-D volume (m^3 rad^3) or, with `orientation_fixed`, the position workspace at zero
    orientation (m^3); std error sqrt(f (1 - f) / n) x the box volume."""
    p = sample_box(samples, rng)
    low, high = BOX_LOW, BOX_HIGH
    if orientation_fixed:
        p[:, 3:] = 0.0
        low, high = BOX_LOW[:3], BOX_HIGH[:3]
    res = reach(p)
    box = float(np.prod(high - low))
    f = float(res.inside.mean())
    rej = {"stroke": float(1 - res.stroke_ok.mean()), "joints": float(1 - res.joints_ok.mean()),
           "conditioning": float(1 - res.cond_ok.mean())}
    return Volume(box * f, box * np.sqrt(f * (1 - f) / samples), samples, f,
                  "m^3" if orientation_fixed else "m^3 rad^3", rej)
