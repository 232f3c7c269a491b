"""Plot the controllers' open-loop response to the paper's move and the linearised closed-loop poles.

Open loop: the measured pose/limbs are held at the nominal pose (plant disconnected) while the Setpoint
steps z from 1.400 to 1.402 m at 0.1 s (and, dashed, the smooth 50 ms point-to-point move); the plot
shows what each controller commands. Run: .venv/bin/python -m fmus.controllers.design.plot_open_loop
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fmus.common.kinematics import Geometry, inverse_kinematics  # noqa: E402
from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS, DEFAULT_RATE_GAINS  # noqa: E402
from fmus.controllers.design.linear_analysis import closed_loop_poles, linear_model  # noqa: E402
from fmus.controllers.force_controller.force_control import (  # noqa: E402
    ConditionLimits,
    ForceControlLaw,
    ForceControlOptions,
)
from fmus.controllers.rate_controller.rate_control import rate_control  # noqa: E402
from fmus.controllers.setpoint.setpoint import SMOOTH, STEP, SetpointParameters, setpoint  # noqa: E402

OUT = Path(__file__).resolve().parent / "open_loop_response.png"  # beside fmus/controllers/design/README.md


def main(out: Path = OUT) -> Path:
    geom = Geometry.reference()
    nominal = np.array([0.0, 0.0, 1.40, 0.0, 0.0, 0.0])
    L_nom = inverse_kinematics(geom, nominal).length
    t = np.arange(0.0, 0.25, 5e-4)
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    for profile, style in ((STEP, "-"), (SMOOTH, "--")):
        params = SetpointParameters(profile=profile)
        law = ForceControlLaw(geom, DEFAULT_FORCE_GAINS, ConditionLimits(), ForceControlOptions(), nominal)
        z, i1, f1, xs1 = [], [], [], []
        for tk in t:
            pose_d, twist_d = setpoint(params, tk)
            z.append(pose_d[2])
            i1.append(rate_control(geom, DEFAULT_RATE_GAINS, pose_d, twist_d, L_nom, np.zeros(6))[0])
            out_f = law.evaluate(tk, pose_d, twist_d, nominal, np.zeros(6), np.zeros(6))
            f1.append(out_f.F_des[0])
            xs1.append(out_f.xs[0])
        label = "step" if profile == STEP else "smooth 50 ms"
        ax[0, 0].plot(t, 1e3 * (np.array(z) - 1.4), style, label=label)
        ax[0, 1].plot(t, 1e6 * np.array(i1), style, label=label)
        ax[1, 0].plot(t, 1e-3 * np.array(f1), style, label=f"F_des[1] {label}")
        ax[1, 0].plot(t, 1e3 * np.array(xs1), style, label=f"xs[1] (mm) {label}")
    ax[0, 0].set(title="Setpoint: z_d - 1.400 m", xlabel="t (s)", ylabel="mm")
    ax[0, 1].set(title="RateController: i[1], plant held (open loop)", xlabel="t (s)", ylabel="uA")
    ax[1, 0].set(title="ForceController: F_des[1] (kN) and xs[1] (mm), open loop", xlabel="t (s)")
    model = linear_model()
    for scheme, gains, marker in (("rate", DEFAULT_RATE_GAINS, "x"), ("force", DEFAULT_FORCE_GAINS, "o")):
        p = closed_loop_poles(model, scheme, gains)
        ax[1, 1].plot(p.real, p.imag, marker, mfc="none", label=f"{scheme} scheme")
    ax[1, 1].set(
        title="Linearised closed-loop poles at the nominal pose", xlabel="Re (1/s)", ylabel="Im (rad/s)"
    )
    ax[1, 1].set_xscale("symlog", linthresh=1.0)
    for a in ax.flat:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(main())
