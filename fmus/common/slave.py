"""The one FMI plumbing layer shared by every FMU of the project (pythonfmu 0.7).

A concrete FMU subclasses `TableSlave`, declares its `VARIABLES` table and implements two hooks:

* `setup()`: read parameters (and inputs) from `self.values`, build the model and its state,
  write the initial outputs. Called in initialization mode whenever outputs are read after a
  value changed, and once more on leaving initialization mode. It must be idempotent.
* `step(t, h)`: advance the model from `t` to `t + h` with the inputs in `self.values` and write
  the outputs back.

`self.values` (a `ValueTable`) reads and writes every variable by name; its Reals live in one
float64 array, `self.reals`, indexed by value reference, which the export library reads and writes
in place. Hot paths take groups from it with index arrays made once per FMU class (`real_index`,
`real_slots`) instead of one name look-up per value.

Both may raise `ModelError`. How the host sees it (FMI 2.0 status codes, through our export
library, fmus/export/): a set-up failure (a bad parameter, an impossible start pose) is raised
from the call that detected it -- fmi2ExitInitializationMode, or a get in initialization mode --
and that call returns fmi2Error with the message logged; a `ModelError` inside `step` refuses the
step and keeps the state (fmi2Discard: the instance is still usable, e.g. with another step
size or other inputs); any other exception is a bug and returns fmi2Error with its location.

Call order seen from the host: instantiate -> set parameters/inputs -> enterInitializationMode
-> (set/get)* -> exitInitializationMode -> (set inputs, doStep, get outputs)* -> terminate.

The saved FMU state (fmi2GetFMUstate) is a dict of named entries: a copy of the array of Reals,
the other variables' values, the set-up flags and the model's own state, the attributes a subclass
names in `STATE` (dotted paths; arrays copied). Everything else a subclass holds (parameters, laws,
steppers, caches) is derived from the parameters by `setup()`: a state whose parameters differ from
the instance's (a state read back into a new instance) is restored by running `setup()` on them first,
then writing every entry. Serialized (`fmus.common.state_format`) it is data only.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterator, MutableMapping, Sequence
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.variables import Boolean, Integer, Real, String

from fmus.common import state_format
from fmus.common.errors import ModelError
from fmus.common.time_rule import TIME_TOLERANCE
from fmus.common.variables import UNIT_BASE, Variable, check_table, xml_real

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}
#: the set-up flags of every TableSlave, saved with the state: (entry name, attribute)
_FLAGS = (("flags.in_init", "_in_init"), ("flags.dirty", "_dirty"), ("flags.stale", "_stale"))
#: the entries the export library adds to a state (machine state, the FMU's time): kept, not applied here
_BRIDGE_ENTRIES = {"fmi2.state": int, "fmi2.time": float}
_ABSENT = object()
_VALUE_TYPES = {"Integer": int, "Boolean": bool, "String": str}


class ValueTable(MutableMapping):
    """The values of an FMU's variables by name. The Reals live in one float64 array, `reals`, at
    their value reference (the variable's index in `VARIABLES`), so the export library reads and
    writes them in place (no Python object per value) and adapters take groups as array slices; the
    other types in a dict. Reading a Real by name gives a Python float. The array is made once and
    never replaced (the bridge holds its buffer); a deep copy is a plain dict (the FMU state)."""

    __slots__ = ("_reals", "_slot", "_other", "_names")

    def __init__(self, variables: Sequence[Variable]) -> None:
        self._names = [v.name for v in variables]
        self._slot = {v.name: vr for vr, v in enumerate(variables) if v.type == "Real"}
        self._reals = np.zeros(len(variables))
        self._other: dict[str, Any] = {}
        for v in variables:
            if v.type == "Real":
                self._reals[self._slot[v.name]] = v.start
            else:
                self._other[v.name] = v.start

    @property
    def reals(self) -> np.ndarray:
        """The Real values, indexed by value reference (entries of other types unused, 0)."""
        return self._reals

    def slot(self, name: str) -> int:
        """The index of the Real `name` in `reals` (KeyError for a name that is not a Real)."""
        return self._slot[name]

    def __getitem__(self, name: str) -> Any:
        slot = self._slot.get(name)
        if slot is None:
            return self._other[name]
        return self._reals.item(slot)

    def __setitem__(self, name: str, value: Any) -> None:
        slot = self._slot.get(name)
        if slot is not None:
            self._reals[slot] = value
        else:
            if name not in self._other:
                self._names.append(name)
            self._other[name] = value

    def __delitem__(self, name: str) -> None:
        raise TypeError("the variables of an FMU are fixed: none can be deleted")

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._slot or name in self._other

    def __repr__(self) -> str:
        return f"ValueTable({dict(self.items())!r})"

    def __deepcopy__(self, memo: dict[int, Any]) -> dict[str, Any]:
        return copy.deepcopy(dict(self.items()), memo)


def real_slots(variables: Sequence[Variable], names: Sequence[str]) -> slice | np.ndarray:
    """Where the Reals `names` of the table `variables` sit in `ValueTable.reals`, in that order: a
    slice when they are consecutive (cheaper to read and write), else an index array."""
    slots = real_index(variables, names).tolist()
    if slots and slots == list(range(slots[0], slots[0] + len(slots))):
        return slice(slots[0], slots[0] + len(slots))
    return np.array(slots, dtype=np.intp)


def real_index(variables: Sequence[Variable], names: Sequence[str]) -> np.ndarray:
    """The slots of the Reals `names` in `ValueTable.reals` as an index array: `reals[index]` is a
    new array of their values (never a view of the table)."""
    index = {v.name: vr for vr, v in enumerate(variables) if v.type == "Real"}
    return np.array([index[n] for n in names], dtype=np.intp)


class TableSlave(Fmi2Slave):
    """Base class: registers `VARIABLES` and writes a complete FMI 2.0 modelDescription."""

    VARIABLES: ClassVar[Sequence[Variable]] = ()
    #: the model's own state: dotted attribute paths saved with the FMU state (see the module doc)
    STATE: ClassVar[tuple[str, ...]] = ()
    #: the serialized state format this class writes and reads (fmus.common.state_format); the export
    #: library serializes only the states of classes that declare one
    FMU_STATE_FORMAT: ClassVar[int] = state_format.FORMAT_VERSION
    #: the tolerance of the project's time rule: the export library checks fmi2DoStep's communication
    #: point against the FMU's own time with it
    time_tolerance: ClassVar[float] = TIME_TOLERANCE
    author = "Stewart co-simulation project"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        check_table(self.VARIABLES)
        self.values = ValueTable(self.VARIABLES)
        self.reals = self.values.reals  # the Real values by value reference (never replaced)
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
        self._input_slots = real_slots(self.VARIABLES, self._real_inputs)
        self._vec_slots: dict[tuple[str, int], slice | np.ndarray] = {}
        self._other_names = [v.name for v in self.VARIABLES if v.type != "Real"]
        self._state_entries: frozenset[str] | None = None  # the names of a state's entries (made once)
        self._other_types = {v.name: _VALUE_TYPES[v.type] for v in self.VARIABLES if v.type != "Real"}
        self._value_entries = [(f"values.{name}", kind) for name, kind in self._other_types.items()]
        self._parameter_slots = np.array(
            [vr for vr, v in enumerate(self.VARIABLES) if v.causality == "parameter" and v.type == "Real"],
            dtype=np.intp)
        self._other_parameters = [  # (name, state entry)
            (v.name, f"values.{v.name}") for v in self.VARIABLES
            if v.causality == "parameter" and v.type != "Real"]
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
    def _slots(self, name: str, n: int) -> slice | np.ndarray:
        key = (name, n)
        slots = self._vec_slots.get(key)
        if slots is None:
            slots = self._vec_slots[key] = real_slots(self.VARIABLES, [f"{name}[{i + 1}]" for i in range(n)])
        return slots

    def vec(self, name: str, n: int) -> np.ndarray:
        """The values of the Reals `name[1]`..`name[n]` as a new float array."""
        return np.array(self.reals[self._slots(name, n)])

    def set_vec(self, name: str, values: Sequence[float]) -> None:
        """Write the Reals `name[1]`..`name[len(values)]`."""
        self.reals[self._slots(name, len(values))] = values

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
            if not math.isfinite(sum(self.reals[self._input_slots].tolist())):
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
    # Fast paths for Reals (the hot calls of every communication step): the values straight from and
    # into the array of Reals instead of pythonfmu's per-variable getter/setter closures; same
    # semantics as those closures.
    def get_real(self, vrs: list[int]) -> list[float]:
        if not self._real_vrs.issuperset(vrs):
            return super().get_real(vrs)  # raises TypeError naming the offending reference
        if self._in_init and self._dirty:
            self._set_up()
        elif self._stale and not self._feedthrough_vrs.isdisjoint(vrs):
            self._refresh_feedthrough()
        return self.reals[list(vrs)].tolist()

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if not self._real_vrs.issuperset(vrs):
            super().set_real(vrs, values)
            return
        if len(vrs) != len(values):
            raise ValueError(f"{len(values)} values for {len(vrs)} value references")
        self.reals[list(vrs)] = values
        self._wrote(not self._parameter_vrs.isdisjoint(vrs))

    def _wrote(self, parameters: bool) -> None:
        """After Reals were set: a parameter (or anything in initialisation) asks for a new set-up;
        an input outside it makes the feed-through outputs stale (recomputed when they are read)."""
        if self._in_init or parameters:
            self._dirty = True
        elif self._has_feedthrough and not self._dirty:
            self._stale = True

    # Prepared accessors for the export library (fmus/export/fmi2_python.c): a host passes the same
    # value references at every step, so the bridge asks once per distinct array for an accessor and
    # then uses it alone: `(hook, reals)`, the array of Reals (`ValueTable.reals`, indexed by value
    # reference) that the bridge reads or writes in place, and the hook it calls before reading or
    # after writing. Same semantics as `get_real`/`set_real` above; None (references that are not all
    # Reals) makes the bridge call those, which raise as they always did.
    def real_reader(self, vrs: tuple[int, ...]) -> tuple[Callable[[], None], np.ndarray] | None:
        """A prepared `get_real(vrs)`: the hook brings the outputs up to date (a pending set-up in
        initialisation, stale feed-through outputs), then the bridge reads `reals[vr]`."""
        if not self._real_vrs.issuperset(vrs):
            return None
        feedthrough = not self._feedthrough_vrs.isdisjoint(vrs)

        def before_read() -> None:
            if self._in_init and self._dirty:
                self._set_up()
            elif feedthrough and self._stale:
                self._refresh_feedthrough()

        return before_read, self.reals

    def real_writer(self, vrs: tuple[int, ...]) -> tuple[Callable[[], None], np.ndarray] | None:
        """A prepared `set_real(vrs, values)`: the bridge writes `reals[vr]`, then calls the hook."""
        if not self._real_vrs.issuperset(vrs):
            return None
        parameters = not self._parameter_vrs.isdisjoint(vrs)
        return (lambda: self._wrote(parameters)), self.reals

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
        """The named state: copies of the Reals, the other values, the flags and the `STATE` entries."""
        state: dict[str, Any] = {"reals": self.reals.copy()}
        other = self.values
        for name in self._other_names:
            state[f"values.{name}"] = other[name]
        for entry, attribute in _FLAGS:
            state[entry] = getattr(self, attribute)
        for path in self.STATE:
            value = _lookup(self, path)
            if value is not _ABSENT:
                state[f"model.{path}"] = value.copy() if isinstance(value, np.ndarray) else value
        return state

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """Make `state` the instance's (see the module doc); a state that does not fit this FMU raises
        ValueError and changes nothing."""
        self._check_state_layout(state)
        rebuilt = False
        if not state["flags.dirty"] and (self._dirty or not self._same_parameters(state)):
            backup = self._get_fmu_state()
            messages = len(self.log_queue)
            try:
                self._write_values(state)
                self.setup()  # the derived objects of the state's parameters; every entry is written below
            except Exception:
                self._write_state(backup)
                raise
            finally:
                del self.log_queue[messages:]
            rebuilt = True
        try:
            self._check_model_entries(state, set_up=not state["flags.dirty"])
        except ValueError:
            if rebuilt:
                self._write_state(backup)
            raise
        self._write_state(state)

    def _fmu_state_to_bytes(self, state: dict[str, Any], guid: str | None = None) -> bytes:
        """The serialized state (fmus.common.state_format) for the FMU `guid` (default: this instance's)."""
        return state_format.encode(str(self.guid) if guid is None else guid, state)

    def _fmu_state_from_bytes(self, data: bytes, guid: str | None = None) -> dict[str, Any]:
        """The state in `data`, parsed as data only and checked against this instance's variables."""
        state = state_format.decode(data, str(self.guid) if guid is None else guid)
        self._check_state_layout(state)
        self._check_model_entries(state, set_up=False)
        return state

    def _same_parameters(self, state: dict[str, Any]) -> bool:
        slots = self._parameter_slots  # compared bit for bit (a NaN parameter equals itself)
        values = self.values
        return self.reals[slots].tobytes() == state["reals"][slots].tobytes() and all(
            values[name] == state[entry] for name, entry in self._other_parameters)

    def _check_state_layout(self, state: Any) -> None:
        """Every entry of this class present with its type (the Reals: float64 of this FMU's size), and
        no other: ValueError naming the first that is not."""
        if not isinstance(state, dict):
            raise ValueError(f"an FMU state is a dict of named entries, not {type(state).__name__}")
        reals = state.get("reals")
        fits = isinstance(reals, np.ndarray) and reals.dtype == np.float64 and reals.shape == self.reals.shape
        if not fits:
            got = f"{reals.dtype} {reals.shape}" if isinstance(reals, np.ndarray) else type(reals).__name__
            raise ValueError(f"FMU state entry reals: not {self.reals.shape[0]} float64 values (got {got})")
        for entry, kind in self._value_entries:
            if not _is_kind(state.get(entry, _ABSENT), kind):
                raise ValueError(f"FMU state entry {entry}: not a {kind.__name__}")
        for entry, _ in _FLAGS:
            if not _is_kind(state.get(entry), bool):
                raise ValueError(f"FMU state entry {entry}: missing or not a bool")
        for entry, kind in _BRIDGE_ENTRIES.items():
            if entry in state and type(state[entry]) is not kind:
                raise ValueError(f"FMU state entry {entry}: not a {kind.__name__}")
        known = self._state_entries
        if known is None:
            known = self._state_entries = frozenset(
                {"reals", *(f"values.{name}" for name in self._other_names), *dict(_FLAGS), *_BRIDGE_ENTRIES,
                 *(f"model.{path}" for path in self.STATE)})
        extra = [k for k in state if k not in known]
        if extra:
            raise ValueError(f"FMU state entry {extra[0]}: not an entry of {type(self).__name__}")

    def _check_model_entries(self, state: dict[str, Any], set_up: bool) -> None:
        """Each `STATE` entry of `state` of the kind (dtype, shape) the instance holds there; all of them
        present when the instance is `set_up`."""
        for path in self.STATE:
            saved = state.get(f"model.{path}", _ABSENT)
            current = _lookup(self, path)
            if saved is _ABSENT:
                if set_up and current is not _ABSENT:
                    raise ValueError(f"FMU state entry model.{path}: missing")
                continue
            if current is _ABSENT or current is None or saved is None:
                continue  # not set up here or there: nothing to compare with
            misfit = state_format.kind_of(saved) != state_format.kind_of(current)
            if not misfit and isinstance(current, np.ndarray):
                misfit = saved.dtype != current.dtype or saved.shape != current.shape
            if not misfit and isinstance(current, tuple):
                misfit = len(saved) != len(current)
            if misfit:
                raise ValueError(f"FMU state entry model.{path}: does not fit this FMU's {path}")

    def _write_values(self, state: dict[str, Any]) -> None:
        self.reals[:] = state["reals"]  # in place: the bridge and the getters hold this array
        for name in self._other_names:
            self.values[name] = state[f"values.{name}"]

    def _write_state(self, state: dict[str, Any]) -> None:
        self._write_values(state)
        for entry, attribute in _FLAGS:
            setattr(self, attribute, state[entry])
        for path in self.STATE:
            value = state.get(f"model.{path}", _ABSENT)
            owner_path, _, attribute = path.rpartition(".")
            owner = _lookup(self, owner_path) if owner_path else self  # a few short paths: cheap
            if value is _ABSENT or owner is _ABSENT or owner is None:
                continue
            setattr(owner, attribute, value.copy() if isinstance(value, np.ndarray) else value)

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


def _lookup(obj: Any, path: str) -> Any:
    """The attribute at the dotted `path` of `obj`, or _ABSENT when an object on the way is None."""
    for name in path.split("."):
        if obj is None:
            return _ABSENT
        obj = getattr(obj, name)
    return obj


def _is_kind(value: Any, kind: type) -> bool:
    """`value` is an int (not a bool), a bool or a str as `kind` says; numpy scalars count as theirs."""
    if type(value) is kind:
        return True
    if kind is bool:
        return isinstance(value, bool | np.bool_)
    if kind is int:
        return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
    return isinstance(value, kind)
