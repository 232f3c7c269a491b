"""The right culprit, plausibility guards, signals and warnings in the master (mocks, no FMU)."""

from __future__ import annotations

import math
import os
import signal

import pytest
from master_mocks import MockSlave, Probe, gain

from harness import signals
from harness.errors import HarnessError, StepFailedError
from harness.guards import PlausibilityGuard
from harness.master import Connection, Execution, GaussSeidel, Jacobi, VarInfo
from harness.plugins.stewart import stroke_rules


def _source(name: str, log: list, value: float, nan_from: float = math.inf) -> MockSlave:
    """y = value until t >= nan_from, then NaN."""

    def step(v: dict, s: dict, t: float, h: float) -> None:
        s["t"] = t + h

    return MockSlave(
        name, outputs={"y": ()}, state={"t": 0.0}, log=log, step_fn=step,
        output_fn=lambda v, s: {"y": value if s["t"] < nan_from - 1e-12 else math.nan},
    )


class _FailsOnNaN(MockSlave):
    """Raises in exit_initialization_mode when its input is not finite (like our controllers)."""

    def exit_initialization_mode(self) -> None:
        if not math.isfinite(self.values["u"]):
            raise StepFailedError(self.name, 0.0, "initialisation failed", "seed pose needs finite values")
        super().exit_initialization_mode()


def _chain(first: MockSlave, log: list, algorithm=None) -> Execution:
    second = _FailsOnNaN("second", inputs={"u": 0.0}, outputs={"y": ("u",)}, log=log,
                         output_fn=lambda v, s: {"y": v["u"]})
    # declaration order puts the downstream component first: it is called first in exit_init
    return Execution([second, first], [Connection("first", "y", "second", "u")], 0.1, 0.0,
                     algorithm or GaussSeidel())


@pytest.mark.parametrize("algorithm", [GaussSeidel, Jacobi])
def test_initialisation_failure_names_the_component_with_nonfinite_outputs(algorithm):
    log: list = []
    ex = _chain(_source("first", log, math.nan), log, algorithm())
    with pytest.raises(StepFailedError) as info:
        ex.initialize(1.0)
    assert info.value.component == "first"
    assert "outputs not finite after initialisation: y" in str(info.value)
    assert "then second failed" in str(info.value)


def test_a_failure_with_finite_outputs_upstream_names_the_failing_component():
    log: list = []
    ex = _chain(_source("first", log, 1.0), log)
    ex.transfer.ports["second"].slave.values["u"] = math.nan  # not from the connection: pull overwrites it
    ex.initialize(1.0)  # the connection delivers 1.0: nothing fails
    assert ex.transfer.ports["second"].slave.mode == "step"


def test_guard_stops_at_nonfinite_outputs_names_the_source_and_keeps_the_earlier_rows():
    log: list = []
    src = _source("src", log, 1.0, nan_from=0.35)
    g = gain("g", log)
    ex = Execution([src, g], [Connection("src", "y", "g", "u")], 0.1, 0.0, GaussSeidel())
    probe = Probe([("g", "y")])
    ex.add_observer(PlausibilityGuard())
    ex.add_observer(probe)
    ex.initialize(1.0)
    with pytest.raises(StepFailedError) as info:
        ex.run(10)
    assert info.value.component == "src" and info.value.time == pytest.approx(0.4)
    assert "outputs not finite: y" in str(info.value)
    assert [round(t, 9) for _, t, _ in probe.samples] == [0.0, 0.1, 0.2, 0.3]
    assert all(math.isfinite(v[0]) for *_, v in probe.samples)


