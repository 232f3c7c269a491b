"""A small Jacobi master that can re-read every output around every call, for the feed-through tests.

The plain master does, per communication step: set every component's inputs from the outputs of the
previous point, doStep, read its outputs. The re-reading master does the same and, in addition, reads
every output before setting the inputs, right after setting them (twice) and again after doStep, as
hosts such as Ecos do. It passes on the same values (those read after doStep), so its trajectory
must equal the plain master's exactly, and it checks what the extra reads saw:

* reading twice gives the same values;
* an output that depends on no input does not change when inputs are set;
* for the sampled controllers (static laws), a feed-through output read after setting the inputs of
  time t equals what doStep(t) then outputs: both are the law at those inputs and at time t.

Two back ends run the same network: the FMU classes in process (`AdapterInstance`) and the built
FMUs through fmpy (`FmpyInstance`).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from fmus.controllers.force_controller.force_controller_fmu import ForceController
from fmus.controllers.rate_controller.rate_controller_fmu import RateController
from fmus.controllers.setpoint.setpoint_fmu import Setpoint
from fmus.hydraulics.hydraulic_actuator_fmu import HydraulicActuator
from fmus.platform_dynamics.platform_dynamics_fmu import PlatformDynamics
from harness.ssp import SSD_NAME, binding_parameters, read_scenario

ADAPTERS = {
    c.__name__: c for c in (PlatformDynamics, HydraulicActuator, Setpoint, RateController, ForceController)
}
#: static laws sampled at doStep: their feed-through outputs after set(t) equal those after doStep(t)
SAMPLED_LAWS = {"RateController", "ForceController"}
SSP_SOURCES = Path(__file__).resolve().parents[2] / "ssp"


@dataclass(frozen=True)
class Var:
    name: str
    vr: int
    type: str
    causality: str
    depends_on: tuple[str, ...]


@dataclass
class Network:
    """Components (name -> model), their bound parameters and the connections of one scenario."""

    root: Path
    models: dict[str, str]
    parameters: dict[str, list[tuple[str, object]]]
    connections: list[tuple[str, str, str, str]]  # src, src_var, dst, dst_var
    step: float


def network_from_sources(scenario: str, folder: Path) -> Network:
    """The scenario as ssp/ describes it (SSD and SSV sources, no FMU needed)."""
    folder.mkdir(parents=True, exist_ok=True)
    for ssv in SSP_SOURCES.glob("*.ssv"):
        shutil.copy(ssv, folder / ssv.name)
    shutil.copy(SSP_SOURCES / f"{scenario}.ssd", folder / SSD_NAME)
    return network_from_folder(folder)


def network_from_folder(folder: Path) -> Network:
    """The scenario of an unpacked archive (or source) folder."""
    sc = read_scenario(folder, folder.name)
    assert not sc.problems, sc.problems
    models = {c.name: Path(c.source).stem for c in sc.components.values()}
    parameters = {
        c.name: [(name, p.value) for name, p, _ in binding_parameters(sc, c)] for c in sc.components.values()
    }
    conns = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in sc.connections]
    return Network(folder, models, parameters, conns, sc.step_size)


class AdapterInstance:
    """An FMU class in this process, driven through the same calls pythonfmu's binary makes."""

    def __init__(self, model: str, name: str, network: Network) -> None:
        self.slave = ADAPTERS[model](instance_name=name)
        table = ADAPTERS[model].VARIABLES
        self.variables = [Var(v.name, i, v.type, v.causality, v.depends_on) for i, v in enumerate(table)]

    def set_value(self, var: Var, value: object) -> None:
        self.slave.vars[var.vr].setter(value)

    def set_reals(self, vrs: list[int], values: list[float]) -> None:
        self.slave.set_real(vrs, values)

    def get_reals(self, vrs: list[int]) -> list[float]:
        return self.slave.get_real(vrs)

    def setup_experiment(self, t0: float) -> None:
        self.slave.setup_experiment(t0, None, None)

    def enter_init(self) -> None:
        self.slave.enter_initialization_mode()

    def exit_init(self) -> None:
        self.slave.exit_initialization_mode()

    def do_step(self, t: float, h: float) -> None:
        assert self.slave.do_step(t, h), [m.msg for m in self.slave.log_queue]

    def free(self) -> None:
        pass


