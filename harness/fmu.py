"""A `Slave` over fmpy's FMU2Slave: cached value references, preallocated ctypes arrays, checked calls.

Every FMI call goes through the raw ctypes function (no per-call allocation, no fmpy wrapper
overhead) and its status is checked: anything but fmi2OK raises `StepFailedError` naming the
component, the time and the FMU's last log messages (captured with a logger callback). pythonfmu
reports a failed `do_step` as fmi2Discard and a Python exception as fmi2Fatal (CONVENTIONS.md).
"""

from __future__ import annotations

import ctypes
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.errors import HarnessError, StepFailedError
from harness.master import VarInfo
from harness.ssp import parse_xml

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


def status_label(status: int) -> str:
    return f"fmi2{_STATUS[status]}" if 0 <= status < len(_STATUS) else f"illegal status {status}"


@dataclass
class ModelInfo:
    """What the harness needs from a modelDescription.xml."""

    model_name: str
    guid: str
    model_identifier: str
    variables: dict[str, VarInfo]
    md: object  # fmpy ModelDescription


def read_model(unzipdir: Path, label: str) -> ModelInfo:
    """Read and validate the modelDescription.xml of an extracted FMU (hardened parse first)."""
    from fmpy import read_model_description

    md_path = unzipdir / "modelDescription.xml"
    if not md_path.is_file():
        raise HarnessError("the FMU has no modelDescription.xml", label)
    parse_xml(md_path, f"{label}/modelDescription.xml")  # refuses DOCTYPE/entities before fmpy parses it
    try:
        md = read_model_description(str(md_path), validate=True)
    except Exception as err:  # fmpy raises plain Exceptions with the schema message
        raise HarnessError(f"invalid modelDescription.xml: {str(err).splitlines()[0]}", label) from None
    if md.coSimulation is None:
        raise HarnessError("the FMU does not support co-simulation", label)
    if not md.fmiVersion.startswith("2."):
        raise HarnessError(f"FMI {md.fmiVersion} is not supported (FMI 2.0 only)", label)
    deps: dict[str, tuple[str, ...] | None] = {}
    for u in md.outputs:
        deps[u.variable.name] = (
            None
            if u.dependencies is None
            else tuple(d.name for d in u.dependencies if d.causality == "input")
        )
    variables = {}
    for v in md.modelVariables:
        unit = v.unit if v.unit is not None else getattr(v.declaredType, "unit", None)
        variables[v.name] = VarInfo(
            v.name,
            int(v.valueReference),
            v.type,
            v.causality,
            unit or None,
            v.start,
            v.variability,
            deps.get(v.name) if v.causality == "output" else (),
        )
    return ModelInfo(md.modelName, md.guid, md.coSimulation.modelIdentifier, variables, md)


#: Log messages by instance name. fmpy's native logger proxy (which formats the printf arguments)
#: keeps ONE Python target per process, so all instances share one callbacks struct and the
#: messages are dispatched by instance name (component names are unique in a system).
_LOGS: dict[str, deque[str]] = {}
_CALLBACKS: list = []


def _logger(env: object, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    try:
        name = instance.decode("utf-8", "replace") if instance else ""
        text = " ".join(message.decode("utf-8", "replace").split()) if message else ""
        sink = _LOGS.get(name)
        if sink is not None:
            sink.append(f"[{status_label(status)}] {text}" if status else text)
        else:  # an instance the harness does not own (plain fmpy in the same process): print as fmpy does
            print(f"[{status_label(status)}] {text}", flush=True)
    except Exception:  # pragma: no cover - never raise into C
        pass


def _shared_callbacks():
    """The process-wide fmi2CallbackFunctions with the dispatching logger (created once)."""
    if not _CALLBACKS:
        from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_logger)
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        try:
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(ctypes.byref(callbacks))
        except Exception:  # pragma: no cover - the proxy only formats printf arguments
            pass
        _CALLBACKS.append(callbacks)
    return _CALLBACKS[0]


class _Block:
    """Preallocated value references and values of one type; `values` is a numpy view of the buffer."""

    __slots__ = ("values", "_vrs", "_buf", "_n", "_get", "_set", "_slave", "_kind")

    def __init__(self, slave: FmuSlave, kind: str, vrs: Sequence[int]) -> None:
        n = len(vrs)
        ctype = ctypes.c_double if kind == "Real" else ctypes.c_int
        self._vrs = (ctypes.c_uint * n)(*vrs)
        self._buf = (ctype * n)()
        self._n = n
        self.values = np.ctypeslib.as_array(self._buf)
        fns = slave.fmu._functions
        self._get = fns[f"fmi2Get{kind}"]
        self._set = fns[f"fmi2Set{kind}"]
        self._slave = slave
        self._kind = kind

    def read(self) -> None:
        status = self._get(self._slave.component, self._vrs, self._n, self._buf)
        if status:
            self._slave.fail(status, f"fmi2Get{self._kind}")

    def write(self) -> None:
        status = self._set(self._slave.component, self._vrs, self._n, self._buf)
        if status:
            self._slave.fail(status, f"fmi2Set{self._kind}")


