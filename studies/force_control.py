"""Force control of the end effector (issue 15): contact metrics, the stability map, the reduced-gravity
error against the ideal free-floating payload, and the README figures.

    python -m studies.force_control figures               # docs/figures/force_control.png (~30 s)
    python -m studies.force_control contact-map OUT        # OUT: a `harness sweep` folder of
    python -m studies.force_control reduced-gravity OUT    #   ssp/studies/contact_stability.toml, ...
    python -m studies.force_control reference              # reduced_gravity: co-simulation vs monolithic

The sweep folders must hold traces (`--save-traces`); the two commands write `contact_map.csv` /
`reduced_gravity.csv` and a figure into OUT (the contact map also to docs/figures/), holding OUT's
folder lock (`harness.folder_lock`: refused while a sweep writes OUT).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from buildtools.build import REPO_ROOT, scenario_path
from fmus.common.vocabulary import (
    COMMANDED_WRENCH,
    CONTROLLER,
    DESIRED,
    ENVIRONMENT,
    FORCE_COMMAND,
    NORMAL_FORCE,
    PLATFORM,
    POSE,
    SETPOINT,
    TOP_MASS,
    column,
)
from fmus.controllers.design import linear_analysis as la
from fmus.controllers.force_controller.table import force_settings
from fmus.environment.contact import Push
from fmus.environment.table import plane_contact, push_schedule
from harness.results import read_csv
from harness.run import RunOptions, run_scenario
from studies.scenario_values import read_system

#: the recorded columns the study reads
NORMAL = column(ENVIRONMENT, NORMAL_FORCE)
F_D_Z = column(FORCE_COMMAND, COMMANDED_WRENCH[2])
X, Y, Z = (column(PLATFORM, a) for a in POSE[:3])
DESIRED_COLUMNS = tuple(column(SETPOINT, d) for d in DESIRED)

FIGURES = REPO_ROOT / "docs" / "figures"
#: the last 50 ms of a run: stable = the normal force has settled there
LATE = 0.05


# --------------------------------------------------------------------------- contact
def contact_metrics(cols: Mapping[str, np.ndarray], command: float,
                    settle_band: float = 0.01) -> dict[str, float]:
    """Force tracking of a press: rise (10-90 % of the command, from first touch), overshoot (fraction),
    steady-state error and peak-to-peak over the last 50 ms (N), the fraction of that window without
    contact, the largest |x|, |y| (m), and `stable` (1 if the force has settled within the band)."""
    t, force = cols["time"], cols[NORMAL]
    late = t >= t[-1] - LATE
    touched = np.nonzero(force > 0.1 * command)[0]
    reached = np.nonzero(force >= 0.9 * command)[0]
    rise = float(t[reached[0]] - t[touched[0]]) if len(touched) and len(reached) else math.nan
    ptp = float(np.ptp(force[late]))
    lost = float(np.mean(force[late] == 0.0))
    return {
        "rise_time": rise,
        "overshoot": float(np.max(force) / command - 1.0),
        "steady_state_error": float(np.mean(force[late]) - command),
        "force_ptp": ptp,
        "contact_lost": lost,
        "peak_x": float(np.max(np.abs(cols[X]))),
        "peak_y": float(np.max(np.abs(cols[Y]))),
        "stable": float(ptp < settle_band * command and lost == 0.0),
    }


def predicted_radius(archive: Path, sets: Sequence[str]) -> float:
    """The sampled-data linear model's spectral radius for the archive with overrides (> 1: unstable)."""
    system = read_system(archive, sets)
    c = plane_contact(system.values[ENVIRONMENT])
    gains, _, options = force_settings(system.values["controller"])
    lin = la.plane_contact_linearisation(c.stiffness, c.damping, np.array(c.normal), np.array(c.tool))
    return la.contact_spectral_radius(la.linear_model(), gains, lin, system.step_size,
                                      np.array(options.force_mode))


def _rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv", newline="") as f:
        return [r for r in csv.DictReader(f) if r["status"] == "ok"]


