"""Generate the scenario sources in ssp/ (SSD and SSV files) from the FMUs' declared tables.

    .venv/bin/python ssp/generate.py          # rewrite the files
    .venv/bin/python ssp/generate.py --check  # exit 1 if a committed file differs (used by the tests)

Every value comes from one place: the reference parameter set (fmus/common/parameters.py) through
the FMUs' variable tables. The actuators start in equilibrium with the load each carries: their
input F_init is connected to the platform's holding forces F_hold[k] (init_mode 2), so a payload or
pose change needs no new parameter file.

libcosim applies only the first ParameterBinding of a component, so every component has exactly one
.ssv; files are shared where the values are the same (one `actuator_*.ssv` for all six actuators,
one setpoint file for all scenarios). Ecos applies only the parameter sets of one name (its
`--parameterSet`), so every .ssv has the same ParameterSet name, `scenario`
(buildtools.ssp_write.PARAMETER_SET_NAME). The geometry appears in the platform's and in the
controllers' files: the generator writes it from one source and a test checks the copies agree.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from buildtools.ssp_write import PARAMETER_SET_NAME, SystemWriter, write_ssv
from fmus.common import vocabulary as vocab
from fmus.common.variables import Variable
from fmus.controllers.design.linear_analysis import flow_feedforward_gain
from fmus.controllers.force_controller.table import FORCE_CONTROLLER_VARIABLES
from fmus.controllers.rate_controller.table import RATE_CONTROLLER_VARIABLES
from fmus.controllers.setpoint.table import SETPOINT_VARIABLES
from fmus.controllers.wrench_setpoint.table import WRENCH_SETPOINT_VARIABLES
from fmus.environment.table import ENVIRONMENT_VARIABLES, TOOL_HEIGHT
from fmus.hydraulics.table import VARIABLES as ACTUATOR_VARIABLES
from fmus.hydraulics.valves import PROPORTIONAL, SERVO
from fmus.platform_dynamics.table import VARIABLES as PLATFORM_VARIABLES

SSP_DIR = Path(__file__).resolve().parent

#: Scenario defaults: the paper's move (z 1.400 -> 1.402 m at t = 0.1 s).
STOP_TIME = {"step_rate": 2.5, "step_force": 0.4, "step_force_ff": 0.4}
#: The calibrated scenarios (studies/paper_set.py CALIBRATED, gains of the paper's rule): each is the
#: reference scenario it names with the paper_* parameter files; the same steps, and stop times that
#: show the settled response (the rate scheme settles in ~0.12 s here).
PAPER = {"paper_step_rate": "step_rate", "paper_step_force": "step_force",
         "paper_step_force_ff": "step_force_ff"}
STOP_TIME.update({"paper_step_rate": 0.6, "paper_step_force": 0.4, "paper_step_force_ff": 0.4})
#: s: the largest steps (of 1e-4, 2e-4, 5e-4, 1e-3, 2e-3 s) that keep the co-simulated z within 1 % of
#: the move (20 um) of the monolithic reference at all times for both master algorithms with the
#: default coupling (harness.coupling: the midpoint, feed-through resolved; `python -m
#: studies.accuracy`, README Accuracy), max |dz| Gauss-Seidel / Jacobi: the rate scheme 1e-3 s
#: (4.75 / 11.0 um; Jacobi diverges at 2e-3 s), the force schemes 5e-4 s (8.2 / 11.0 um; 1e-3 s:
#: 220 um); the calibrated sets, with their higher gains: rate 5e-4 s (8.4 / 9.2 um), force 2e-4 s
#: (3.4 / 3.2 um; Jacobi 37 um at 3e-4 s).
BASE_STEP = {"step_rate": 1e-3, "step_force": 5e-4, "step_force_ff": 5e-4}
BASE_STEP.update({"paper_step_rate": 5e-4, "paper_step_force": 2e-4, "paper_step_force_ff": 2e-4})



@dataclass(frozen=True)
class Model:
    """One FMU type as the scenarios use it."""

    name: str  # model name: resources/<name>.fmu
    variables: Sequence[Variable]

    @property
    def source(self) -> str:
        return f"resources/{self.name}.fmu"

    def connectors(self) -> list[tuple[str, str, str, str | None]]:
        """Every input and output, with its type and unit."""
        return [
            (v.name, v.causality, v.type, v.unit if v.type == "Real" else None)
            for v in self.variables
            if v.causality in ("input", "output")
        ]

    def parameters(self, overrides: dict[str, object] | None = None) -> list[tuple[str, object, str | None]]:
        """All parameters with their start values (or overrides), as SSV entries."""
        overrides = dict(overrides or {})
        unknown = set(overrides) - {v.name for v in self.variables if v.causality == "parameter"}
        if unknown:
            raise KeyError(f"{self.name}: unknown parameters {sorted(unknown)}")
        rows = []
        for v in self.variables:
            if v.causality != "parameter":
                continue
            value = overrides.get(v.name, v.start)
            value = type(v.start)(value) if not isinstance(v.start, bool) else bool(value)
            rows.append((v.name, value, v.unit if v.type == "Real" else None))
        return rows


PLATFORM = Model(vocab.PLATFORM_DYNAMICS.name, PLATFORM_VARIABLES)
ACTUATOR = Model(vocab.HYDRAULIC_ACTUATOR.name, ACTUATOR_VARIABLES)
SETPOINT = Model(vocab.SETPOINT_MODEL.name, SETPOINT_VARIABLES)
RATE = Model(vocab.RATE_CONTROLLER.name, RATE_CONTROLLER_VARIABLES)
FORCE = Model(vocab.FORCE_CONTROLLER.name, FORCE_CONTROLLER_VARIABLES)


def parameter_files() -> dict[str, tuple[Model, dict[str, object]]]:
    """SSV file name -> (model, parameter overrides)."""
    # each actuator starts in equilibrium with the load it carries: input F_init <- platform.F_hold[k]
    hold = {"init_mode": 2}
    return {
        "platform.ssv": (PLATFORM, {}),
        "setpoint_paper_move.ssv": (SETPOINT, {}),
        "actuator_servovalve.ssv": (ACTUATOR, {**hold, "valve_type": SERVO}),
        "actuator_proportional.ssv": (ACTUATOR, {**hold, "valve_type": PROPORTIONAL}),
        "rate_controller.ssv": (RATE, {}),
        "force_controller.ssv": (FORCE, {"gravity_ff": False}),
        "force_controller_ff.ssv": (FORCE, {"gravity_ff": True}),
        **paper_parameter_files(),
    }


def paper_parameter_files() -> dict[str, tuple[Model, dict[str, object]]]:
    """The paper_* SSV files: the calibrated set and the gains of the paper's rule."""
    from studies.paper_set import (
        CALIBRATED_FORCE_GAINS,
        CALIBRATED_RATE_GAINS,
        calibrated_parameters,
        component_values,
    )

    values = component_values(calibrated_parameters())
    hold = {"init_mode": 2, **values["actuator"]}
    g = CALIBRATED_FORCE_GAINS
    force = {"kf": g.kf, **{f"Kp_{a}": k for a, k in zip(vocab.POSE, g.Kp, strict=True)},
             **{f"Kv_{a}": k for a, k in zip(vocab.POSE, g.Kv, strict=True)}}
    return {
        "paper_platform.ssv": (PLATFORM, values["platform"]),
        "paper_actuator_servovalve.ssv": (ACTUATOR, {**hold, "valve_type": SERVO}),
        "paper_actuator_proportional.ssv": (ACTUATOR, {**hold, "valve_type": PROPORTIONAL}),
        "paper_rate_controller.ssv": (RATE, {"kp": CALIBRATED_RATE_GAINS.kp, "kv": CALIBRATED_RATE_GAINS.kv}),
        "paper_force_controller.ssv": (FORCE, {**force, "gravity_ff": False}),
        "paper_force_controller_ff.ssv": (FORCE, {**force, "gravity_ff": True}),
    }


