"""The FMI interface is input too: every FMU answers out-of-order calls and bad arguments with the FMI
status FMI 2.0 gives them and a log line, never a crash; a saved state is data and never runs code.

`fmi2_hostile.c` (script mode) makes the calls from a C host started with an empty environment; each
FMU runs in its own process. The same checks through fmpy cover a Python host.
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from host_support import REAL_FMUS, BuiltFmu, hostile_state, real_fmu

EMPTY_ENV = {"PATH": "/usr/bin:/bin"}


@dataclass(frozen=True)
class Plan:
    """What a script needs from an FMU's modelDescription.xml."""

    step: float
    n_vars: int
    outputs: list[int]
    real_parameter: tuple[int, str, float]  # vr, name, start
    integer_parameter: tuple[int, str, int] | None


def plan_of(fmu: BuiltFmu) -> Plan:
    from fmpy import read_model_description

    md = read_model_description(str(fmu.fmu))
    experiment = md.defaultExperiment
    step = float(experiment.stepSize) if experiment and experiment.stepSize else 1e-3
    reals = [v for v in md.modelVariables if v.type == "Real" and v.causality == "parameter"]
    ints = [v for v in md.modelVariables if v.type == "Integer" and v.causality == "parameter"]
    outputs = [v.valueReference for v in md.modelVariables if v.type == "Real" and v.causality == "output"]
    # the HydraulicActuator case (p1_0, init_mode), else the first of each type
    real = next((v for v in reals if v.name == "p1_0"), reals[0])
    ints.sort(key=lambda v: v.name != "init_mode")
    integer = (ints[0].valueReference, ints[0].name, int(ints[0].start)) if ints else None
    first_real = (real.valueReference, real.name, float(real.start))
    return Plan(step, len(md.modelVariables), outputs, first_real, integer)


def script(exe: Path, fmu: BuiltFmu, *ops: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(exe), str(fmu.unzipped), fmu.identifier, fmu.guid, "script", *ops],
                          env=EMPTY_ENV, capture_output=True, text=True, timeout=300)


def answers(result: subprocess.CompletedProcess) -> list[str]:
    assert result.returncode == 0, f"exit {result.returncode}:\n{result.stderr[-3000:]}"
    return result.stdout.splitlines()


@pytest.fixture(scope="module", params=REAL_FMUS)
def fmu(request, tmp_path_factory) -> BuiltFmu:
    return real_fmu(request.param, tmp_path_factory)


# ------------------------------------------------------------------ the table
def test_calling_sequence_and_arguments_give_the_fmi_answer(hostile_exe: Path, fmu: BuiltFmu) -> None:
    """Each row of the table: the call, and the FMI 2.0 answer it must get (fmi2Error with a log line,
    or NULL from fmi2Instantiate); a call's log line names the function and the state or argument."""
    p = plan_of(fmu)
    h = repr(p.step)
    result = script(
        hostile_exe, fmu,
        "inst", "getR-null",
        "step:0:" + h, "setup:0", "enter", "step:0:" + h, "exit",
        "step:0:-1", "step:0:nan", "step:0:-inf", "step:5:" + h, "step:now:" + h,
        "terminate", "terminate", "step:now:" + h,
        "inst-null-guid", "inst-null-name",
    )
    lines = answers(result)
    assert lines == [
        "inst instance logged=0",
        "getR-null fmi2Error",
        f"step:0:{h} fmi2Error", "setup:0 fmi2OK", "enter fmi2OK", f"step:0:{h} fmi2Error", "exit fmi2OK",
        "step:0:-1 fmi2Error", "step:0:nan fmi2Error", "step:0:-inf fmi2Error", f"step:5:{h} fmi2Error",
        f"step:now:{h} fmi2OK",
        "terminate fmi2OK", "terminate fmi2Error", f"step:now:{h} fmi2Error",
        "inst-null-guid NULL logged=1", "inst-null-name NULL logged=1",
    ], result.stderr
    log = result.stderr
    for message in ("fmi2GetReal: the value reference array is NULL",
                    "fmi2DoStep: not allowed in state instantiated",
                    "fmi2DoStep: not allowed in state initializationMode",
                    "fmi2DoStep: communicationStepSize -1 is not a finite positive number",
                    "fmi2DoStep: communicationStepSize nan is not",
                    "fmi2DoStep: currentCommunicationPoint 5 is not this FMU's time 0",
                    "fmi2Terminate: not allowed in state terminated",
                    "fmi2DoStep: not allowed in state terminated",
                    "fmi2Instantiate: fmuGUID is NULL", "fmi2Instantiate: instanceName is NULL"):
        assert message in log, f"{message!r} not logged:\n{log}"


