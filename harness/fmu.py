"""A `Slave` over fmpy's FMU2Slave: cached value references, preallocated ctypes arrays, checked calls.

fmpy loads the binary and instantiates it (`FMU2Slave`, public API). Every later FMI call goes
through our own ctypes function objects taken from the library fmpy loaded (`_Binding`: no per-call
allocation, no fmpy wrapper, no private fmpy attribute), and its status is checked: fmi2Warning is
reported as one `harness: warning:` line on stderr (at most `MAX_WARNINGS` per component) and the
run goes on, as in fmpy; anything worse raises
`StepFailedError` naming the component, the time and the FMU's last log messages (captured with a
logger callback, dispatched by instance name). Our FMUs report a refused `do_step` as fmi2Discard
and a failure a call detected as fmi2Error (fmus/export/README.md).

The culprit: the error log messages of all instances are numbered in the order they arrive. When a
call fails, the component named is the one that logged the first error of the run, if that is not
the failing one (a platform whose bad parameter leaves NaN outputs is named, not the controller
that then fails on them); the failing call is mentioned after it.
"""

from __future__ import annotations

import ctypes
import itertools
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.errors import HarnessError, StepFailedError, one_line, say
from harness.extract_cache import known_valid, remember_valid
from harness.master import VarInfo
from harness.ssp import parse_xml

_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]

_C = ctypes.c_void_p
_VALUES = {
    "Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int, "String": ctypes.c_char_p
}
#: FMI 2.0 prototypes (fmi2FunctionTypes.h) of the functions called after fmi2Instantiate.
_PROTOTYPES: dict[str, tuple[object, tuple[object, ...]]] = {
    **{
        f"fmi2{op}{kind}": (
            ctypes.c_int, (_C, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t, ctypes.POINTER(ct))
        )
        for kind, ct in _VALUES.items()
        for op in ("Get", "Set")
    },
    "fmi2SetupExperiment": (ctypes.c_int, (_C, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_int,
                                           ctypes.c_double)),
    "fmi2EnterInitializationMode": (ctypes.c_int, (_C,)),
    "fmi2ExitInitializationMode": (ctypes.c_int, (_C,)),
    "fmi2DoStep": (ctypes.c_int, (_C, ctypes.c_double, ctypes.c_double, ctypes.c_int)),
    "fmi2Terminate": (ctypes.c_int, (_C,)),
    "fmi2FreeInstance": (None, (_C,)),
    "fmi2GetFMUstate": (ctypes.c_int, (_C, ctypes.POINTER(_C))),
    "fmi2SetFMUstate": (ctypes.c_int, (_C, _C)),
    "fmi2FreeFMUstate": (ctypes.c_int, (_C, ctypes.POINTER(_C))),
}


class _Binding:
    """Our own ctypes function objects of one FMU binary, with the FMI 2.0 prototypes.

    Public fmpy API only: `FMU2Slave.dll` is the `ctypes.CDLL` fmpy loaded the binary with (a public
    attribute; `freeLibrary` unloads it). `dll[name]` makes a new function object for the symbol
    each time, so fmpy's own objects (its private `_functions`, which this module used before) are
    neither used nor reconfigured. `raw(name)` is an object without `argtypes` for the per-step value
    calls, which pass ready ctypes arguments: ctypes then converts nothing."""

    def __init__(self, dll: ctypes.CDLL) -> None:
        self._dll = dll
        self._typed: dict[str, object] = {}

    def __getitem__(self, name: str):
        fn = self._typed.get(name)
        if fn is None:
            restype, argtypes = _PROTOTYPES[name]
            fn = self._dll[name]
            fn.restype, fn.argtypes = restype, argtypes
            self._typed[name] = fn
        return fn

    def raw(self, name: str):
        fn = self._dll[name]
        fn.restype = ctypes.c_int
        return fn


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
        content = md_path.read_bytes()
    except OSError as err:
        raise HarnessError(f"cannot read modelDescription.xml: {err.strerror}", label) from None
    validated = known_valid(content)  # fmpy's validation (schema and checks) passed for these bytes
    try:
        md = read_model_description(str(md_path), validate=not validated)
    except Exception as err:  # fmpy raises plain Exceptions with the schema message
        raise HarnessError(f"invalid modelDescription.xml: {str(err).splitlines()[0]}", label) from None
    if not validated:
        remember_valid(content)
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
#: Sequence number of the first error-level log message of each live instance (see the docstring).
_FIRST_ERROR: dict[str, int] = {}
_SEQUENCE = itertools.count()
_LIVE: dict[str, FmuSlave] = {}
MAX_WARNINGS = 10
_LOG_TEXT = 400  # characters kept of one log message


