"""Independent brute-force formulation: 13 bodies x 6 Newton-Euler equations + 72 joint constraints.

This is the 78-equation route the paper avoids, used by the tests to check the compact 6x6 model.
It shares only the kinematics (`inverse_kinematics`) and the parameter dataclass with the compact
model; no per-limb algebra is reused. Same assumption set as `rigid_body`:

* body 0 is the top member; bodies 1 + 2 i and 2 + 2 i are the lower and upper part of limb i;
* every body has its own CoM position, velocity [v; omega] and acceleration [a; alpha] (base frame);
* lower part: base point fixed (3) + zero spin about its own axis (1);
* cylindrical joint lower/upper: upper CoM on the lower axis (2) + axes parallel (2);
* top joint: coincident points (3) + zero relative spin about the limb axis (1);
* actuator force F_i on the upper part +F u, on the lower part -F u; gravity on every body; an
  optional external wrench on the top member (force and moment about its CoM).

Velocity constraints G V = 0 give the body velocities from the top twist; acceleration
constraints G A = gamma with Lagrange multipliers give one KKT system
[[M, G^T], [G, 0]] [A; lambda] = [Q; gamma] solved with numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmus.common.kinematics import Geometry, inverse_kinematics
from fmus.platform_dynamics.rigid_body import RigidBodyParameters

N_BODIES = 13
N_CONSTRAINTS = 72


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _perpendicular_basis(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors e_a, e_b with (e_a, e_b, u) right-handed orthonormal."""
    trial = np.eye(3)[int(np.argmin(np.abs(u)))]
    e_a = np.cross(u, trial)
    e_a /= np.linalg.norm(e_a)
    return e_a, np.cross(u, e_a)


@dataclass
class BodySet:
    """Configuration of the 13 bodies: CoM positions, inertia tensors (base frame), masses, and for
    each limb its axis and the joint lever arms."""

    x: np.ndarray  # (13, 3) CoM positions
    inertia: np.ndarray  # (13, 3, 3) about the CoM, base frame
    mass: np.ndarray  # (13,)
    axis: np.ndarray  # (6, 3) limb axes (common to both parts)
    rho: np.ndarray  # (6, 3) top CoM -> top joint


def bodies(
    geometry: Geometry, params: RigidBodyParameters, pose: np.ndarray, J_lower_axial: float = 0.0
) -> BodySet:
    """Positions and inertias of the 13 bodies at a pose (the lower part's axial inertia is
    irrelevant because its spin is locked; it may be set to any value)."""
    kin = inverse_kinematics(geometry, pose)
    p = params
    x = np.zeros((N_BODIES, 3))
    inertia = np.zeros((N_BODIES, 3, 3))
    mass = np.zeros(N_BODIES)
    x[0] = pose[:3]
    inertia[0] = kin.R_base_top @ p.J_top @ kin.R_base_top.T
    mass[0] = p.mass
    for i in range(6):
        u = kin.unit[i]
        uu = np.outer(u, u)
        lo, up = 1 + 2 * i, 2 + 2 * i
        x[lo] = geometry.p_base_joint[i] + p.b_lower * u
        x[up] = kin.s_top_joint[i] - p.b_upper * u
        inertia[lo] = p.J_lower * (np.eye(3) - uu) + J_lower_axial * uu
        inertia[up] = p.J_upper * (np.eye(3) - uu) + p.J_upper_axial * uu
        mass[lo], mass[up] = p.m_lower, p.m_upper
    return BodySet(x, inertia, mass, kin.unit.copy(), kin.r_top_joint.copy())


def _cols(body: int) -> slice:
    return slice(6 * body, 6 * body + 6)


def constraint_jacobian(geometry: Geometry, bs: BodySet) -> np.ndarray:
    """G (72, 78): velocity constraints G V = 0, V = [v_0; omega_0; v_1; omega_1; ...]."""
    G = np.zeros((N_CONSTRAINTS, 6 * N_BODIES))
    row = 0
    for i in range(6):
        u = bs.axis[i]
        e_a, e_b = _perpendicular_basis(u)
        lo, up = 1 + 2 * i, 2 + 2 * i
        r_lo_base = geometry.p_base_joint[i] - bs.x[lo]
        r_up_top = bs.x[0] + bs.rho[i] - bs.x[up]
        d = bs.x[up] - bs.x[lo]
        # base point fixed: v_lo + omega_lo x r = 0
        G[row:row + 3, _cols(lo)] = np.hstack([np.eye(3), -_skew(r_lo_base)])
        row += 3
        # lower part: zero spin about its axis
        G[row, 6 * lo + 3:6 * lo + 6] = u
        row += 1
        for e in (e_a, e_b):
            # cylindrical, translation: e . (x_up - x_lo) = 0 with e fixed in the lower part
            G[row, 6 * lo:6 * lo + 3] = -e
            G[row, 6 * lo + 3:6 * lo + 6] = np.cross(e, d)
            G[row, 6 * up:6 * up + 3] = e
            row += 1
            # cylindrical, rotation: e . u_up = 0 with e fixed in the lower part, u_up in the upper
            G[row, 6 * lo + 3:6 * lo + 6] = np.cross(e, u)
            G[row, 6 * up + 3:6 * up + 6] = np.cross(u, e)
            row += 1
        # top joint: coincident points
        G[row:row + 3, _cols(up)] = np.hstack([np.eye(3), -_skew(r_up_top)])
        G[row:row + 3, _cols(0)] = np.hstack([-np.eye(3), _skew(bs.rho[i])])
        row += 3
        # top joint: zero relative spin about the limb axis
        G[row, 6 * up + 3:6 * up + 6] = u
        G[row, 3:6] = -u
        row += 1
    assert row == N_CONSTRAINTS
    return G