def test_fixed_parameters_cannot_be_set_after_initialisation(hostile_exe: Path, fmu: BuiltFmu) -> None:
    """A host re-applying start values after initialisation (its own value unchanged) gets fmi2Error
    naming the parameter, and the next step is the step of an instance nobody touched (no set-up
    re-run behind the host's back: before, HydraulicActuator's p1 jumped from 2.79 to 10.67 MPa)."""
    p = plan_of(fmu)
    vr, name, start = p.real_parameter
    h = repr(p.step)
    outs = "getR:" + ",".join(map(str, p.outputs))
    sets = [f"setR:{vr}={start!r}"]
    if p.integer_parameter:
        sets.append(f"setI:{p.integer_parameter[0]}={p.integer_parameter[2]}")
    ready = ("inst", "setup:0", "enter", "exit", f"step:now:{h}")
    lines = answers(result := script(hostile_exe, fmu, *ready, *sets, f"step:now:{h}", outs,
                                     *ready, f"step:now:{h}", outs))
    refused = [ln for ln in lines if ln.startswith(("setR", "setI"))]
    assert refused == [f"{s} fmi2Error" for s in sets], result.stderr
    refusal = (f"fmi2SetReal: {name} (causality parameter, variability fixed) cannot be set "
               "in state stepComplete")
    assert refusal in result.stderr
    if p.integer_parameter:
        assert f"fmi2SetInteger: {p.integer_parameter[1]} (causality parameter" in result.stderr
    touched, untouched = [ln for ln in lines if ln.startswith("getR:")]
    assert touched == untouched and touched.split()[1] == "fmi2OK"


