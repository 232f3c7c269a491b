"""Generate the scenario sources in ssp/ (SSD and SSV files) from the FMUs' declared tables.

    .venv/bin/python ssp/generate.py          # rewrite the files
    .venv/bin/python ssp/generate.py --check  # exit 1 if a committed file differs (used by the tests)

The scenarios are the records of buildtools/scenarios.py; this file writes their systems and the
parameter files they name. Every value comes from one place: the reference parameter set
(fmus/common/parameters.py) through the FMUs' variable tables. The actuators start in equilibrium
with the load each carries: their input F_init is connected to the platform's holding forces
F_hold[k] (init_mode 2), so a payload or pose change needs no new parameter file.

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

from buildtools.scenarios import SCENARIOS, Scenario, scenario_named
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


def scenario(name: str) -> SystemWriter:
    """The system structure of scenario `name` (its record in buildtools.scenarios): the paper's
    system under the record's scheme, plus its extra components."""
    record = scenario_named(name)
    system = SystemWriter(record.name, start=0.0, stop=record.stop, step=record.step)
    for component in record.components:
        model = component_model(record, component)
        system.component(component, model.source, model.connectors(), parameters=record.file_of(component))
    for connection in record.scheme.connections():
        system.connect(*connection)
    for extra in record.extras:
        for connection in EXTRA_CONNECTIONS[extra]():
            system.connect(*connection)
    return system


# --------------------------------------------------------------------------- force control
ENVIRONMENT = Model(vocab.ENVIRONMENT_MODEL.name, ENVIRONMENT_VARIABLES)
WRENCH_SETPOINT = Model(vocab.WRENCH_SETPOINT.name, WRENCH_SETPOINT_VARIABLES)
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


#: the model of each component that is the same under every scheme
COMPONENT_MODELS = {vocab.SETPOINT: SETPOINT, vocab.PLATFORM: PLATFORM, vocab.ENVIRONMENT: ENVIRONMENT,
                    vocab.FORCE_COMMAND: WRENCH_SETPOINT, **{a: ACTUATOR for a in vocab.ACTUATORS}}
#: the controller model of each scheme
CONTROLLERS = {m.name: m for m in (RATE, FORCE)}
#: how each extra component is wired into the paper's system
EXTRA_CONNECTIONS = {vocab.ENVIRONMENT: vocab.environment_connections,
                     vocab.FORCE_COMMAND: vocab.force_command_connections}


def component_model(record: Scenario, component: str) -> Model:
    """The model of `component` in the scenario `record`."""
    if component == vocab.CONTROLLER:
        return CONTROLLERS[record.scheme.controller.name]
    return COMPONENT_MODELS[component]


def write_all(folder: Path) -> list[Path]:
    """Write every SSD (<scenario>.ssd) and SSV into `folder`."""
    written = []
    for filename, (model, overrides) in (parameter_files() | force_parameter_files()).items():
        written.append(write_ssv(folder / filename, PARAMETER_SET_NAME, model.parameters(overrides)))
    for record in SCENARIOS:
        written.append(scenario(record.name).write(folder, f"{record.name}.ssd"))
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
