"""`harness demo`: the PlatformDynamics FMU alone under fmpy, held at the nominal pose.

The FMU starts at rest at the nominal pose with the holding forces (limb weight included) as its
inputs; at 0.5 s every force is raised by 2 % and the platform starts to rise. Writes
build/demo/platform.csv and build/demo/platform.png and prints a short summary.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from buildtools.build import BUILD_DIR, fmu_path
from fmus.common.vocabulary import LIMB_FORCE, PLATFORM_LIMB_OUTPUTS, POSE, STATE, limb_names

HOLD_TIME = 0.5  # s: holding forces only
STOP_TIME = 1.0  # s
STEP = 1e-3  # s: communication step
EXTRA = 0.02  # relative force increase after HOLD_TIME
COLUMNS = [*STATE, *(n for var in PLATFORM_LIMB_OUTPUTS for n in limb_names(var))]


def _input_table(forces: np.ndarray) -> np.ndarray:
    dtype = [("time", np.float64)] + [(n, np.float64) for n in limb_names(LIMB_FORCE)]
    rows = [
        (0.0, *forces),
        (HOLD_TIME, *forces),  # fmpy: two rows at one time make a step in the input
        (HOLD_TIME, *(forces * (1.0 + EXTRA))),
        (STOP_TIME, *(forces * (1.0 + EXTRA))),
    ]
    return np.array(rows, dtype=dtype)


def run_platform_demo(build_dir: Path = BUILD_DIR) -> int:
    """Simulate build/fmus/PlatformDynamics.fmu, write the CSV and the plot; 0 on success."""
    from fmpy import simulate_fmu

    from fmus.common.kinematics import Geometry
    from fmus.common.parameters import REFERENCE
    from fmus.platform_dynamics.rigid_body import RigidBodyModel, RigidBodyParameters

    path = fmu_path("PlatformDynamics", build_dir)
    if not path.exists():
        print(f"{path} does not exist: run `harness build` (or `make build`) first")
        return 1
    geometry = Geometry.reference()
    model = RigidBodyModel(geometry, RigidBodyParameters.from_platform(REFERENCE))
    nominal = np.array(REFERENCE.nominal_pose)
    forces = model.holding_forces(nominal)
    result = simulate_fmu(
        str(path),
        stop_time=STOP_TIME,
        step_size=STEP,
        output_interval=STEP,
        input=_input_table(forces),
        output=COLUMNS,
    )
    out_dir = build_dir / "demo"
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path = out_dir / "platform.csv"
    with csv_path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time", *COLUMNS])
        for row in result:
            writer.writerow([f"{float(x):.12g}" for x in row])
    png_path = out_dir / "platform.png"
    _plot(result, png_path)

    t = result["time"]
    hold = t <= HOLD_TIME
    drift = max(float(np.max(np.abs(result[n][hold] - nominal[k]))) for k, n in enumerate(POSE))
    a_z = model.accelerations(nominal, np.zeros(6), forces * (1.0 + EXTRA))[2]
    print(f"PlatformDynamics demo: {len(t) - 1} steps of {STEP:g} s under fmpy")
    print(f"  holding forces F = {forces.min():.2f} .. {forces.max():.2f} N (limb weight included)")
    print(f"  0 .. {HOLD_TIME:g} s held: max pose deviation {drift:.2e} (m / rad)")
    rise_mm = (result["z"][-1] - nominal[2]) * 1e3
    print(f"  after +{EXTRA:.0%} force: z({STOP_TIME:g} s) - z0 = {rise_mm:.3f} mm, "
          f"initial upward acceleration {a_z:.4f} m/s^2 (model)")
    print(f"  wrote {csv_path} and {png_path}")
    return 0


def _plot(result: np.ndarray, png_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = result["time"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    axes[0].plot(t, (result["z"] - result["z"][0]) * 1e3, label="z - z0")
    axes[0].plot(t, result["x"] * 1e3, label="x")
    axes[0].plot(t, result["y"] * 1e3, label="y")
    axes[0].set_ylabel("CoM position (mm)")
    axes[1].plot(t, result["vz"], label="vz")
    axes[1].set_ylabel("velocity (m/s)")
    for k, name in enumerate(limb_names(PLATFORM_LIMB_OUTPUTS[0]), start=1):
        axes[2].plot(t, result[name], label=f"limb {k}")
    axes[2].set_ylabel("limb length (m)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.axvline(HOLD_TIME, color="grey", lw=0.8, ls=":")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", fontsize=8)
    axes[0].set_title(f"PlatformDynamics FMU: holding forces, +{EXTRA:.0%} from {HOLD_TIME:g} s")
    fig.tight_layout()
    fig.savefig(png_path, dpi=100)
    plt.close(fig)