@dataclass(frozen=True)
class Variant:
    """A scenario built on the system of another one."""

    name: str
    stop: float
    step: float
    setpoint_ssv: str
    controller_ssv: str | None  # None: the base scenario's



def scenario(name: str, variant: Variant | None = None) -> SystemWriter:
    """The system structure of one scenario (`variant`: another name, stop, step and parameter files
    on the same system, for the force-control scenarios)."""
    paper, name = name, PAPER.get(name, name)  # a paper_* scenario: its reference one, paper_* files
    scheme = "rate" if name == "step_rate" else "force"
    controller = RATE if scheme == "rate" else FORCE
    controller_ssv = {
        "step_rate": "rate_controller.ssv",
        "step_force": "force_controller.ssv",
        "step_force_ff": "force_controller_ff.ssv",
    }[name]
    actuator_ssv = "actuator_servovalve.ssv" if scheme == "rate" else "actuator_proportional.ssv"
    platform_ssv = "platform.ssv"
    if paper in PAPER:
        controller_ssv, actuator_ssv, platform_ssv = (f"paper_{f}" for f in (controller_ssv, actuator_ssv,
                                                                            platform_ssv))
    name = paper
    setpoint_ssv = "setpoint_paper_move.ssv"
    title, stop, step = name, STOP_TIME.get(name), BASE_STEP.get(name)
    if variant is not None:
        title, stop, step = variant.name, variant.stop, variant.step
        setpoint_ssv, controller_ssv = variant.setpoint_ssv, variant.controller_ssv or controller_ssv
    system = SystemWriter(title, start=0.0, stop=stop, step=step)
    system.component(vocab.SETPOINT, SETPOINT.source, SETPOINT.connectors(), parameters=setpoint_ssv)
    system.component(vocab.CONTROLLER, controller.source, controller.connectors(), parameters=controller_ssv)
    for k in vocab.LIMBS:
        system.component(vocab.actuator(k), ACTUATOR.source, ACTUATOR.connectors(), parameters=actuator_ssv)
    system.component(vocab.PLATFORM, PLATFORM.source, PLATFORM.connectors(), parameters=platform_ssv)

    for connection in vocab.scheme_connections(scheme):
        system.connect(*connection)
    return system


