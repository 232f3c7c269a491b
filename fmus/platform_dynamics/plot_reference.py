"""Make reference.png for the README: an asymmetric force step, compact model vs 13-body brute force.

    .venv/bin/python fmus/platform_dynamics/plot_reference.py

Starts at rest at the nominal pose with the holding forces; at 0.05 s limbs 1 and 2 get 10 % more
force. Both formulations are integrated with the same RK4 step (1 ms) for 0.4 s; the bottom panel
shows the pose difference between them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fmus.common.kinematics import Geometry, euler_rates_from_omega, inverse_kinematics
from fmus.common.parameters import REFERENCE
from fmus.platform_dynamics.reference import newton_euler
from fmus.platform_dynamics.rigid_body import RigidBodyModel, RigidBodyParameters

STEP_TIME = 0.05
STOP_TIME = 0.4
DT = 1e-3


def _rk4(rhs, y: np.ndarray, dt: float) -> np.ndarray:
    k1 = rhs(y)
    k2 = rhs(y + 0.5 * dt * k1)
    k3 = rhs(y + 0.5 * dt * k2)
    k4 = rhs(y + dt * k3)
    return y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def simulate() -> dict[str, np.ndarray]:
    """Time, compact and brute-force states (n, 12) and limb lengths (n, 6)."""
    geometry = Geometry.reference()
    params = RigidBodyParameters.from_platform(REFERENCE)
    model = RigidBodyModel(geometry, params)
    nominal = np.array(REFERENCE.nominal_pose)
    hold = model.holding_forces(nominal)
    stepped = hold * np.array([1.1, 1.1, 1.0, 1.0, 1.0, 1.0])

    def brute_rhs(y: np.ndarray, forces: np.ndarray) -> np.ndarray:
        acc = newton_euler.accelerations(geometry, params, y[:6], y[6:], forces)
        return np.concatenate([y[6:9], euler_rates_from_omega(y[3:6], y[9:12]), acc])

    n = int(round(STOP_TIME / DT))
    t = np.arange(n + 1) * DT
    ys = np.zeros((n + 1, 12))
    yb = np.zeros((n + 1, 12))
    ys[0, :6] = yb[0, :6] = nominal
    for k in range(n):
        forces = hold if t[k] < STEP_TIME - 1e-12 else stepped
        ys[k + 1] = model.rk4_step(ys[k], forces, DT)
        yb[k + 1] = _rk4(lambda y, f=forces: brute_rhs(y, f), yb[k], DT)
    lengths = np.array([inverse_kinematics(geometry, y[:6]).length for y in ys])
    return {"t": t, "compact": ys, "brute": yb, "L": lengths}


def plot(data: dict[str, np.ndarray], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, ys, yb = data["t"], data["compact"], data["brute"]
    nominal = np.array(REFERENCE.nominal_pose)
    fig, axes = plt.subplots(4, 1, figsize=(8, 10), sharex=True)
    for k, name in enumerate(("x", "y", "z")):
        axes[0].plot(t, (ys[:, k] - nominal[k]) * 1e3, label=f"{name} - {name}0")
    axes[0].set_ylabel("CoM (mm)")
    for k, name in enumerate(("alpha", "beta", "gamma")):
        axes[1].plot(t, np.degrees(ys[:, 3 + k]), label=name)
    axes[1].set_ylabel("Euler angles (deg)")
    for i in range(6):
        axes[2].plot(t, data["L"][:, i], label=f"L[{i + 1}]")
    axes[2].set_ylabel("limb length (m)")
    diff = np.max(np.abs(ys[:, :6] - yb[:, :6]), axis=1)
    axes[3].semilogy(t[1:], np.maximum(diff[1:], 1e-18), color="k", label="max |compact - brute force|")
    axes[3].set_ylabel("pose difference (m, rad)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.axvline(STEP_TIME, color="grey", lw=0.8, ls=":")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", fontsize=8, ncol=3)
    axes[0].set_title("Holding forces, limbs 1 and 2 +10 % at 0.05 s (RK4, 1 ms)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> None:
    path = Path(__file__).resolve().parent / "reference.png"
    data = simulate()
    plot(data, path)
    diff = np.max(np.abs(data["compact"] - data["brute"]))
    print(f"wrote {path}; max state difference compact vs brute force: {diff:.2e}")


if __name__ == "__main__":
    main()
