"""The one FMI plumbing layer shared by every FMU of the project (pythonfmu 0.7).

A concrete FMU subclasses `TableSlave`, declares its `VARIABLES` table and implements two hooks:

* `setup()`: read parameters (and inputs) from `self.values`, build the model and its state,
  write the initial outputs. Called in initialization mode whenever outputs are read after a
  value changed, and once more on leaving initialization mode. It must be idempotent.
* `step(t, h)`: advance the model from `t` to `t + h` with the inputs in `self.values` and write
  the outputs back.

Both may raise `ModelError`. How the host sees it (FMI 2.0 status codes, through our export
library, fmus/export/): a set-up failure (a bad parameter, an impossible start pose) is raised
from the call that detected it -- fmi2ExitInitializationMode, or a get in initialization mode --
and that call returns fmi2Error with the message logged; a `ModelError` inside `step` refuses the
step and keeps the state (fmi2Discard: the instance is still usable, e.g. with another step
size or other inputs); any other exception is a bug and returns fmi2Error with its location.

Call order seen from the host: instantiate -> set parameters/inputs -> enterInitializationMode
-> (set/get)* -> exitInitializationMode -> (set inputs, doStep, get outputs)* -> terminate.

The saved FMU state (fmi2GetFMUstate) is a deep copy of every attribute of the instance except the
plumbing listed in `_PLUMBING`, so a subclass's internal state is covered without registration.
"""

from __future__ import annotations

import copy
import math
import operator
import pickle
from collections.abc import Callable, Sequence
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.variables import Boolean, Integer, Real, String

from fmus.common.errors import ModelError
from fmus.common.variables import UNIT_BASE, Variable, check_table, xml_real

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
_PLUMBING = frozenset(
    {"vars", "log_queue", "_in_init", "resources", "instance_name", "guid", "_has_feedthrough", "_names",
     "_real_vrs", "_parameter_vrs", "_feedthrough_vrs", "_real_outputs", "_gather_inputs", "_vec_getters",
     "_vec_names"}
)


def gatherer(names: Sequence[str]) -> Callable[[dict[str, Any]], tuple[Any, ...]]:
    """`values -> tuple(values[n] for n in names)` in one C call (operator.itemgetter, which returns
    a bare value instead of a 1-tuple for one name and cannot take none)."""
    names = tuple(names)
    if len(names) > 1:
        return operator.itemgetter(*names)
    if len(names) == 1:
        return lambda values, name=names[0]: (values[name],)
    return lambda values: ()


def floats(values: Sequence[float] | np.ndarray) -> list[float]:
    """`[float(x) for x in values]`, in one C call for a float64 array (`tolist`)."""
    if isinstance(values, np.ndarray) and values.dtype == np.float64:
        return values.tolist()
    return [float(x) for x in values]