SCENARIOS = ("step_rate", "step_force", "step_force_ff", *PAPER)


# --------------------------------------------------------------------------- force control (issue 15)
ENVIRONMENT = Model(vocab.ENVIRONMENT_MODEL.name, ENVIRONMENT_VARIABLES)
WRENCH_SETPOINT = Model(vocab.WRENCH_SETPOINT.name, WRENCH_SETPOINT_VARIABLES)
FORCE_SCENARIOS = ("contact_force", "contact_rate", "reduced_gravity", "reduced_gravity_rate")
FORCE_STOP_TIME = {"contact_force": 0.7, "contact_rate": 1.5, "reduced_gravity": 0.5,
                   "reduced_gravity_rate": 0.5}
#: the largest steps within 20 um for both algorithms, as BASE_STEP (max |dz| against the monolithic
#: reference, default coupling, Gauss-Seidel / Jacobi): contact_force 1e-4 s (7.8 / 1.0 um; Gauss-Seidel
#: 29 um at 2e-4 s), contact_rate 1e-3 s (0.58 / 0.07 um), reduced_gravity_rate 1e-3 s (0.09 /
#: 0.24 um); reduced_gravity (free floating, not comparable: README) stays at contact_force's step
FORCE_BASE_STEP = {"contact_force": 1e-4, "contact_rate": 1e-3, "reduced_gravity": 1e-4,
                   "reduced_gravity_rate": 1e-3}
#: the contact: a ceiling 1 mm above the tool point (0.1 m above the CoM) at the nominal pose
CONTACT_GAP = 1e-3
CONTACT_STIFFNESS = 1e7  # N/m
CONTACT_FORCE = 2000.0  # N: the commanded press
_Z0 = float(SETPOINT_VARIABLES[[v.name for v in SETPOINT_VARIABLES].index("z_0")].start)
_CONTACT_ENV = {"plane_z": _Z0 + TOOL_HEIGHT + CONTACT_GAP, "stiffness": CONTACT_STIFFNESS}
_PUSH_ENV = {"stiffness": 0.0, "push_force": 300.0, "push_dir_x": 0.6, "push_dir_y": 0.0, "push_dir_z": 0.8,
             "push_start": 0.1, "push_duration": 0.05, "push_rise": 0.01}
#: weight estimated from the very first sample (the actuators start holding the platform), so the
#: force-mode axes never run without it
_FF_AT_START = {"gravity_ff": True, "t_ff_start": 0.0, "t_ff_end": 0.0}
#: free floating: force mode without damping on the translations, and the flow feed-forward that
#: keeps the force loop from damping the motion (its linear-model optimum, stiffness / force-rate gain)
_FREE = {"force_mode_x": True, "force_mode_y": True, "force_mode_z": True,
         "Kv_x": 0.0, "Kv_y": 0.0, "Kv_z": 0.0,
         "kv_flow": round(flow_feedforward_gain(), 6),
         "kv_flow_retract": round(flow_feedforward_gain(retract=True), 6)}