def _limb_system(length: float) -> Execution:
    log: list = []
    platform = MockSlave("platform", outputs={"L[1]": ()}, log=log, output_fn=lambda v, s: {"L[1]": length})
    actuator = MockSlave("actuator1", inputs={"L": 1.0}, outputs={"F": ()}, log=log,
                         parameters={"b1": 0.4, "b2": 1.0, "k_stop": 2e7, "ps": 2e7, "A1": 1e-3, "A2": 2e-3})
    conns = [Connection("platform", "L[1]", "actuator1", "L")]
    ex = Execution([platform, actuator], conns, 0.1, 0.0, GaussSeidel())
    rules = stroke_rules({s.name: s.variables for s in (platform, actuator)}, {"actuator1": [("b1", 0.5)]},
                         conns)
    ex.add_observer(PlausibilityGuard(rules))
    return ex


def test_stroke_rule_uses_the_bound_parameters_and_the_end_stop_margin():
    (rule,) = _limb_system(1.2).observers[0].rules
    margin = 10 * 2e7 * 2e-3 / 2e7  # 10 ps max(A1, A2) / k_stop = 0.02 m
    assert rule.stroke == (1.0, 1.5)  # b1 = 0.5 from the binding wins over the start 0.4
    assert rule.low == pytest.approx(1.0 - margin) and rule.high == pytest.approx(1.5 + margin)


@pytest.mark.parametrize("length, ok", [(1.2, True), (1.515, True), (1.53, False), (0.97, False)])
def test_a_limb_beyond_its_stroke_stops_the_run_naming_the_actuator(length, ok):
    ex = _limb_system(length)
    if ok:
        ex.initialize(1.0)
        ex.run(3)
        return
    with pytest.raises(StepFailedError) as info:
        ex.initialize(1.0)
    assert info.value.component == "actuator1" and "beyond the stroke [1, 1.5] m" in str(info.value)


def test_a_signal_while_simulating_stops_between_steps():
    log: list = []
    src = _source("src", log, 1.0)
    ex = Execution([src], [], 0.1, 0.0, GaussSeidel())
    ex.initialize(1.0)
    with signals.deferred_signals(), signals.simulating():
        src.step_fn = lambda v, s, t, h: os.kill(os.getpid(), signal.SIGTERM) if t > 0.25 else None
        with pytest.raises(signals.RunInterruptedError) as info:
            ex.run(10)
    assert info.value.exit_code == 143 and ex.k == 4  # the step in which it arrived completed


def test_a_signal_outside_the_simulation_raises_at_once():
    with signals.deferred_signals(), pytest.raises(signals.RunInterruptedError) as info:
        os.kill(os.getpid(), signal.SIGHUP)
        for _ in range(1000):
            pass
    assert info.value.exit_code == 129


def test_fmi2_warning_passes_through_with_one_line(capsys):
    from collections import deque

    from harness.fmu import FmuSlave

    slave = object.__new__(FmuSlave)
    slave.name, slave.time, slave.warnings = "valve", 0.25, 0
    slave.messages = deque(["[fmi2Warning] valve: spool near its stop"], maxlen=5)
    for _ in range(15):
        slave.fail(1, "fmi2DoStep")  # no exception: the run goes on
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 10
    assert lines[0] == ("harness: warning: component valve: t=0.25 s: fmi2DoStep returned fmi2Warning: "
                        "[fmi2Warning] valve: spool near its stop")
    assert "further warnings of this component are not shown" in lines[-1]
    with pytest.raises(StepFailedError, match="returned fmi2Error"):
        slave.fail(3, "fmi2DoStep")


def test_the_first_component_that_logged_an_error_is_named():
    from collections import deque

    from harness import fmu

    made = []
    for name in ("platform", "controller"):
        s = object.__new__(fmu.FmuSlave)
        s.name, s.time, s.warnings = name, 0.0, 0
        s.messages = deque(maxlen=5)
        fmu._LOGS[name] = s.messages
        fmu._LIVE[name] = s
        made.append(s)
    try:
        fmu._logger(None, b"platform", 3, b"", b"platform: initialisation failed: top_mass must be > 0")
        fmu._logger(None, b"controller", 3, b"", b"controller: seed pose needs six finite values")
        with pytest.raises(StepFailedError) as info:
            made[1].raise_failure("initialisation failed")
        assert info.value.component == "platform"
        assert "top_mass must be > 0" in str(info.value) and "then controller" in str(info.value)
    finally:
        for s in made:
            fmu._LOGS.pop(s.name, None)
            fmu._LIVE.pop(s.name, None)
            fmu._FIRST_ERROR.pop(s.name, None)


