"""README plot of the Environment model: normal force, regularised friction, a mass bouncing on the
contact against its analytic envelope.

    .venv/bin/python -m fmus.environment.plot_contact   # writes fmus/environment/contact.png
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from fmus.environment.contact import PlaneContact, contact_force

HERE = Path(__file__).resolve().parent
CEILING = PlaneContact(point=(0.0, 0.0, 1.6), normal=(0.0, 0.0, -1.0), stiffness=1e7, damping=2e4,
                       friction=0.3, v_slip=1e-3, tool=(0.0, 0.0, 0.0))


def main() -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    depth = np.linspace(-2e-4, 4e-4, 301)
    for rate in (-0.02, 0.0, 0.02):
        force = [contact_force(CEILING, np.array([0, 0, 1.6 + d, 0, 0, 0]),
                               np.array([0, 0, rate, 0, 0, 0])).normal_force for d in depth]
        axes[0].plot(1e3 * depth, force, label=f"delta_dot = {rate:+g} m/s")
    axes[0].set(xlabel="penetration (mm)", ylabel="F_n (N)", title="k = 1e7 N/m, c = 2e4 N.s/m")
    axes[0].legend(fontsize=7)
    slip = np.geomspace(1e-6, 1e-1, 200)
    ratio = [np.linalg.norm(contact_force(CEILING, np.array([0, 0, 1.6001, 0, 0, 0]),
                                          np.array([s, 0, 0, 0, 0, 0])).friction) / (0.3 * 1e3) for s in slip]
    axes[1].semilogx(slip, ratio)
    axes[1].axvline(CEILING.v_slip, color="k", ls=":", label="v_slip")
    axes[1].set(xlabel="slip speed (m/s)", ylabel="|F_t| / (mu F_n)", title="regularised Coulomb friction")
    axes[1].legend(fontsize=7)
    m, load, zeta = 250.0, 2000.0, 0.1
    contact = replace(CEILING, damping=2 * zeta * math.sqrt(CEILING.stiffness * m), friction=0.0)

    def rhs(t, y):
        f = contact_force(contact, np.array([0, 0, y[0], 0, 0, 0]), np.array([0, 0, y[1], 0, 0, 0])).force[2]
        return [y[1], (load + f) / m]

    wn = math.sqrt(contact.stiffness / m)
    t = np.linspace(0.0, 0.05, 2001)
    sol = solve_ivp(rhs, (0, t[-1]), [1.6, 0.0], t_eval=t, rtol=1e-10, atol=1e-13)
    static = load / contact.stiffness
    axes[2].plot(1e3 * t, 1e6 * (sol.y[0] - 1.6), label="250 kg pressed by 2 kN")
    envelope = static * np.exp(-zeta * wn * t) / math.sqrt(1 - zeta**2)
    axes[2].plot(1e3 * t, 1e6 * (static + envelope), "k:", label="F/k (1 +- e^(-zeta wn t)/sqrt(1-zeta^2))")
    axes[2].plot(1e3 * t, 1e6 * (static - envelope), "k:")
    axes[2].set(xlabel="t (ms)", ylabel="penetration (um)", title="zeta = c / (2 sqrt(k m)) = 0.1")
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    path = HERE / "contact.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


if __name__ == "__main__":
    print(f"wrote {main()}")
