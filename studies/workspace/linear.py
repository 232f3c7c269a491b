"""The linear map: per pose, payload and scheme, the linearised closed loop's figures (tuned gains).

Per row: the slowest closed-loop pole's decay rate, the least damping ratio, the gain margin (factor
on all loop gains to the stability limit), cond(H) (dimensionless, reach.py), the largest holding
force against the actuator's capacity in its direction, and the linear response to the paper's move
(+2 mm in z from the pose): 2 % settling time, peak x/y deviation, peak spool opening over the
maximum, and the static sag of the force scheme without feed-forward (-Kp^-1 H F_hold: its force loop
holds F = F_des = -H^-1 Kp e). The rate scheme's static error comes from the cylinders' leakage,
which the linear model about mid-pressure does not resolve: NaN here, co-simulated in cosim.csv.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from fmus.common.kinematics import Geometry
from fmus.common.parameters import REFERENCE
from fmus.common.schemes import Scheme
from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS, DEFAULT_RATE_GAINS
from fmus.controllers.design.linear_analysis import (
    LinearModel,
    closed_loop_poles,
    damping_ratios,
    gain_margin,
    linear_model,
    step_response,
)
from fmus.platform_dynamics.rigid_body import RigidBodyModel
from harness.metrics import POSE_AXES, step_metrics
from studies.workspace.reach import POSE_NAMES, reach

#: the gains each scheme is analysed with
SCHEMES = {Scheme.RATE: DEFAULT_RATE_GAINS, Scheme.FORCE: DEFAULT_FORCE_GAINS}
PAYLOADS = (150.0, 250.0, 400.0)  # kg: top member with its payload (reference 250), as poses_payloads.toml
PAPER_MOVE = np.array([0.0, 0.0, 2e-3, 0.0, 0.0, 0.0])  # the paper's 140.0 -> 140.2 cm
BAND = 0.02
COLUMNS = (*POSE_NAMES, "payload", "scheme", "decay_rate", "slowest_freq", "min_damping", "gain_margin",
           "cond_H", "hold_ratio", "settling_time", "rise_time", "overshoot", "peak_dev_x", "peak_dev_y",
           "spool_peak_ratio", "sag_z", "sag_xy")


def capacity(params=REFERENCE) -> tuple[float, float]:
    """Stall forces (N): pushing A2 p_s - A1 p_r, pulling A1 p_s - A2 p_r (positive numbers)."""
    c = params.cylinder
    return (c.area_cap * c.supply_pressure - c.area_rod_side * c.return_pressure,
            c.area_rod_side * c.supply_pressure - c.area_cap * c.return_pressure)


def holding_forces(pose: np.ndarray, payload: float, geometry: Geometry) -> np.ndarray:
    """F (6,) holding the platform still at `pose` (limb weight included), the rigid-body module's."""
    params = replace(REFERENCE, top=replace(REFERENCE.top, mass=payload))
    return RigidBodyModel(geometry, params).holding_forces(pose)


def linear_response(model: LinearModel, scheme: str, move: np.ndarray, decay: float) -> dict[str, float]:
    """Step metrics of the commanded axis (the largest entry of `move`), peak deviations of the other
    axes, and the peak spool opening over the maximum, from the linear response to `move`."""
    gains = SCHEMES[scheme]
    horizon = min(max(12.0 / max(decay, 1e-3), 0.05), 20.0)
    t = np.linspace(0.0, horizon, 1201)
    r = step_response(model, scheme, gains, move, t)
    axis = int(np.argmax(np.abs(move)))
    m = step_metrics(t, r.q[:, axis], 0.0, 0.0, float(move[axis]), BAND)
    out = {"axis": POSE_AXES[axis], "settling_time": m.settling_time, "rise_time": m.rise_time,
           "overshoot": m.overshoot,
           "spool_peak_ratio": float(np.abs(r.spool).max() / REFERENCE.valve.max_opening)}
    for k, name in enumerate(POSE_AXES):
        if k != axis:
            out[f"peak_dev_{name}"] = float(np.abs(r.q[:, k]).max())
    return out


def pose_rows(pose: np.ndarray, payload: float, geometry: Geometry | None = None) -> list[dict]:
    """The linear map's rows (one per scheme) at one pose and payload."""
    geometry = Geometry.reference() if geometry is None else geometry
    pose = np.asarray(pose, dtype=float)
    model = linear_model(pose, geometry, top_mass=payload)
    cond = float(reach(pose[None], geometry).cond[0])
    F = holding_forces(pose, payload, geometry)
    push, pull = capacity()
    hold_ratio = float(np.max(np.where(F > 0, F / push, -F / pull)))
    base = dict(zip(POSE_NAMES, pose.tolist(), strict=True)) | {"payload": payload, "cond_H": cond,
                                                                "hold_ratio": hold_ratio}
    rows = []
    for scheme, gains in SCHEMES.items():
        row = base | {"scheme": scheme}
        try:
            poles = closed_loop_poles(model, scheme, gains)
            slow = poles[np.argmax(poles.real)]
            decay = -float(slow.real)
            row |= {"decay_rate": decay, "slowest_freq": abs(float(slow.imag)),
                    "min_damping": float(damping_ratios(poles).min())}
            row["gain_margin"] = gain_margin(model, scheme, gains, rel_tol=1e-2, allow_unstable=True)
            if decay > 0:
                lr = linear_response(model, scheme, PAPER_MOVE, decay)
                row |= {k: lr[k] for k in ("settling_time", "rise_time", "overshoot", "peak_dev_x",
                                           "peak_dev_y", "spool_peak_ratio")}
        except Exception as err:  # noqa: BLE001 - a failing pose is a row with its reason, not a crash
            row["error"] = f"{type(err).__name__}: {err}"
        if scheme == "force":
            sag = -np.asarray(gains.Kp) ** -1 * (model.H @ F)
            row |= {"sag_z": float(sag[2]), "sag_xy": float(math.hypot(sag[0], sag[1]))}
        rows.append({c: row.get(c, math.nan) for c in COLUMNS})
    return rows


def chunk_rows(poses: np.ndarray, payloads: tuple[float, ...]) -> list[dict]:
    """Rows of every pose x payload (one Dask task)."""
    geometry = Geometry.reference()
    return [r for p in poses for m in payloads for r in pose_rows(p, m, geometry)]