def _write(path: Path, rows: list[dict[str, object]]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def contact_map(out: Path) -> list[dict[str, object]]:
    """Metrics and the linear prediction of every cell of a contact_stability sweep; CSV and figure."""
    archive = scenario_path("contact_force")
    command = float(read_system(archive).values["force_command"]["f_d_z_hold"])
    rows = []
    for r in _rows(out):
        k, kv = float(r[column(ENVIRONMENT, "stiffness")]), float(r[column(CONTROLLER, "Kv_z")])
        cols = read_csv(out / "traces" / f"{r['scenario']}_{r['key']}.csv")
        sets = [f"{ENVIRONMENT}.stiffness={k!r}", f"{CONTROLLER}.Kv_z={kv!r}"]
        rows.append({"stiffness": k, "Kv_z": kv, **contact_metrics(cols, command),
                     "predicted_radius": predicted_radius(archive, sets)})
    rows.sort(key=lambda r: (r["Kv_z"], r["stiffness"]))
    _write(out / "contact_map.csv", rows)
    _plot_map(rows, [out / "contact_map.png", FIGURES / "contact_stability.png"])
    return rows


def _plot_map(rows: list[dict[str, object]], paths: Sequence[Path]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ks = sorted({r["stiffness"] for r in rows})
    kvs = sorted({r["Kv_z"] for r in rows})
    ptp = np.full((len(kvs), len(ks)), np.nan)
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    for r in rows:
        i, j = kvs.index(r["Kv_z"]), ks.index(r["stiffness"])
        ptp[i, j] = max(r["force_ptp"], 1e-3)
    im = ax.imshow(np.log10(ptp), origin="lower", aspect="auto", cmap="RdYlGn_r", vmin=-3, vmax=4.5)
    for r in rows:
        i, j = kvs.index(r["Kv_z"]), ks.index(r["stiffness"])
        unstable = r["predicted_radius"] > 1.0
        ax.text(j, i, f"{r['predicted_radius']:.4f}" + ("\nunstable" if unstable else ""), ha="center",
                va="center", fontsize=7, fontweight="bold" if unstable else "normal")
    ax.set_xticks(range(len(ks)), [f"{k:.0e}" for k in ks])
    ax.set_yticks(range(len(kvs)), [f"{kv:.3g}" for kv in kvs])
    ax.set_xlabel("environment stiffness k (N/m)")
    ax.set_ylabel("Kv_z (N.s/m)")
    ax.set_title("contact_force, h = 1e-4 s: colour = co-simulated force peak-to-peak in the last 50 ms;\n"
                 "text = multiplier of the sampled-data linear model (> 1 unstable)", fontsize=8)
    fig.colorbar(im, ax=ax, label="log10 force ptp (N)")
    fig.tight_layout()
    for p in paths:
        p.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(p, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------- reduced gravity
def ideal_displacement(t: np.ndarray, push: Push, mass: float) -> np.ndarray:
    """|x(t) - x(0)| along the push of a free mass under the push alone (exact pulse, fine grid)."""
    fine = np.linspace(float(t[0]), float(t[-1]), 100001)
    a = np.array([push.shape(s) for s in fine]) * push.magnitude / mass
    v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(fine))])
    x = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(fine))])
    return np.interp(t, fine, x)


def emulation_error(cols: Mapping[str, np.ndarray], push: Push, mass: float) -> dict[str, float]:
    """Emulated against ideal displacement along x and z at the end of the run (ratios, 1 = ideal) and
    the largest deviation from the ideal path (m)."""
    t = cols["time"]
    i0 = int(np.searchsorted(t, push.start))
    ideal = ideal_displacement(t, push, mass)
    out: dict[str, float] = {}
    for axis, k in (("x", 0), ("z", 2)):
        moved = cols[column(PLATFORM, axis)] - cols[column(PLATFORM, axis)][i0]
        target = ideal * push.direction[k]
        out[f"ratio_{axis}"] = float(moved[-1] / target[-1]) if target[-1] else math.nan
        out[f"max_error_{axis}"] = float(np.max(np.abs(moved[i0:] - target[i0:])))
    return out


def reduced_gravity_study(out: Path) -> list[dict[str, object]]:
    """The emulation error of every variant of a reduced_gravity sweep; CSV."""
    system = read_system(scenario_path("reduced_gravity"))
    env = system.values[ENVIRONMENT]
    rows = []
    for r in _rows(out):
        force, mass = float(r[column(ENVIRONMENT, "push_force")]), float(r[column(PLATFORM, TOP_MASS)])
        push = push_schedule({**env, "push_force": force})
        cols = read_csv(out / "traces" / f"{r['scenario']}_{r['key']}.csv")
        rows.append({"push_force": force, "top_mass": mass, **emulation_error(cols, push, mass)})
    rows.sort(key=lambda r: (r["top_mass"], r["push_force"]))
    _write(out / "reduced_gravity.csv", rows)
    return rows


# --------------------------------------------------------------------------- figures
def _run(name: str, folder: Path, variables: Sequence[str],
         sets: Sequence[str] = ()) -> dict[str, np.ndarray]:
    result = run_scenario(scenario_path(name), RunOptions(output=folder / f"{name}.csv", progress=False,
                                                          variables=[*variables, *DESIRED_COLUMNS],
                                                          sets=list(sets), interval=5e-4))
    return read_csv(result.output)