class FmpyInstance:
    """A built FMU of the unpacked archive, through fmpy's FMU2Slave."""

    def __init__(self, model: str, name: str, network: Network) -> None:
        path = network.root / "resources" / f"{model}.fmu"
        unzipdir = network.root / f"{model}_unzipped"  # one per model: one binary, loaded once
        if not unzipdir.exists():
            shutil.unpack_archive(str(path), str(unzipdir), "zip")
        md = read_model_description(str(path))
        deps = {o.variable.name: tuple(d.name for d in o.dependencies) for o in md.outputs}
        self.variables = [
            Var(v.name, v.valueReference, v.type, v.causality, deps.get(v.name, ()))
            for v in md.modelVariables
        ]
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()

    def set_value(self, var: Var, value: object) -> None:
        setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger, "Boolean": self.fmu.setBoolean}
        setter[var.type]([var.vr], [value])

    def set_reals(self, vrs: list[int], values: list[float]) -> None:
        self.fmu.setReal(vrs, values)

    def get_reals(self, vrs: list[int]) -> list[float]:
        return self.fmu.getReal(vrs)

    def setup_experiment(self, t0: float) -> None:
        self.fmu.setupExperiment(startTime=t0)

    def enter_init(self) -> None:
        self.fmu.enterInitializationMode()

    def exit_init(self) -> None:
        self.fmu.exitInitializationMode()

    def do_step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


@dataclass
class Component:
    name: str
    model: str
    inst: AdapterInstance | FmpyInstance
    outputs: list[Var] = field(default_factory=list)
    inputs: list[tuple[Var, str, str]] = field(default_factory=list)  # input, source component, output

    def read(self) -> np.ndarray:
        return np.array(self.inst.get_reals([v.vr for v in self.outputs]))


@dataclass
class Result:
    columns: list[str]
    rows: np.ndarray  # one row per communication point: every output, after doStep
    findings: list[str]  # what the extra reads saw that they should not have


def run(network: Network, backend: type, n_steps: int, reread: bool) -> Result:
    """Initialise and run `n_steps` Jacobi steps of `network.step` from t = 0."""
    comps = {
        name: Component(name, model, backend(model, name, network)) for name, model in network.models.items()
    }
    for c in comps.values():
        c.outputs = [v for v in c.inst.variables if v.causality == "output" and v.type == "Real"]
    for src, src_var, dst, dst_var in network.connections:
        var = next(v for v in comps[dst].inst.variables if v.name == dst_var)
        comps[dst].inputs.append((var, src, src_var))
    index = {c.name: {v.name: i for i, v in enumerate(c.outputs)} for c in comps.values()}
    findings: list[str] = []
    try:
        for c in comps.values():
            c.inst.setup_experiment(0.0)
            by_name = {v.name: v for v in c.inst.variables}
            for name, value in network.parameters.get(c.name, []):
                c.inst.set_value(by_name[name], value)
            c.inst.enter_init()
        published = {c.name: c.read() for c in comps.values()}
        for _ in range(3):  # F_init <- F_hold and the controllers' inputs settle
            for c in comps.values():
                _set_inputs(c, published, index)
            published = {c.name: c.read() for c in comps.values()}
        for c in comps.values():
            c.inst.exit_init()
        published = {c.name: c.read() for c in comps.values()}
        rows = [np.concatenate(list(published.values()))]
        for k in range(n_steps):
            t, h = k * network.step, network.step
            new = {}
            for c in comps.values():
                before = c.read() if reread else None
                _set_inputs(c, published, index)
                if reread:
                    after_set, again = c.read(), c.read()
                c.inst.do_step(t, h)
                new[c.name] = c.read()
                if reread:
                    findings += _check(c, t, before, after_set, again, new[c.name], c.read())
            published = new
            rows.append(np.concatenate(list(published.values())))
    finally:
        for c in comps.values():
            c.inst.free()
    columns = [f"{c.name}.{v.name}" for c in comps.values() for v in c.outputs]
    return Result(columns, np.array(rows), findings)


def _set_inputs(c: Component, published: dict[str, np.ndarray], index: dict[str, dict[str, int]]) -> None:
    if c.inputs:
        values = [float(published[s][index[s][o]]) for _, s, o in c.inputs]
        c.inst.set_reals([v.vr for v, _, _ in c.inputs], values)


def _check(c: Component, t: float, before, after_set, again, after_step, reread_after_step) -> list[str]:
    out = []
    before, after_set, again, after_step, reread_after_step = (
        x.tolist() for x in (before, after_set, again, after_step, reread_after_step)
    )
    for i, v in enumerate(c.outputs):
        where = f"{c.name}.{v.name} at t={t:.6g}"
        if after_set[i] != again[i] or after_step[i] != reread_after_step[i]:
            out.append(f"{where}: a second read differs")
        if not v.depends_on and after_set[i] != before[i]:
            out.append(f"{where}: no direct dependency, yet {before[i]!r} -> {after_set[i]!r} on a set")
        if v.depends_on and c.model in SAMPLED_LAWS and after_set[i] != after_step[i]:
            out.append(f"{where}: feed-through read {after_set[i]!r}, doStep then output {after_step[i]!r}")
    return out