def force_parameter_files() -> dict[str, tuple[Model, dict[str, object]]]:
    """SSV files of the force-control scenarios."""
    return {
        "setpoint_hold.ssv": (SETPOINT, {"z_1": _Z0}),
        # the rate scheme can only be told where to go: the surface plus F / k, a stiffness it must know
        "setpoint_contact_rate.ssv": (SETPOINT, {
            "profile": 1, "t_start": 0.05, "duration": 0.3,
            "z_1": _Z0 + CONTACT_GAP + CONTACT_FORCE / CONTACT_STIFFNESS}),
        "force_controller_contact.ssv": (FORCE, {**_FF_AT_START, "force_mode_z": True}),
        "force_controller_free.ssv": (FORCE, {**_FF_AT_START, **_FREE}),
        "force_command_contact.ssv": (WRENCH_SETPOINT, {"f_d_z_hold": CONTACT_FORCE, "t_start": 0.05,
                                                        "duration": 0.5, "ramp": 0.1}),
        # residual gravity -gamma m g on f_d_z_hold (0: zero gravity), held from the start
        "force_command_gravity.ssv": (WRENCH_SETPOINT, {"t_start": 0.0, "duration": 1e6, "ramp": 0.0}),
        "environment_contact.ssv": (ENVIRONMENT, _CONTACT_ENV),
        "environment_push.ssv": (ENVIRONMENT, _PUSH_ENV),
    }


def force_scenario(name: str) -> SystemWriter:
    """A force-control scenario: the paper's system plus an `environment` (and a `force_command`)."""
    base = "step_rate" if name.endswith("_rate") else "step_force"
    contact = name.startswith("contact")
    setpoint_ssv = "setpoint_contact_rate.ssv" if name == "contact_rate" else "setpoint_hold.ssv"
    controller_ssv = None if base == "step_rate" else (
        "force_controller_contact.ssv" if contact else "force_controller_free.ssv")
    system = scenario(base, Variant(name, FORCE_STOP_TIME[name], FORCE_BASE_STEP[name], setpoint_ssv,
                                    controller_ssv))
    system.component(vocab.ENVIRONMENT, ENVIRONMENT.source, ENVIRONMENT.connectors(),
                     parameters="environment_contact.ssv" if contact else "environment_push.ssv")
    for connection in vocab.environment_connections():
        system.connect(*connection)
    if base == "step_force":
        system.component(vocab.FORCE_COMMAND, WRENCH_SETPOINT.source, WRENCH_SETPOINT.connectors(),
                         parameters="force_command_contact.ssv" if contact else "force_command_gravity.ssv")
        for connection in vocab.force_command_connections():
            system.connect(*connection)
    return system


def write_all(folder: Path) -> list[Path]:
    """Write every SSD (<scenario>.ssd) and SSV into `folder`."""
    written = []
    for filename, (model, overrides) in (parameter_files() | force_parameter_files()).items():
        written.append(write_ssv(folder / filename, PARAMETER_SET_NAME, model.parameters(overrides)))
    for name in SCENARIOS:
        written.append(scenario(name).write(folder, f"{name}.ssd"))
    for name in FORCE_SCENARIOS:
        written.append(force_scenario(name).write(folder, f"{name}.ssd"))
    return written


def differences(folder: Path = SSP_DIR) -> list[str]:
    """Files in `folder` that differ from what the generator writes now."""
    with tempfile.TemporaryDirectory() as tmp:
        fresh = write_all(Path(tmp))
        return [p.name for p in fresh if not (folder / p.name).exists()
                or (folder / p.name).read_bytes() != p.read_bytes()]


def main(argv: Iterable[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only compare, exit 1 on a difference")
    args = parser.parse_args(list(argv) if argv is not None else None)
    if args.check:
        diff = differences()
        for name in diff:
            print(f"ssp/{name} is out of date: run ssp/generate.py")
        return 1 if diff else 0
    for path in write_all(SSP_DIR):
        print(f"wrote {path.relative_to(SSP_DIR.parent)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
