"""Produce fmus/hydraulics/hydraulic_actuator.png, the README figure (pure model + matplotlib).

.venv/bin/python -m fmus.hydraulics.make_plot
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from fmus.hydraulics.actuator import (
    PROPORTIONAL,
    SERVO,
    ActuatorInputs,
    ActuatorParams,
    ActuatorStepper,
    force,
    initial_state,
)

FIGURE = Path(__file__).resolve().parent / "hydraulic_actuator.png"


def _run(params: ActuatorParams, inputs: ActuatorInputs, h: float, n: int):
    stepper, s = ActuatorStepper(params), initial_state(params, inputs.L)
    out = [s]
    for k in range(n):
        s = stepper.advance(s, replace(inputs, L=inputs.L + inputs.Ldot * k * h), h)
        out.append(s)
    return np.arange(n + 1) * h, out


def make_plot(path: Path = FIGURE) -> Path:
    """Three panels: spool step responses, blocked-piston valve step, cylinder + mass oscillation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P = ActuatorParams()
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.0))
    # (a) spool step responses against their analytic responses
    h = 1e-4
    w, z = P.omega_v, P.zeta_v
    wd = w * math.sqrt(1 - z * z)
    t, servo = _run(replace(P, valve_type=SERVO), ActuatorInputs(i=0.5 * P.i_rated, L=1.4), h, 150)
    t2, prop = _run(replace(P, valve_type=PROPORTIONAL), ActuatorInputs(xs_cmd=0.5 * P.x_max, L=1.4), h, 150)
    tf = np.linspace(0, t[-1], 600)
    x_an = (
        0.5
        * P.x_max
        * (1 - np.exp(-z * w * tf) * (np.cos(wd * tf) + z / math.sqrt(1 - z * z) * np.sin(wd * tf)))
    )
    ax[0].plot(t * 1e3, [s.xs * 1e3 for s in servo], "o", ms=3, label="servovalve (FMU integrator)")
    ax[0].plot(tf * 1e3, x_an * 1e3, "k-", lw=0.8, label="analytic 2nd order")
    ax[0].plot(t2 * 1e3, [s.xs * 1e3 for s in prop], "s", ms=3, label="proportional (FMU integrator)")
    ax[0].plot(
        tf * 1e3, 0.5 * P.x_max * (1 - np.exp(-tf / P.tau_v)) * 1e3, "k--", lw=0.8, label="analytic 1st order"
    )
    ax[0].set(xlabel="t [ms]", ylabel="spool xs [mm]", title="valve step to half opening")
    ax[0].legend(fontsize=7)
    # (b) blocked piston, servovalve stepped open
    t, st = _run(P, ActuatorInputs(i=0.6 * P.i_rated, L=1.4), 1e-3, 120)
    ax[1].plot(t * 1e3, [s.p2 / 1e6 for s in st], label="p2 (cap, fed)")
    ax[1].plot(t * 1e3, [s.p1 / 1e6 for s in st], label="p1 (rod, drained)")
    _, V2 = P.volumes(1.4)
    ax[1].axhline(P.ps / 1e6, color="k", lw=0.6, ls=":", label="ps, pr")
    ax[1].axhline(P.pr / 1e6, color="k", lw=0.6, ls=":")
    ax[1].set(xlabel="t [ms]", ylabel="pressure [MPa]", title="blocked piston, valve stepped open (h = 1 ms)")
    ax[1].legend(fontsize=7)
    # (c) cylinder driving a 50 kg mass, valve closed, no leakage or damping
    M, L0 = 50.0, 1.3
    Pm = replace(P, K1=0.0, c=0.0)
    stepper, s, L, v, h = ActuatorStepper(Pm), initial_state(Pm, L0), L0, 0.05, 2e-5
    ts, xs_ = [], []
    for k in range(1500):
        s = stepper.advance(s, ActuatorInputs(L=L, Ldot=v), h)
        L += v * h
        v += force(s, L, v, Pm) / M * h
        ts.append((k + 1) * h)
        xs_.append((L - L0) * 1e6)
    omega_h = math.sqrt(Pm.hydraulic_stiffness(L0) / M)
    ts = np.array(ts)
    ax[2].plot(ts * 1e3, xs_, label="co-simulated with FMU integrator")
    ax[2].plot(
        ts * 1e3,
        0.05 / omega_h * np.sin(omega_h * ts) * 1e6,
        "k--",
        lw=0.8,
        label=f"linear theory, {omega_h / 2 / math.pi:.1f} Hz",
    )
    ax[2].set(xlabel="t [ms]", ylabel="L - L0 [um]", title="cylinder + 50 kg mass, valve closed")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    print(make_plot())