class TableSlave(Fmi2Slave):
    """Base class: registers `VARIABLES` and writes a complete FMI 2.0 modelDescription."""

    VARIABLES: ClassVar[Sequence[Variable]] = ()
    author = "Stewart co-simulation project"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        check_table(self.VARIABLES)
        self.values: dict[str, Any] = {v.name: v.start for v in self.VARIABLES}
        self._in_init = False
        self._dirty = True
        self._real_inputs = [v.name for v in self.VARIABLES if v.causality == "input" and v.type == "Real"]
        self._has_feedthrough = type(self).feedthrough is not TableSlave.feedthrough
        self._names = [v.name for v in self.VARIABLES]  # value reference -> name
        self._real_vrs = frozenset(i for i, v in enumerate(self.VARIABLES) if v.type == "Real")
        self._parameter_vrs = frozenset(i for i, v in enumerate(self.VARIABLES) if v.causality == "parameter")
        self._feedthrough_vrs = frozenset(i for i, v in enumerate(self.VARIABLES) if v.depends_on)
        self._real_outputs = [v.name for v in self.VARIABLES if v.causality == "output" and v.type == "Real"]
        self._stale = False
        self._gather_inputs = gatherer(self._real_inputs)
        self._vec_getters: dict[tuple[str, int], Callable[[dict[str, Any]], tuple[Any, ...]]] = {}
        self._vec_names: dict[tuple[str, int], tuple[str, ...]] = {}
        for var in self.VARIABLES:
            self.register_variable(self._fmi_variable(var), nested=False)

    # ----------------------------------------------------------------- hooks for subclasses
    def setup(self) -> None:  # pragma: no cover - overridden
        """Build the model from the parameters in `self.values` and write the initial outputs."""

    def step(self, t: float, h: float) -> None:  # pragma: no cover - overridden
        """Advance from t to t + h and write the outputs."""
        raise NotImplementedError

    def feedthrough(self) -> None:
        """Recompute the outputs that depend directly on inputs (their `depends_on`) from the current
        inputs and state, without advancing anything. Called lazily: when such an output is read
        after Real inputs were set outside initialisation, so a host that sets new inputs and reads it
        sees them (FMI 2.0 direct feed-through) and a master that sets, steps, gets pays nothing.
        Default: nothing (an FMU without feed-through outputs)."""

    # ----------------------------------------------------------------- helpers for subclasses
    def vec(self, name: str, n: int) -> np.ndarray:
        """The values of `name[1]`..`name[n]` as a float array."""
        gather = self._vec_getters.get((name, n))
        if gather is None:
            gather = self._vec_getters[(name, n)] = gatherer([f"{name}[{i + 1}]" for i in range(n)])
        return np.array(gather(self.values), dtype=float)

    def set_vec(self, name: str, values: Sequence[float]) -> None:
        """Write `name[1]`..`name[len(values)]` (as Python floats)."""
        key = (name, len(values))
        names = self._vec_names.get(key)
        if names is None:
            names = self._vec_names[key] = tuple(f"{name}[{i + 1}]" for i in range(key[1]))
        self.values.update(zip(names, floats(values), strict=False))

    def fail(self, message: str) -> None:
        """Log an error message for the host (status fmi2Error)."""
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)

    def warn(self, message: str) -> None:
        """Log a warning for the host (status fmi2Warning), prefixed with the instance name."""
        self.log(f"{self.instance_name}: {message}", Fmi2Status.warning)

    def request_setup(self) -> None:
        """Mark the set-up as pending: `setup()` runs again before the next output read in
        initialisation mode or the next step (e.g. after setup_experiment changed the start time)."""
        self._dirty = True

    # ----------------------------------------------------------------- FMI life cycle
    def enter_initialization_mode(self) -> None:
        self._in_init = True

    def exit_initialization_mode(self) -> None:
        self._in_init = False
        self._set_up()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._dirty:
            self._set_up()  # a pending set-up that fails raises: fmi2Error
        try:
            # one sum tells whether all inputs are finite (a NaN or an infinity makes it non-finite;
            # finite values can only overflow it): the per-name check runs only to name the culprit
            if not math.isfinite(sum(self._gather_inputs(self.values))):
                self._check_inputs()
            self.step(current_time, step_size)
        except ModelError as err:  # refused, state kept: fmi2Discard
            self.fail(f"t={current_time:.9g} s: {err}")
            return False
        self._stale = False  # the step wrote every output from the inputs it was given
        return True

    def _set_up(self) -> None:
        """Set up if a parameter or (in initialisation) an input changed. A ModelError leaves NaN
        outputs (never plausible numbers) and is raised as 'initialisation failed: ...' to the
        calling FMI function, which returns fmi2Error; the set-up stays pending."""
        if not self._dirty:
            return
        try:
            self.setup()
        except ModelError as err:
            for name in self._real_outputs:
                self.values[name] = math.nan
            raise ModelError(f"initialisation failed: {err}") from None
        self._dirty = False

    def _check_inputs(self) -> None:
        """Raise ModelError naming the first Real input that is not finite."""
        for name in self._real_inputs:
            if not math.isfinite(self.values[name]):
                raise ModelError(f"input {name} is not finite ({self.values[name]})")

    # ----------------------------------------------------------------- value access
    # Fast paths for Reals (the hot calls of every communication step): one dict access per value
    # instead of pythonfmu's per-variable getter/setter closures; same semantics as those closures.
    def get_real(self, vrs: list[int]) -> list[float]:
        if not self._real_vrs.issuperset(vrs):
            return super().get_real(vrs)  # raises TypeError naming the offending reference
        if self._in_init and self._dirty:
            self._set_up()
        elif self._stale and not self._feedthrough_vrs.isdisjoint(vrs):
            self._refresh_feedthrough()
        names, values = self._names, self.values
        return [float(values[names[vr]]) for vr in vrs]

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if not self._real_vrs.issuperset(vrs):
            super().set_real(vrs, values)
            return
        names, store = self._names, self.values
        for vr, value in zip(vrs, values, strict=True):
            store[names[vr]] = value
        if self._in_init or not self._parameter_vrs.isdisjoint(vrs):
            self._dirty = True
        elif self._has_feedthrough and not self._dirty:
            self._stale = True  # feed-through outputs are recomputed when they are read

    # Prepared accessors for the export library (fmus/export/fmi2_python.c): a host passes the same
    # value references at every step, so the bridge asks once per distinct array for a closure and
    # then calls it alone. Same semantics as `get_real`/`set_real` above; None (references that are
    # not all Reals) makes the bridge call those, which raise as they always did.
    def real_reader(self, vrs: tuple[int, ...]) -> Callable[[], Sequence[float]] | None:
        """A prepared `get_real(vrs)`: returns the values (the bridge converts each to a double)."""
        if not self._real_vrs.issuperset(vrs):
            return None
        names = [self._names[vr] for vr in vrs]
        gather = operator.itemgetter(*names) if len(names) > 1 else (lambda d, n=names[0]: (d[n],))
        feedthrough = not self._feedthrough_vrs.isdisjoint(vrs)

        def read() -> Sequence[float]:
            if self._in_init and self._dirty:
                self._set_up()
            elif feedthrough and self._stale:
                self._refresh_feedthrough()
            return gather(self.values)

        return read

    def real_writer(self, vrs: tuple[int, ...]) -> Callable[[list[float]], None] | None:
        """A prepared `set_real(vrs, values)` (the bridge passes exactly len(vrs) values)."""
        if not self._real_vrs.issuperset(vrs):
            return None
        names = [self._names[vr] for vr in vrs]
        parameters = not self._parameter_vrs.isdisjoint(vrs)

        def write(values: list[float]) -> None:
            self.values.update(zip(names, values, strict=False))  # the bridge passes exactly len(vrs) values
            if self._in_init or parameters:
                self._dirty = True
            elif self._has_feedthrough and not self._dirty:
                self._stale = True

        return write

    def _refresh_feedthrough(self) -> None:
        """Recompute the feed-through outputs; a ModelError leaves them NaN and is raised to the
        get that asked (fmi2Error), and by every later get until the inputs are valid."""
        try:
            self.feedthrough()
        except ModelError as err:
            for vr in self._feedthrough_vrs:
                self.values[self._names[vr]] = math.nan
            raise ModelError(f"feed-through outputs at the new inputs: {err}") from None
        self._stale = False

    def _fmi_variable(self, var: Variable):
        causality = Fmi2Causality[var.causality]
        initial = {"parameter": Fmi2Initial.exact, "input": None, "output": Fmi2Initial.calculated}.get(
            var.causality, Fmi2Initial.calculated
        )
        name = var.name
        values = self.values

        feedthrough = bool(var.depends_on)

        def getter() -> Any:
            if self._in_init and self._dirty:
                self._set_up()
            elif feedthrough and self._stale:
                self._refresh_feedthrough()
            return values[name]

        def setter(value: Any) -> None:
            values[name] = value
            if self._in_init or var.causality == "parameter":
                self._dirty = True
            elif var.causality == "input" and self._has_feedthrough and not self._dirty:
                self._stale = True

        return _TYPES[var.type](
            name,
            causality=causality,
            variability=Fmi2Variability[var.fmi_variability],
            initial=initial,
            description=var.description,
            getter=getter,
            setter=setter,
        )

    # ----------------------------------------------------------------- FMU state
    def _get_fmu_state(self) -> dict[str, Any]:
        return copy.deepcopy({k: v for k, v in self.__dict__.items() if k not in _PLUMBING})

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        restored = copy.deepcopy(state)
        values = restored.pop("values")
        for key, value in restored.items():
            setattr(self, key, value)
        self.values.clear()  # in place: the registered getters and setters hold this dict
        self.values.update(values)

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return pickle.dumps(state)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return pickle.loads(state)

    # ----------------------------------------------------------------- modelDescription
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        options = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}
        options.update(model_options or {})
        root = super().to_xml(options)
        self._write_exact_starts(root)
        self._add_units(root)
        self._write_model_structure(root)
        return root

    def _write_exact_starts(self, root: Element) -> None:
        """pythonfmu writes Real start values with 16 digits, 1 ulp off for some doubles: rewrite them
        so that they parse back to the value the FMU starts with."""
        for var, element in zip(self.VARIABLES, root.find("ModelVariables"), strict=True):
            real = element.find("Real")
            if real is not None and "start" in real.attrib:
                real.set("start", xml_real(self.values[var.name]))

    def _add_units(self, root: Element) -> None:
        used = sorted({v.unit for v in self.VARIABLES if v.type == "Real"})
        unit_defs = Element("UnitDefinitions")
        for unit in used:
            unit_el = SubElement(unit_defs, "Unit", name=unit)
            exponents = UNIT_BASE[unit]
            if exponents or unit == "1":
                SubElement(unit_el, "BaseUnit", {k: str(e) for k, e in exponents.items()})
        root.insert(1, unit_defs)  # after CoSimulation, before LogCategories (schema order)
        for var, element in zip(self.VARIABLES, root.find("ModelVariables"), strict=True):
            if var.type == "Real":
                element.find("Real").set("unit", var.unit)

    def _write_model_structure(self, root: Element) -> None:
        index = {v.name: i + 1 for i, v in enumerate(self.VARIABLES)}
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        outputs = [v for v in self.VARIABLES if v.causality == "output"]
        if outputs:
            out_el = SubElement(structure, "Outputs")
            for v in outputs:
                deps = " ".join(str(index[d]) for d in v.depends_on)
                SubElement(out_el, "Unknown", index=str(index[v.name]), dependencies=deps)
            init_el = SubElement(structure, "InitialUnknowns")
            for v in outputs:
                SubElement(init_el, "Unknown", index=str(index[v.name]))