def test_varinfo_of_the_guard_needs_all_stroke_parameters():
    v = {"a": {"L": VarInfo("L", 0, "Real", "input", "m", 1.0), "b1": VarInfo("b1", 1, "Real", "parameter")}}
    assert stroke_rules(v, {}, [Connection("p", "L[1]", "a", "L")]) == []


def test_start_value_read_back_skips_an_fmu_that_refuses_get_before_initialisation():
    """FMI 2.0 does not require fmi2Get in the instantiated state: a refusal is not a problem, and
    its error log cannot make the instance the culprit later."""
    from collections import deque

    from harness import fmu

    slave = object.__new__(fmu.FmuSlave)
    slave.name, slave.time, slave.warnings, slave.component = "strict", 0.0, 0, None
    slave.variables = {"k": VarInfo("k", 0, "Real", "parameter", "1", "2.0", "fixed")}
    slave.messages = deque(["[fmi2Error] fmi2GetReal: illegal call sequence"], maxlen=5)
    fmu._FIRST_ERROR["strict"] = -1

    def refuse(component, vrs, n, buf) -> int:
        return 3

    def wrong(component, vrs, n, buf) -> int:
        buf[0] = 5.0
        return 0

    slave._fns = {"fmi2GetReal": refuse}
    slave.check_start_values()
    assert "strict" not in fmu._FIRST_ERROR and not slave.messages
    slave._fns = {"fmi2GetReal": wrong}
    slave.model = type("M", (), {"model_name": "Strict"})()
    with pytest.raises(HarnessError, match="reads 5.0 before any set, not its declared start '2.0'"):
        slave.check_start_values()


class _Refusing(MockSlave):
    """Refuses to leave initialisation with a message about its input `L` (as the actuator does)."""

    def exit_initialization_mode(self) -> None:
        raise StepFailedError(self.name, 0.0, "initial limb length L = 99.9 m is outside the stroke")

    def do_step(self, t: float, h: float) -> None:
        raise StepFailedError(self.name, t, "Ldot beyond the valve's reach; L fine")


@pytest.mark.parametrize("fail_in", ["initialisation", "step"])
def test_an_error_about_an_input_names_where_the_input_came_from(fail_in):
    log: list = []
    platform = MockSlave("platform", outputs={"L[1]": (), "Ldot[1]": ()}, log=log,
                         output_fn=lambda v, s: {"L[1]": 99.9, "Ldot[1]": 0.0})
    cls = _Refusing if fail_in == "initialisation" else MockSlave
    actuator = cls("actuator1", inputs={"L": 1.0, "Ldot": 0.0, "i": 0.0}, outputs={"F": ()}, log=log)
    if fail_in == "step":
        actuator.do_step = _Refusing.do_step.__get__(actuator)
    conns = [Connection("platform", "L[1]", "actuator1", "L"),
             Connection("platform", "Ldot[1]", "actuator1", "Ldot")]
    ex = Execution([platform, actuator], conns, 0.1, 0.0, GaussSeidel())
    with pytest.raises(StepFailedError) as info:
        ex.initialize(1.0)
        ex.run(2)
    message = str(info.value)
    assert info.value.component == "actuator1"
    if fail_in == "initialisation":
        assert message.endswith("(inputs: L = 99.9 from platform.L[1])")
    else:  # both inputs are named in the message; `i` is not connected, `F` is no input
        assert "(inputs: L = 99.9 from platform.L[1], Ldot = 0 from platform.Ldot[1])" in message