def body_velocities(geometry: Geometry, bs: BodySet, twist: np.ndarray) -> np.ndarray:
    """V (13, 6): [v; omega] of every body for the top twist, from G V = 0."""
    G = constraint_jacobian(geometry, bs)
    V0 = np.asarray(twist, dtype=float)
    V_limbs = np.linalg.solve(G[:, 6:], -G[:, :6] @ V0)
    return np.concatenate([V0, V_limbs]).reshape(N_BODIES, 6)


def constraint_bias(geometry: Geometry, bs: BodySet, V: np.ndarray) -> np.ndarray:
    """gamma (72,): G A = gamma, the velocity-product terms of the differentiated constraints."""
    gamma = np.zeros(N_CONSTRAINTS)
    row = 0
    wT = V[0, 3:]
    for i in range(6):
        u = bs.axis[i]
        e_a, e_b = _perpendicular_basis(u)
        lo, up = 1 + 2 * i, 2 + 2 * i
        v1, w1 = V[lo, :3], V[lo, 3:]
        v2, w2 = V[up, :3], V[up, 3:]
        r_lo_base = geometry.p_base_joint[i] - bs.x[lo]
        r_up_top = bs.x[0] + bs.rho[i] - bs.x[up]
        d = bs.x[up] - bs.x[lo]
        gamma[row:row + 3] = -np.cross(w1, np.cross(w1, r_lo_base))
        row += 3
        gamma[row] = -w1 @ np.cross(w1, u)  # d/dt u_lo = w1 x u
        row += 1
        for e in (e_a, e_b):
            e_dot = np.cross(w1, e)
            gamma[row] = -(np.cross(w1, e_dot) @ d + 2.0 * e_dot @ (v2 - v1))
            row += 1
            gamma[row] = -(np.cross(w1, e_dot) @ u + 2.0 * e_dot @ np.cross(w2, u)
                           + e @ np.cross(w2, np.cross(w2, u)))
            row += 1
        gamma[row:row + 3] = -np.cross(w2, np.cross(w2, r_up_top)) + np.cross(wT, np.cross(wT, bs.rho[i]))
        row += 3
        gamma[row] = -(w2 - wT) @ np.cross(w2, u)  # d/dt u_up = w2 x u
        row += 1
    return gamma


def accelerations(
    geometry: Geometry,
    params: RigidBodyParameters,
    pose: np.ndarray,
    twist: np.ndarray,
    forces: np.ndarray,
    J_lower_axial: float = 0.0,
    wrench: np.ndarray | None = None,
) -> np.ndarray:
    """[a; alpha] (6,) of the top member from the 150x150 KKT system of all 13 bodies; `wrench`
    [f_ext; m_ext] (base frame, at the top member's CoM) is an external load on body 0."""
    pose = np.asarray(pose, dtype=float)
    bs = bodies(geometry, params, pose, J_lower_axial)
    G = constraint_jacobian(geometry, bs)
    V = body_velocities(geometry, bs, twist)
    gamma = constraint_bias(geometry, bs, V)
    n = 6 * N_BODIES
    M = np.zeros((n, n))
    Q = np.zeros(n)
    g = np.array([0.0, 0.0, -params.gravity])
    for b in range(N_BODIES):
        M[6 * b:6 * b + 3, 6 * b:6 * b + 3] = bs.mass[b] * np.eye(3)
        M[6 * b + 3:6 * b + 6, 6 * b + 3:6 * b + 6] = bs.inertia[b]
        w = V[b, 3:]
        Q[6 * b:6 * b + 3] = bs.mass[b] * g
        Q[6 * b + 3:6 * b + 6] = -np.cross(w, bs.inertia[b] @ w)
    for i in range(6):
        u = bs.axis[i]
        Q[6 * (1 + 2 * i):6 * (1 + 2 * i) + 3] -= forces[i] * u
        Q[6 * (2 + 2 * i):6 * (2 + 2 * i) + 3] += forces[i] * u
    if wrench is not None:
        Q[:6] += np.asarray(wrench, dtype=float)
    kkt = np.zeros((n + N_CONSTRAINTS, n + N_CONSTRAINTS))
    kkt[:n, :n] = M
    kkt[:n, n:] = G.T
    kkt[n:, :n] = G
    sol = np.linalg.solve(kkt, np.concatenate([Q, gamma]))
    return sol[:6]


def total_energy(
    geometry: Geometry, params: RigidBodyParameters, pose: np.ndarray, twist: np.ndarray
) -> tuple[float, float]:
    """(kinetic, potential) energy (J) of all 13 bodies from their own velocities; potential zero
    at the base plane."""
    bs = bodies(geometry, params, np.asarray(pose, dtype=float))
    V = body_velocities(geometry, bs, twist)
    kinetic = 0.0
    potential = 0.0
    for b in range(N_BODIES):
        v, w = V[b, :3], V[b, 3:]
        kinetic += 0.5 * bs.mass[b] * v @ v + 0.5 * w @ bs.inertia[b] @ w
        potential += bs.mass[b] * params.gravity * bs.x[b, 2]
    return float(kinetic), float(potential)