def figures(path: Path = FIGURES / "force_control.png") -> Path:
    """Force against command, position errors in contact, emulated against ideal free-floating motion."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        contact_vars = [NORMAL, F_D_Z, X, Y]
        cf = _run("contact_force", folder, contact_vars)
        cr = _run("contact_rate", folder, [NORMAL])
        cr_stiff = _run("contact_rate", folder, [NORMAL], [f"{ENVIRONMENT}.stiffness=3e7"])
        rg = _run("reduced_gravity", folder, [X, Z])
        rr = _run("reduced_gravity_rate", folder, [X, Z])
    system = read_system(scenario_path("reduced_gravity"))
    push = push_schedule(system.values[ENVIRONMENT])
    mass = float(system.values[PLATFORM]["top_mass"])
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    ax = axes[0]
    ax.plot(cf["time"], cf[F_D_Z], "k--", label="command f_d_z")
    ax.plot(cf["time"], cf[NORMAL], label="contact_force (force scheme)")
    ax.plot(cr["time"], cr[NORMAL], label="contact_rate, k = 1e7 (as assumed)")
    ax.plot(cr_stiff["time"], cr_stiff[NORMAL], label="contact_rate, k = 3e7")
    ax.set(xlabel="t (s)", ylabel="normal force (N)", title="pressing 2 kN on a 1e7 N/m surface")
    ax.legend(fontsize=7)
    ax = axes[1]
    ax.plot(cf["time"], 1e6 * cf[X], label="x")
    ax.plot(cf["time"], 1e6 * cf[Y], label="y")
    ax.set(xlabel="t (s)", ylabel="position error (um)", title="contact_force: lateral errors")
    ax.legend(fontsize=7)
    ax = axes[2]
    t = rg["time"]
    ideal = ideal_displacement(t, push, mass)
    i0 = int(np.searchsorted(t, push.start))
    for axis, k, colour in (("x", 0, "C0"), ("z", 2, "C1")):
        moved = rg[column(PLATFORM, axis)] - rg[column(PLATFORM, axis)][i0]
        ax.plot(t, 1e3 * moved, colour, label=f"{axis} emulated")
        ax.plot(t, 1e3 * ideal * push.direction[k], colour + "--", label=f"{axis} ideal free payload")
        ax.plot(rr["time"], 1e3 * (rr[column(PLATFORM, axis)] - rr[column(PLATFORM, axis)][0]), colour + ":",
                label=f"{axis} rate scheme")
    ax.set(xlabel="t (s)", ylabel="displacement (mm)",
           title=f"zero g, {push.magnitude:g} N push, {mass:g} kg")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def reference_comparison() -> dict[str, dict[str, float]]:
    """The reduced_gravity scenario's emulation error co-simulated and in the monolithic reference
    (whose weight estimate is the exact initial load)."""
    from studies.monolithic import monolithic

    archive = scenario_path("reduced_gravity")
    system = read_system(archive)
    push = push_schedule(system.values[ENVIRONMENT])
    mass = float(system.values[PLATFORM]["top_mass"])
    with tempfile.TemporaryDirectory() as tmp:
        cosim = _run("reduced_gravity", Path(tmp), [X, Z])
    reference = monolithic(archive, rtol=1e-7, interval=5e-4).columns()
    return {"cosim": emulation_error(cosim, push, mass), "monolithic": emulation_error(reference, push, mass)}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=("figures", "contact-map", "reduced-gravity", "reference"))
    parser.add_argument("out", nargs="?", type=Path, help="the sweep folder (contact-map, reduced-gravity)")
    args = parser.parse_args(argv)
    if args.command == "figures":
        print(f"wrote {figures()}")
        return 0
    if args.command == "reference":
        for name, err in reference_comparison().items():
            print(name, " ".join(f"{k} {v:.4g}" for k, v in err.items()))
        return 0
    if args.out is None or not (args.out / "results.csv").exists():
        parser.error(f"{args.command} needs a sweep folder with results.csv and traces/")
    from harness.errors import HarnessError
    from harness.folder_lock import folder_lock

    try:  # writes into the sweep folder: not while a sweep (or another study) writes it
        with folder_lock(args.out, f"studies.force_control {args.command}"):
            rows = contact_map(args.out) if args.command == "contact-map" else reduced_gravity_study(args.out)
    except HarnessError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    keys = list(rows[0])
    print(",".join(keys))
    for r in rows:
        print(",".join(f"{r[k]:.4g}" for k in keys))
    return 0


if __name__ == "__main__":
    sys.exit(main())
