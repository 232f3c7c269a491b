"""Declarative variable tables of the Setpoint, RateController and ForceController FMUs (no FMI)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from fmus.common.geometry_table import GEOMETRY_VARIABLES
from fmus.common.kinematics import Geometry, inverse_kinematics
from fmus.common.parameters import REFERENCE
from fmus.common.variables import Variable, names, vector
from fmus.controllers.design.gains import DEFAULT_FORCE_GAINS, DEFAULT_RATE_GAINS
from fmus.controllers.force_controller.force_control import ConditionLimits, ForceControlOptions, ForceGains
from fmus.controllers.rate_controller.rate_control import RateGains
from fmus.controllers.setpoint.setpoint import SetpointParameters

AXES = ("x", "y", "z", "alpha", "beta", "gamma")
TWIST = ("vx", "vy", "vz", "wx", "wy", "wz")
POSE_UNITS = ("m", "m", "m", "rad", "rad", "rad")
TWIST_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
WRENCH = ("f_d_x", "f_d_y", "f_d_z", "m_d_alpha", "m_d_beta", "m_d_gamma")
WRENCH_UNITS = ("N", "N", "N", "N.m", "N.m", "N.m")
KP_UNITS = ("N/m", "N/m", "N/m", "N.m/rad", "N.m/rad", "N.m/rad")
KV_UNITS = ("N.s/m", "N.s/m", "N.s/m", "N.m.s/rad", "N.m.s/rad", "N.m.s/rad")

DESIRED_POSE = tuple(f"{a}_d" for a in AXES)
DESIRED_TWIST = tuple(f"{a}_d" for a in TWIST)
DESIRED = DESIRED_POSE + DESIRED_TWIST
MEASURED_POSE = AXES
MEASURED_TWIST = TWIST
MEASURED = MEASURED_POSE + MEASURED_TWIST
_NOMINAL = tuple(float(v) for v in REFERENCE.nominal_pose)
_SP = SetpointParameters()
#: limb lengths at the nominal pose: the start values of the L inputs (zero error when run alone)
NOMINAL_LENGTHS = tuple(
    float(v) for v in inverse_kinematics(Geometry.reference(), np.array(REFERENCE.nominal_pose)).length
)


def _desired_inputs() -> tuple[Variable, ...]:
    pose = tuple(
        Variable(
            n, "input", _NOMINAL[k], POSE_UNITS[k], f"desired {AXES[k]} (base frame, Z-Y-X Euler angles)"
        )
        for k, n in enumerate(DESIRED_POSE)
    )
    twist = tuple(
        Variable(n, "input", 0.0, TWIST_UNITS[k], f"desired {TWIST[k]} (twist in the base frame)")
        for k, n in enumerate(DESIRED_TWIST)
    )
    return pose + twist


# --------------------------------------------------------------------------- Setpoint
def _setpoint_table() -> tuple[Variable, ...]:
    params: list[Variable] = [
        Variable(
            "profile", "parameter", int(_SP.profile), "", "0 step, 1 smooth point-to-point (quintic), 2 sine"
        ),
    ]
    for k, a in enumerate(AXES):
        params.append(Variable(f"{a}_0", "parameter", float(_SP.pose_0[k]), POSE_UNITS[k], f"initial {a}"))
    for k, a in enumerate(AXES):
        params.append(
            Variable(
                f"{a}_1",
                "parameter",
                float(_SP.pose_1[k]),
                POSE_UNITS[k],
                f"final {a} (step, point-to-point)",
            )
        )
    params += [
        Variable(
            "t_start",
            "parameter",
            float(_SP.t_start),
            "s",
            "time of the step / start of the move / start of the sine",
        ),
        Variable("duration", "parameter", float(_SP.duration), "s", "duration of the point-to-point move"),
    ]
    for k, a in enumerate(AXES):
        params.append(Variable(f"amplitude_{a}", "parameter", 0.0, POSE_UNITS[k], f"sine amplitude on {a}"))
    for a in AXES:
        params.append(Variable(f"frequency_{a}", "parameter", 1.0, "Hz", f"sine frequency on {a}"))
    for a in AXES:
        params.append(Variable(f"phase_{a}", "parameter", 0.0, "rad", f"sine phase on {a}"))
    outputs = tuple(
        Variable(n, "output", _NOMINAL[k], POSE_UNITS[k], f"desired {AXES[k]}")
        for k, n in enumerate(DESIRED_POSE)
    ) + tuple(
        Variable(n, "output", 0.0, TWIST_UNITS[k], f"desired {TWIST[k]} (base frame)")
        for k, n in enumerate(DESIRED_TWIST)
    )
    return tuple(params) + outputs


SETPOINT_VARIABLES = _setpoint_table()


# --------------------------------------------------------------------------- RateController
def _rate_table() -> tuple[Variable, ...]:
    g = DEFAULT_RATE_GAINS
    params = GEOMETRY_VARIABLES + (
        Variable("kp", "parameter", g.kp, "A/m", "current per metre of limb length error (eq. 9)"),
        Variable("kv", "parameter", g.kv, "A.s/m", "current per m/s of limb rate error (eq. 9)"),
        Variable("rated_current", "parameter", g.rated_current, "A", "saturation of the valve currents"),
    )
    inputs = (
        _desired_inputs()
        + vector("L", 6, "input", NOMINAL_LENGTHS, "m", "measured length of limb {i}")
        + vector("Ldot", 6, "input", 0.0, "m/s", "measured rate of limb {i}")
    )
    outputs = (
        vector(
            "i",
            6,
            "output",
            0.0,
            "A",
            "servovalve current of limb {i}: sat(-kp (L - L_d) - kv (Ldot - Ldot_d)), positive extends",
            depends_on=("L[{i}]", "Ldot[{i}]", *DESIRED),
        )
        + vector(
            "L_d",
            6,
            "output",
            NOMINAL_LENGTHS,
            "m",
            "desired length of limb {i} (inverse kinematics)",
            depends_on=DESIRED_POSE,
        )
        + vector(
            "Ldot_d",
            6,
            "output",
            0.0,
            "m/s",
            "desired rate of limb {i}, H(pose_d)^T twist_d",
            depends_on=DESIRED,
        )
    )
    return params + inputs + outputs


RATE_CONTROLLER_VARIABLES = _rate_table()


# --------------------------------------------------------------------------- ForceController
def _force_table() -> tuple[Variable, ...]:
    g, lim, opt = DEFAULT_FORCE_GAINS, ConditionLimits(), ForceControlOptions()
    params: list[Variable] = list(GEOMETRY_VARIABLES)
    for k, a in enumerate(AXES):
        params.append(
            Variable(
                f"Kp_{a}", "parameter", float(g.Kp[k]), KP_UNITS[k], f"task stiffness gain on {a} (eq. 10)"
            )
        )
    for k, a in enumerate(AXES):
        params.append(
            Variable(
                f"Kv_{a}", "parameter", float(g.Kv[k]), KV_UNITS[k], f"task damping gain on {a} (eq. 10)"
            )
        )
    params += [
        Variable("kf", "parameter", g.kf, "m/N", "spool opening per newton of limb force error (eq. 11)"),
        Variable(
            "xs_max", "parameter", g.xs_max, "m", "saturation of the spool commands (valve max opening)"
        ),
        Variable(
            "kv_flow", "parameter", g.kv_flow, "s",
            "flow feed-forward: spool opening per m/s of an extending limb, added to eq. 11 (0 = off)"
        ),
        Variable(
            "kv_flow_retract", "parameter", g.kv_flow_retract, "s",
            "flow feed-forward: spool opening per m/s of a retracting limb (0 = off)"
        ),
        Variable(
            "gravity_ff",
            "parameter",
            opt.gravity_ff,
            "",
            "add the weight estimated in [t_ff_start, t_ff_end]",
        ),
        Variable("t_ff_start", "parameter", opt.t_ff_start, "s", "start of the weight estimation window"),
        Variable(
            "t_ff_end",
            "parameter",
            opt.t_ff_end,
            "s",
            "end of the weight estimation window (ff active after)",
        ),
    ]
    for a in AXES:
        params.append(
            Variable(
                f"force_mode_{a}",
                "parameter",
                False,
                "",
                f"control the wrench component on {a} instead of the pose",
            )
        )
    params += [
        Variable("cond_H_warn", "parameter", lim.warn, "1", "log a warning when cond(H) exceeds this"),
        Variable(
            "cond_H_max", "parameter", lim.max, "1", "fail the step (no inversion) when cond(H) exceeds this"
        ),
        Variable(
            "pose_from_fk",
            "parameter",
            opt.pose_from_fk,
            "",
            "measure the pose from L, Ldot (forward kinematics)",
        ),
    ]
    measured = tuple(
        Variable(n, "input", _NOMINAL[k], POSE_UNITS[k], f"measured {n} (used unless pose_from_fk)")
        for k, n in enumerate(MEASURED_POSE)
    ) + tuple(
        Variable(n, "input", 0.0, TWIST_UNITS[k], f"measured {n}, base frame (used unless pose_from_fk)")
        for k, n in enumerate(MEASURED_TWIST)
    )
    wrench = tuple(
        Variable(
            n, "input", 0.0, WRENCH_UNITS[k], f"desired wrench on {AXES[k]} (used when force_mode_{AXES[k]})"
        )
        for k, n in enumerate(WRENCH)
    )
    inputs = (
        _desired_inputs()
        + measured
        + vector("F_meas", 6, "input", 0.0, "N", "measured actuator force of limb {i} (positive extends)")
        + vector("L", 6, "input", NOMINAL_LENGTHS, "m", "measured length of limb {i} (used if pose_from_fk)")
        + vector("Ldot", 6, "input", 0.0, "m/s", "measured rate of limb {i} (used if pose_from_fk)")
        + wrench
    )
    law_inputs = (*DESIRED, *MEASURED, *names("L", 6), *names("Ldot", 6), *WRENCH)
    ff = tuple(
        Variable(
            f"ff_{a}",
            "output",
            0.0,
            WRENCH_UNITS[k],
            f"feed-forward wrench on {a} (weight estimate, 0 until t_ff_end)",
        )
        for k, a in enumerate(AXES)
    )
    outputs = (
        vector(
            "xs",
            6,
            "output",
            0.0,
            "m",
            "spool command of limb {i}: sat(kf (F_des - F_meas) + kv_flow(+-) Ldot)",
            depends_on=(*law_inputs, "F_meas[{i}]"),
        )
        + vector(
            "F_des",
            6,
            "output",
            0.0,
            "N",
            "desired force of limb {i} (eq. 10 + feed-forward)",
            depends_on=law_inputs,
        )
        + (
            Variable(
                "cond_H",
                "output",
                1.0,
                "1",
                "condition number of H at the measured pose",
                depends_on=(*MEASURED_POSE, *names("L", 6)),
            ),
        )
        + ff
    )
    return tuple(params) + inputs + outputs


FORCE_CONTROLLER_VARIABLES = _force_table()


# --------------------------------------------------------------------------- parameter mapping
def setpoint_parameters(values: Mapping[str, object]) -> SetpointParameters:
    """The Setpoint profile from FMU parameter values."""
    v = values
    return SetpointParameters(
        profile=int(v["profile"]),
        pose_0=tuple(float(v[f"{a}_0"]) for a in AXES),
        pose_1=tuple(float(v[f"{a}_1"]) for a in AXES),
        t_start=float(v["t_start"]),
        duration=float(v["duration"]),
        amplitude=tuple(float(v[f"amplitude_{a}"]) for a in AXES),
        frequency=tuple(float(v[f"frequency_{a}"]) for a in AXES),
        phase=tuple(float(v[f"phase_{a}"]) for a in AXES),
    )


def rate_gains(values: Mapping[str, object]) -> RateGains:
    """The rate scheme's gains (eq. 9) from FMU parameter values."""
    return RateGains(float(values["kp"]), float(values["kv"]), float(values["rated_current"]))


def force_settings(values: Mapping[str, object]) -> tuple[ForceGains, ConditionLimits, ForceControlOptions]:
    """The force scheme's gains, condition limits and switches from FMU parameter values."""
    v = values
    gains = ForceGains(
        tuple(float(v[f"Kp_{a}"]) for a in AXES),
        tuple(float(v[f"Kv_{a}"]) for a in AXES),
        float(v["kf"]),
        float(v["xs_max"]),
        float(v["kv_flow"]),
        float(v["kv_flow_retract"]),
    )
    limits = ConditionLimits(float(v["cond_H_warn"]), float(v["cond_H_max"]))
    options = ForceControlOptions(
        gravity_ff=bool(v["gravity_ff"]),
        t_ff_start=float(v["t_ff_start"]),
        t_ff_end=float(v["t_ff_end"]),
        force_mode=tuple(bool(v[f"force_mode_{a}"]) for a in AXES),
        pose_from_fk=bool(v["pose_from_fk"]),
    )
    return gains, limits, options
