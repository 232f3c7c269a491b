"""Declared variables of the ForceController FMU (no FMI), its default gains and their mapping."""

from __future__ import annotations

from collections.abc import Mapping

from fmus.common.geometry_table import GEOMETRY_VARIABLES
from fmus.common.variables import Variable, vector
from fmus.common.vocabulary import (
    COMMANDED_WRENCH,
    DESIRED,
    DESIRED_LIMB_FORCE,
    LIMB_LENGTH,
    LIMB_RATE,
    MEASURED_FORCE,
    N_LIMBS,
    POSE,
    POSE_UNITS,
    SPOOL_COMMAND,
    STATE,
    TWIST,
    TWIST_UNITS,
    WRENCH_UNITS,
    limb_names,
    limb_pattern,
)
from fmus.controllers.force_controller.force_control import ConditionLimits, ForceControlOptions, ForceGains
from fmus.controllers.inputs_table import NOMINAL_LENGTHS, NOMINAL_POSE, desired_inputs

KP_UNITS = ("N/m", "N/m", "N/m", "N.m/rad", "N.m/rad", "N.m/rad")
KV_UNITS = ("N.s/m", "N.s/m", "N.s/m", "N.m.s/rad", "N.m.s/rad", "N.m.s/rad")

#: the FMU's start gains; how they were chosen and the test that checks them:
#: fmus/controllers/design/gains.py
DEFAULT_FORCE_GAINS = ForceGains(
    Kp=(1.11e7, 1.11e7, 1.14e7, 1.19e6, 1.19e6, 2.08e6),  # N/m (x, y, z), N.m/rad (alpha, beta, gamma)
    Kv=(7.75e4, 7.75e4, 7.98e4, 8.30e3, 8.31e3, 1.45e4),  # N.s/m, N.m.s/rad
    kf=1.71e-7,  # m/N
)


def _force_table() -> tuple[Variable, ...]:
    g, lim, opt = DEFAULT_FORCE_GAINS, ConditionLimits(), ForceControlOptions()
    params: list[Variable] = list(GEOMETRY_VARIABLES)
    for k, a in enumerate(POSE):
        params.append(
            Variable(
                f"Kp_{a}", "parameter", float(g.Kp[k]), KP_UNITS[k], f"task stiffness gain on {a} (eq. 10)"
            )
        )
    for k, a in enumerate(POSE):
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
            "kv_flow",
            "parameter",
            g.kv_flow,
            "s",
            "flow feed-forward: spool opening per m/s of an extending limb, added to eq. 11 (0 = off)",
        ),
        Variable(
            "kv_flow_retract",
            "parameter",
            g.kv_flow_retract,
            "s",
            "flow feed-forward: spool opening per m/s of a retracting limb (0 = off)",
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
    for a in POSE:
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
        Variable(n, "input", NOMINAL_POSE[k], POSE_UNITS[k], f"measured {n} (used unless pose_from_fk)")
        for k, n in enumerate(POSE)
    ) + tuple(
        Variable(n, "input", 0.0, TWIST_UNITS[k], f"measured {n}, base frame (used unless pose_from_fk)")
        for k, n in enumerate(TWIST)
    )
    wrench = tuple(
        Variable(
            n, "input", 0.0, WRENCH_UNITS[k], f"desired wrench on {POSE[k]} (used when force_mode_{POSE[k]})"
        )
        for k, n in enumerate(COMMANDED_WRENCH)
    )
    inputs = (
        desired_inputs()
        + measured
        + vector(
            MEASURED_FORCE, N_LIMBS, "input", 0.0, "N",
            "measured actuator force of limb {i} (positive extends)"
        )
        + vector(
            LIMB_LENGTH, N_LIMBS, "input", NOMINAL_LENGTHS, "m",
            "measured length of limb {i} (used if pose_from_fk)"
        )
        + vector(LIMB_RATE, N_LIMBS, "input", 0.0, "m/s", "measured rate of limb {i} (used if pose_from_fk)")
        + wrench
    )
    law_inputs = (*DESIRED, *STATE, *limb_names(LIMB_LENGTH), *limb_names(LIMB_RATE), *COMMANDED_WRENCH)
    ff = tuple(
        Variable(
            f"ff_{a}",
            "output",
            0.0,
            WRENCH_UNITS[k],
            f"feed-forward wrench on {a} (weight estimate, 0 until t_ff_end)",
        )
        for k, a in enumerate(POSE)
    )
    outputs = (
        vector(
            SPOOL_COMMAND,
            N_LIMBS,
            "output",
            0.0,
            "m",
            "spool command of limb {i}: sat(kf (F_des - F_meas) + kv_flow(+-) Ldot)",
            depends_on=(*law_inputs, limb_pattern(MEASURED_FORCE)),
        )
        + vector(
            DESIRED_LIMB_FORCE,
            N_LIMBS,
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
                depends_on=(*POSE, *limb_names(LIMB_LENGTH)),
            ),
        )
        + ff
    )
    return tuple(params) + inputs + outputs


FORCE_CONTROLLER_VARIABLES = _force_table()


def force_settings(values: Mapping[str, object]) -> tuple[ForceGains, ConditionLimits, ForceControlOptions]:
    """The force scheme's gains, condition limits and switches from FMU parameter values."""
    v = values
    gains = ForceGains(
        tuple(float(v[f"Kp_{a}"]) for a in POSE),
        tuple(float(v[f"Kv_{a}"]) for a in POSE),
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
        force_mode=tuple(bool(v[f"force_mode_{a}"]) for a in POSE),
        pose_from_fk=bool(v["pose_from_fk"]),
    )
    return gains, limits, options