def test_pointers_that_are_fine_stay_fine(hostile_exe: Path, fmu: BuiltFmu, tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.bin"
    garbage.write_bytes(np.random.default_rng(7).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    loops = 300 if fmu.name == "Setpoint" else 20
    lines = answers(result := script(
        hostile_exe, fmu, "inst-wrong-guid", "inst-null-uri", "inst-bogus-uri", "inst-me", "free-null",
        "inst", "getR:4000000", "getR:", "setup:0", "enter", "exit", f"deserialize:{garbage}", "free",
        f"inst-loop:{loops}"))
    assert lines == [
        "inst-wrong-guid NULL logged=1", "inst-null-uri NULL logged=1", "inst-bogus-uri NULL logged=1",
        "inst-me NULL logged=1", "free-null done",
        "inst instance logged=0", "getR:4000000 fmi2Error", "getR: fmi2OK", "setup:0 fmi2OK", "enter fmi2OK",
        "exit fmi2OK", f"deserialize:{garbage} fmi2Error", "free done", f"inst-loop:{loops} {loops}",
    ], result.stderr
    assert "value reference 4000000 (vr[0]) is no variable of this FMU" in result.stderr
    assert "not a serialized FMU state of this library" in result.stderr


# ------------------------------------------------------------------ a saved state is data
def test_hostile_state_file_runs_nothing_from_a_c_host(hostile_exe: Path, fmu: BuiltFmu,
                                                       tmp_path: Path) -> None:
    state, canary = hostile_state(tmp_path)
    lines = answers(result := script(hostile_exe, fmu, "inst", "setup:0", "enter", "exit",
                                     f"deserialize:{state}", "free"))
    assert f"deserialize:{state} fmi2Error" in lines
    refusal = "fmi2DeSerializeFMUstate: StateFormatError: not a serialized FMU state of this library"
    assert refusal in result.stderr
    assert not canary.exists()


def test_hostile_state_file_runs_nothing_from_fmpy(fmu: BuiltFmu, tmp_path: Path, capfd) -> None:
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    state, canary = hostile_state(tmp_path)
    slave = FMU2Slave(guid=fmu.guid, unzipDirectory=str(fmu.unzipped), modelIdentifier=fmu.identifier,
                      instanceName="fmpy_hostile")
    slave.instantiate()
    try:
        with pytest.raises(FMICallException):
            slave.deSerializeFMUstate(state.read_bytes())
        assert "not a serialized FMU state of this library" in capfd.readouterr().out
    finally:
        slave.freeInstance()
    assert not canary.exists()


# ------------------------------------------------------------------ round trip with moving inputs
def test_serialized_state_continues_a_run_bit_for_bit_in_a_new_instance(fmu: BuiltFmu) -> None:
    """The reference case's inputs (<Model>_in.csv) move at every step. A state taken mid-run,
    serialized, read back by a new instance and set there continues the run exactly as the first
    instance does, and the first instance restored to it repeats its own run exactly."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    from fmus.reference import results

    case = results.case(fmu.name)
    md = read_model_description(str(fmu.fmu))
    by_name = {v.name: v for v in md.modelVariables}
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    n = min(case.n_steps, 80)
    k = n // 2
    times = case.time

    def new(name: str) -> FMU2Slave:
        slave = FMU2Slave(guid=fmu.guid, unzipDirectory=str(fmu.unzipped), modelIdentifier=fmu.identifier,
                          instanceName=name)
        slave.instantiate()
        return slave

    def put(slave: FMU2Slave, values) -> None:
        for name, value in values.items():
            var = by_name[name]
            {"Real": slave.setReal, "Integer": slave.setInteger, "Boolean": slave.setBoolean}[var.type](
                [var.valueReference], [value])

    def run(slave: FMU2Slave, start: int) -> list[list[float]]:
        rows = [slave.getReal(outputs)]
        for j in range(start, n):
            slave.doStep(currentCommunicationPoint=float(times[j]), communicationStepSize=case.h)
            put(slave, case.inputs(float(times[j + 1])))
            rows.append(slave.getReal(outputs))
        return rows

    first, second = new("first"), new("second")
    try:
        first.setupExperiment(startTime=0.0)
        first.enterInitializationMode()
        put(first, case.parameters)
        put(first, case.inputs(0.0))
        first.exitInitializationMode()
        for j in range(k):
            first.doStep(currentCommunicationPoint=float(times[j]), communicationStepSize=case.h)
            put(first, case.inputs(float(times[j + 1])))
        state = first.getFMUstate()
        blob = first.serializeFMUstate(state)
        reference = run(first, k)
        restored = second.deSerializeFMUstate(blob)
        second.setFMUstate(restored)
        second.freeFMUstate(restored)
        continued = run(second, k)
        first.setFMUstate(state)
        first.freeFMUstate(state)
        repeated = run(first, k)
    finally:
        first.freeInstance()
        second.freeInstance()
    reference, continued, repeated = map(np.array, (reference, continued, repeated))
    assert np.ptp(reference, axis=0).max() > 0.0, "the outputs move over the continued run"
    assert np.array_equal(reference, continued, equal_nan=True)
    assert np.array_equal(reference, repeated, equal_nan=True)


# ------------------------------------------------------------------ the state table of docs/HOSTS.md
HOSTS_MD = Path(__file__).resolve().parents[2] / "docs" / "HOSTS.md"
STATES = ("instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated", "error")


def documented_states() -> dict[str, set[str]]:
    """function -> the states docs/HOSTS.md allows it in (its state-machine table)."""
    allowed: dict[str, set[str]] = {}
    for line in HOSTS_MD.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 1 + len(STATES) and cells[0].startswith("fmi2"):
            for function in cells[0].split(", "):
                marks = zip(STATES, cells[1:], strict=True)
                allowed[function] = {state for state, mark in marks if mark.startswith("x")}
    return allowed


def test_the_state_table_of_the_docs_is_what_the_fmu_does(hostile_exe: Path,
                                                          tmp_path_factory: pytest.TempPathFactory) -> None:
    """Each function of the table called in each state (HydraulicActuator: it has inputs for a
    refused step and a parameter that fails the set-up): refused with `not allowed in state` exactly
    where the table has no mark."""
    from fmpy import read_model_description

    fmu = real_fmu("HydraulicActuator", tmp_path_factory)
    vr = {v.name: v.valueReference for v in read_model_description(str(fmu.fmu)).modelVariables}
    h = "0.001"
    reach = {
        "instantiated": ["inst"],
        "initializationMode": ["inst", "setup:0", "enter"],
        "stepComplete": ["inst", "setup:0", "enter", "exit"],
        "stepFailed": ["inst", "setup:0", "enter", "exit", f"setR:{vr['L']}=nan", f"step:0:{h}"],
        "terminated": ["inst", "setup:0", "enter", "exit", "terminate"],
        "error": ["inst", f"setR:{vr['A1']}=0", "setup:0", "enter", "exit"],
    }
    calls = {"fmi2SetupExperiment": "setup:0", "fmi2EnterInitializationMode": "enter",
             "fmi2ExitInitializationMode": "exit", "fmi2DoStep": f"step:now:{h}",
             "fmi2Terminate": "terminate", "fmi2GetReal": f"getR:{vr['A1']}",
             "fmi2SetReal": f"setR:{vr['i']}=0", "fmi2GetFMUstate": "getstate"}
    table = documented_states()
    assert set(calls) <= set(table), sorted(table)
    ops, expected = [], []
    for state, prefix in reach.items():
        for function, op in calls.items():
            ops += [*prefix, op]
            if state not in table[function]:
                expected.append(f"{function}: not allowed in state {state}")
    result = script(hostile_exe, fmu, *ops)
    assert result.returncode == 0, result.stderr[-3000:]
    refused = sorted(m.group(0) for m in re.finditer(r"fmi2\w+: not allowed in state \w+", result.stderr))
    assert refused == sorted(expected)