class FmuSlave:
    """One instance of an extracted FMU under fmpy's FMU2Slave (FMI 2.0 co-simulation).

    After fmi2Fatal no FMI function may be called on any instance (and pythonfmu FMUs share one
    interpreter), so once any instance returned fmi2Fatal, `terminate` and `free` do nothing.
    """

    fatal_seen = False  # process-wide, see the class docstring

    def __init__(self, name: str, unzipdir: Path, model: ModelInfo, log_size: int = 20) -> None:
        from fmpy.fmi2 import FMU2Slave

        self.name = name
        self.model = model
        self.variables = model.variables
        self.time = 0.0
        self.messages: deque[str] = deque(maxlen=log_size)
        self.component = None
        self.fmu = FMU2Slave(
            guid=model.guid,
            unzipDirectory=str(unzipdir),
            modelIdentifier=model.model_identifier,
            instanceName=name,
        )
        callbacks = _shared_callbacks()
        _LOGS[name] = self.messages
        self._callbacks = callbacks  # keep alive
        try:
            self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        except Exception as err:
            self.fmu.freeLibrary()
            raise StepFailedError(name, 0.0, f"fmi2Instantiate failed ({err})", self.log_text()) from None
        self.component = self.fmu.component
        self._fns = self.fmu._functions
        self._do_step = self._fns["fmi2DoStep"]
        self._freed = False

    # ---------------------------------------------------------------- logging and errors
    def log_text(self) -> str:
        """The FMU's recent non-empty log messages on one line."""
        return " | ".join(m for m in self.messages if m)

    def fail(self, status: int, function: str) -> None:
        """Raise StepFailedError for a non-OK status of `function`."""
        if status >= 4:
            FmuSlave.fatal_seen = True
        raise StepFailedError(
            self.name, self.time, f"{function} returned {status_label(status)}", self.log_text()
        )

    def _check(self, status: int, function: str) -> None:
        if status:
            self.fail(status, function)

    # ---------------------------------------------------------------- Slave protocol
    def block(self, type: str, names: Sequence[str]) -> _Block:
        return _Block(self, type, [self.variables[n].vr for n in names])

    def set_value(self, name: str, value: float | int | bool | str) -> None:
        """Set one variable (parameters, start values): slow path, checked."""
        info = self.variables[name]
        vr = (ctypes.c_uint * 1)(info.vr)
        if info.type == "Real":
            buf = (ctypes.c_double * 1)(float(value))
        elif info.type in ("Integer", "Enumeration"):
            buf = (ctypes.c_int * 1)(int(value))
        elif info.type == "Boolean":
            buf = (ctypes.c_int * 1)(1 if value else 0)
        else:
            buf = (ctypes.c_char_p * 1)(str(value).encode("utf-8"))
        kind = "Integer" if info.type == "Enumeration" else info.type
        self._check(self._fns[f"fmi2Set{kind}"](self.component, vr, 1, buf), f"fmi2Set{kind}({name})")

    def get_value(self, name: str) -> float | int | bool | str:
        """Read one variable (slow path, for `info` and tests)."""
        info = self.variables[name]
        vr = (ctypes.c_uint * 1)(info.vr)
        kind = "Integer" if info.type == "Enumeration" else info.type
        ctype = {
            "Real": ctypes.c_double,
            "Integer": ctypes.c_int,
            "Boolean": ctypes.c_int,
            "String": ctypes.c_char_p,
        }[kind]
        buf = (ctype * 1)()
        self._check(self._fns[f"fmi2Get{kind}"](self.component, vr, 1, buf), f"fmi2Get{kind}({name})")
        value = buf[0]
        if kind == "String":
            return value.decode("utf-8") if value else ""
        return bool(value) if kind == "Boolean" else value

    def setup_experiment(self, start: float, stop: float | None) -> None:
        self.time = start
        self._check(
            self._fns["fmi2SetupExperiment"](
                self.component, 0, 0.0, start, 0 if stop is None else 1, 0.0 if stop is None else stop
            ),
            "fmi2SetupExperiment",
        )

    def enter_initialization_mode(self) -> None:
        self._check(self._fns["fmi2EnterInitializationMode"](self.component), "fmi2EnterInitializationMode")

    def exit_initialization_mode(self) -> None:
        self._check(self._fns["fmi2ExitInitializationMode"](self.component), "fmi2ExitInitializationMode")
        # An FMU may accept initialisation with an OK status yet log an error (pythonfmu cannot return
        # fmi2Error; ours then fail their first step): stop here, before any output is recorded.
        if any(m.startswith(("[fmi2Error]", "[fmi2Fatal]")) for m in self.messages):
            raise StepFailedError(self.name, self.time, "initialisation failed", self.log_text())

    def do_step(self, t: float, h: float) -> None:
        self.time = t
        status = self._do_step(self.component, t, h, 1)
        if status:
            self.fail(status, f"fmi2DoStep(t={t:.9g}, h={h:.9g})")

    def terminate(self) -> None:
        if self.component is not None and not self._freed and not FmuSlave.fatal_seen:
            self._check(self._fns["fmi2Terminate"](self.component), "fmi2Terminate")

    def free(self) -> None:
        if self.component is not None and not self._freed and not FmuSlave.fatal_seen:
            self._freed = True
            self._fns["fmi2FreeInstance"](self.component)
            self.fmu.freeLibrary()