def _logger(env: object, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    try:
        name = instance.decode("utf-8", "replace") if instance else ""
        text = one_line(" ".join(message.decode("utf-8", "replace").split()) if message else "", _LOG_TEXT)
        sink = _LOGS.get(name)
        if sink is not None:
            sink.append(f"[{status_label(status)}] {text}" if status else text)
            if status >= 3:
                _FIRST_ERROR.setdefault(name, next(_SEQUENCE))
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
    """Preallocated value references and values of one type; `values` is a numpy view of the buffer.

    `read` and `write` are closures over the ready ctypes arguments (fmi2Component, the value
    references, their count, the buffer): a call does no attribute lookup and converts nothing.
    `values` may be given: a C-contiguous array of the block's length and dtype (float64 for Real,
    int32 otherwise), for example a view into the master's joint buffer of published outputs; the
    FMU then reads into and writes from that memory directly."""

    __slots__ = ("values", "read", "write", "_vrs", "_buf", "_n")

    def __init__(
        self, slave: FmuSlave, kind: str, vrs: Sequence[int], values: np.ndarray | None = None
    ) -> None:
        n = len(vrs)
        ctype = ctypes.c_double if kind == "Real" else ctypes.c_int
        self._vrs = (ctypes.c_uint * n)(*vrs)
        if values is None:
            self._buf = (ctype * n)()
            self.values = np.ctypeslib.as_array(self._buf)
        else:
            dtype = np.dtype(ctype)
            if values.dtype != dtype or values.shape != (n,) or not values.flags.c_contiguous:
                raise ValueError(f"a {kind} block of {n} values needs a C-contiguous {dtype} array of {n}")
            self.values = values
            self._buf = (ctype * n).from_buffer(values) if n else (ctype * 0)()
        self._n = ctypes.c_size_t(n)
        args = (ctypes.c_void_p(slave.component), self._vrs, self._n, self._buf)
        self.read = _checked(slave.binding.raw(f"fmi2Get{kind}"), args, slave, f"fmi2Get{kind}")
        self.write = _checked(slave.binding.raw(f"fmi2Set{kind}"), args, slave, f"fmi2Set{kind}")


def _checked(fn, args: tuple, slave: FmuSlave, function: str):
    """fn(*args) as a closure that passes a non-OK status to `slave.fail(status, function)`."""
    component, vrs, n, buf = args

    def call() -> None:
        status = fn(component, vrs, n, buf)
        if status:
            slave.fail(status, function)

    return call


class FmuSlave:
    """One instance of an extracted FMU under fmpy's FMU2Slave (FMI 2.0 co-simulation).

    After fmi2Fatal no FMI function may be called on any instance (Python FMUs may share one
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
        self.warnings = 0
        self._freed = True
        self._saved = _C(None)  # the one FMU state slot of save_state / restore_state
        try:
            self.fmu = FMU2Slave(
                guid=model.guid,
                unzipDirectory=str(unzipdir),
                modelIdentifier=model.model_identifier,
                instanceName=name,
            )
        except Exception as err:  # noqa: BLE001 - fmpy raises plain Exceptions (missing or broken binary)
            raise HarnessError(f"cannot load the binary: {err}", f"component {name}") from None
        callbacks = _shared_callbacks()
        _LOGS[name] = self.messages
        _FIRST_ERROR.pop(name, None)
        self._callbacks = callbacks  # keep alive
        try:
            self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        except Exception as err:  # noqa: BLE001
            self.fmu.freeLibrary()
            raise StepFailedError(name, 0.0, f"fmi2Instantiate failed ({err})", self.log_text()) from None
        _LIVE[name] = self
        self.component = self.fmu.component
        self.binding = _Binding(self.fmu.dll)
        self._fns = self.binding
        self._do_step = self._fns["fmi2DoStep"]
        self._freed = False
        try:
            self.check_start_values()
        except BaseException:
            self.free()
            raise

    # ---------------------------------------------------------------- logging and errors
    def log_text(self) -> str:
        """The FMU's recent non-empty log messages on one line."""
        return " | ".join(m for m in self.messages if m)

    def fail(self, status: int, function: str) -> None:
        """A non-OK status of `function`: report a warning and go on; raise StepFailedError otherwise."""
        if status == 1:
            self._warn(function)
            return
        if status >= 4:
            FmuSlave.fatal_seen = True
        self.raise_failure(f"{function} returned {status_label(status)}")

    def raise_failure(self, detail: str) -> None:
        """Raise StepFailedError for this component, or for the one that logged the run's first error."""
        mine = _FIRST_ERROR.get(self.name, math.inf)
        first = min(
            ((seq, n) for n, seq in _FIRST_ERROR.items() if n in _LIVE and n != self.name), default=None
        )
        if first is not None and first[0] < mine:
            other = _LIVE[first[1]]
            raise StepFailedError(
                other.name, self.time, f"logged an error (then {self.name}: {detail})", other.log_text()
            )
        raise StepFailedError(self.name, self.time, detail, self.log_text())

    def _warn(self, function: str) -> None:
        self.warnings += 1
        if self.warnings > MAX_WARNINGS:
            return
        more = " (further warnings of this component are not shown)" if self.warnings == MAX_WARNINGS else ""
        line = (f"harness: warning: component {self.name}: t={self.time:.9g} s: {function} returned "
                f"{status_label(1)}")
        say(f"{line}: {self.log_text()}{more}" if self.messages else line + more)

    def check_start_values(self) -> None:
        """Read back every parameter and input with a declared start value: a value reference that
        names another variable (swapped or shifted references) shows as a different value.

        Done right after instantiation, before anything is set. FMI 2.0 does not require an FMU to
        answer fmi2Get in that state: an FMU that refuses (non-OK status) is not checked, and its
        refusal is forgotten (log and first-error mark), so it cannot be blamed for anything later."""
        for kind, ctype in (("Real", ctypes.c_double), ("Integer", ctypes.c_int), ("Boolean", ctypes.c_int)):
            chosen = [
                v for v in self.variables.values()
                if v.type == kind and v.start is not None and v.causality in ("parameter", "input")
            ]
            if not chosen:
                continue
            vrs = (ctypes.c_uint * len(chosen))(*(v.vr for v in chosen))
            buf = (ctype * len(chosen))()
            if self._fns[f"fmi2Get{kind}"](self.component, vrs, len(chosen), buf) != 0:
                self.messages.clear()
                _FIRST_ERROR.pop(self.name, None)
                return
            for v, got in zip(chosen, buf, strict=True):
                want = _start_number(v.start, kind)
                if want is None:
                    continue
                if not (got == want or (kind == "Real" and math.isclose(got, want, rel_tol=1e-12))):
                    raise HarnessError(
                        f"variable {v.name} (valueReference {v.vr}) reads {got!r} before any set, not its "
                        f"declared start {v.start!r}: the modelDescription does not match the binary",
                        f"FMU {self.model.model_name}",
                    )

    def _check(self, status: int, function: str) -> None:
        if status:
            self.fail(status, function)

    # ---------------------------------------------------------------- Slave protocol
    def block(self, type: str, names: Sequence[str], values: np.ndarray | None = None) -> _Block:
        return _Block(self, type, [self.variables[n].vr for n in names], values)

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
        # An FMU may accept initialisation with an OK status yet log an error (a pythonfmu 0.7 binary
        # cannot return fmi2Error): stop here, before any output is recorded.
        if self.name in _FIRST_ERROR:
            self.raise_failure("initialisation failed")

    def do_step(self, t: float, h: float) -> None:
        self.time = t
        status = self._do_step(self.component, t, h, 1)
        if status:
            self.fail(status, f"fmi2DoStep(t={t:.9g}, h={h:.9g})")

    def save_state(self) -> None:
        """fmi2GetFMUstate into this instance's one state slot (the slot is reused: overwritten)."""
        status = self._fns["fmi2GetFMUstate"](self.component, ctypes.byref(self._saved))
        self._check(status, "fmi2GetFMUstate")

    def restore_state(self) -> None:
        """fmi2SetFMUstate from the slot `save_state` filled (it stays valid: restore again at will)."""
        if not self._saved:
            raise HarnessError("no saved FMU state to restore", f"component {self.name}")
        self._check(self._fns["fmi2SetFMUstate"](self.component, self._saved), "fmi2SetFMUstate")

    def terminate(self) -> None:
        if self.component is not None and not self._freed and not FmuSlave.fatal_seen:
            self._check(self._fns["fmi2Terminate"](self.component), "fmi2Terminate")

    def free(self) -> None:
        if _LIVE.get(self.name) is self:
            del _LIVE[self.name]
        if self.component is not None and not self._freed and not FmuSlave.fatal_seen:
            self._freed = True
            if self._saved:
                self._fns["fmi2FreeFMUstate"](self.component, ctypes.byref(self._saved))
            self._fns["fmi2FreeInstance"](self.component)
            self.fmu.freeLibrary()


def _start_number(start: object, kind: str) -> float | int | None:
    """A declared start value as the number the FMU returns (None if it is not a number)."""
    try:
        if kind == "Real":
            return float(start)  # type: ignore[arg-type]
        if kind == "Boolean":
            return 1 if str(start).strip().lower() in ("true", "1") else 0
        return int(start)  # type: ignore[call-overload]
    except (TypeError, ValueError):
        return None
