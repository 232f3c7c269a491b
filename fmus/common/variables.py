"""Declarative FMU variable tables (no FMI imports).

Each FMU declares one tuple of `Variable`s. That table is the single source of the FMU's
registered variables, their start values, units and descriptions, the modelDescription's
ModelStructure (through `depends_on`) and the variable table in the FMU's README.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

CAUSALITIES = ("parameter", "input", "output", "local")

#: Units used across the FMUs, as FMI 2.0 BaseUnit exponents (kg, m, s, A, K, mol, cd, rad).
UNIT_BASE: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "m2": {"m": 2},
    "m3": {"m": 3},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "s": {"s": 1},
    "Hz": {"s": -1},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N/m2": {"kg": 1, "m": -1, "s": -2},
    "N.s/rad": {"kg": 1, "m": 1, "s": -1, "rad": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "m3/s": {"m": 3, "s": -1},
    "m3/(s.Pa)": {"kg": -1, "m": 4, "s": 1},
    "m3/(s.Pa0.5)": {},  # not expressible with integer exponents: declared without BaseUnit
    "m2/(s.Pa0.5)": {},
    "A": {"A": 1},
    "A/m": {"A": 1, "m": -1},
    "A.s/m": {"A": 1, "m": -1, "s": 1},
    "A/rad": {"A": 1, "rad": -1},
    "A.s/rad": {"A": 1, "s": 1, "rad": -1},
    "m/A": {"m": 1, "A": -1},
    "m/N": {"kg": -1, "s": 2},
    "1/m": {"m": -1},
    "1/s": {"s": -1},
}


@dataclass(frozen=True)
class Variable:
    """One FMU variable.

    `unit` is an SI unit symbol from `UNIT_BASE` ("1" dimensionless); "" for Integer, Boolean and
    String variables. `depends_on` (outputs only) lists the inputs this output depends on directly,
    within the same communication point (feed-through); an output that is a function of the state
    alone lists none. `initial_depends_on` lists the inputs the output's value at initialisation
    depends on directly, where those differ (an input read at initialisation only, a term that
    cannot act then); None: the same as `depends_on`. They are the ModelStructure's <Outputs> and
    <InitialUnknowns> dependencies.
    """

    name: str
    causality: str
    start: float | int | bool | str
    unit: str
    description: str
    variability: str | None = None
    depends_on: tuple[str, ...] = field(default=())
    initial_depends_on: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.causality not in CAUSALITIES:
            raise ValueError(f"variable {self.name}: causality {self.causality!r} not in {CAUSALITIES}")
        if self.type == "Real" and self.unit not in UNIT_BASE:
            raise ValueError(f"variable {self.name}: unknown unit {self.unit!r} (add it to UNIT_BASE)")
        if (self.depends_on or self.initial_depends_on) and self.causality != "output":
            raise ValueError(f"variable {self.name}: only outputs have direct dependencies")

    @property
    def initial_dependencies(self) -> tuple[str, ...]:
        """The inputs the value at initialisation depends on directly."""
        return self.depends_on if self.initial_depends_on is None else self.initial_depends_on

    @property
    def type(self) -> str:
        """FMI type name inferred from the start value."""
        if isinstance(self.start, bool):
            return "Boolean"
        if isinstance(self.start, int):
            return "Integer"
        if isinstance(self.start, str):
            return "String"
        return "Real"

    @property
    def fmi_variability(self) -> str:
        if self.variability is not None:
            return self.variability
        if self.causality == "parameter":
            return "fixed"
        return "continuous" if self.type == "Real" else "discrete"


def vector(
    name: str,
    n: int,
    causality: str,
    start: float | Sequence[float],
    unit: str,
    description: str,
    depends_on: Iterable[str] = (),
    variability: str | None = None,
) -> tuple[Variable, ...]:
    """Variables `name[1]`..`name[n]`; `{i}` in the description is replaced by the index."""
    starts = list(start) if isinstance(start, Sequence) else [start] * n
    if len(starts) != n:
        raise ValueError(f"vector {name}: {len(starts)} start values for {n} elements")
    deps = tuple(depends_on)
    return tuple(
        Variable(
            f"{name}[{i + 1}]",
            causality,
            starts[i],
            unit,
            description.replace("{i}", str(i + 1)),
            variability,
            tuple(d.replace("{i}", str(i + 1)) for d in deps),
        )
        for i in range(n)
    )


def names(name: str, n: int) -> tuple[str, ...]:
    """The element names `name[1]`..`name[n]` of a vector variable."""
    return tuple(f"{name}[{i + 1}]" for i in range(n))


def check_table(variables: Sequence[Variable]) -> None:
    """Raise ValueError on duplicate names or dependencies on unknown inputs."""
    seen: set[str] = set()
    inputs = {v.name for v in variables if v.causality == "input"}
    for v in variables:
        if v.name in seen:
            raise ValueError(f"duplicate variable {v.name}")
        seen.add(v.name)
        unknown = (set(v.depends_on) | set(v.initial_dependencies)) - inputs
        if unknown:
            raise ValueError(f"output {v.name} depends on unknown inputs {sorted(unknown)}")


def xml_real(value: float) -> str:
    """A Real as XML text (modelDescription start values, SSV values, SSD times) that parses back to
    the same double: the shortest round-trip form (`repr`), checked. Non-finite values are refused
    (xs:double spells them INF/NaN and no start value or parameter of ours may be one)."""
    x = float(value)
    text = repr(x)
    if not math.isfinite(x) or float(text) != x:
        raise ValueError(f"cannot write {value!r} as an exact finite XML Real")
    return text


def _fmt(value: float | int | bool | str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def markdown_table(variables: Sequence[Variable]) -> str:
    """The README table of an FMU's variables."""
    rows = ["| name | causality | type | unit | start | description |", "|---|---|---|---|---|---|"]
    for v in variables:
        start = "" if v.causality == "output" else _fmt(v.start)
        rows.append(
            f"| `{v.name}` | {v.causality} | {v.type} | {v.unit or '-'} | {start} | {v.description} |"
        )
    return "\n".join(rows) + "\n"
