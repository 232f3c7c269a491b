"""Checking a SPEC against the archives' model descriptions (without running) and planning the variants."""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harness.coupling import DEFAULT_COUPLING
from harness.errors import HarnessError
from harness.master import DEFAULT_FEEDTHROUGH, VarInfo
from harness.sweep.runner import ArchiveRef, VariantTask, archive_bytes, digest_of
from harness.sweep.spec import EXPERIMENT_KEYS, MASTER_OPTIONS, SweepSpec, Value, canonical, variant_key


@dataclass
class ArchiveInfo:
    """An archive read on the client: its reference for the tasks, bytes, defaults and variables."""

    ref: ArchiveRef
    data: bytes
    start: float
    stop: float | None
    step: float | None
    variables: dict[str, dict[str, VarInfo]]  # component -> FMU variables


@dataclass(frozen=True)
class PlannedVariant:
    """One variant ready to submit: its key, scenario, labels, values (coerced) and task."""

    key: str
    scenario: str
    labels: dict[str, str]
    values: dict[str, Value]
    task: VariantTask

    def row(self) -> dict[str, Any]:
        return {"key": self.key, "scenario": self.scenario, **self.labels, **self.values,
                "stop_time": self.task.stop_time, "step": self.task.step,
                **{k: getattr(self.task, k) for k in MASTER_OPTIONS}}


def scenario_name(path: Path) -> str:
    name = path.name
    return name[:-4] if name.lower().endswith(".ssp") else name


def inspect_archive(path: Path, stop_time: float | None = None, step: float | None = None) -> ArchiveInfo:
    """Read and check an archive (every check of `harness validate`); one-line HarnessError on problems."""
    from harness.errors import ProblemsError
    from harness.run import RunOptions, prepare

    path = Path(path)
    if not path.exists():
        raise HarnessError("no such archive", str(path))
    data = archive_bytes(path)
    with tempfile.TemporaryDirectory(prefix="harness_sweep_check_") as tmp:
        prep = prepare(path, Path(tmp), RunOptions(stop_time=stop_time, step=step, progress=False))
        if prep.problems:
            raise ProblemsError(prep.problems)
        variables = {c.name: prep.loaded.models[c.source].variables
                     for c in prep.scenario.components.values()}
    ref = ArchiveRef(scenario_name(path), str(path.resolve()), digest_of(data))
    return ArchiveInfo(ref, data, prep.start, prep.scenario.stop_time, prep.scenario.step_size, variables)


def _variable(info: ArchiveInfo, name: str, where: str) -> VarInfo:
    comp, _, var = name.partition(".")
    comps = info.variables
    if comp not in comps:
        raise HarnessError(f"unknown component {comp!r} in {name!r} (components: {', '.join(comps)})",
                           where, info.ref.scenario)
    v = comps[comp].get(var)
    if v is None:
        raise HarnessError(f"unknown parameter {name!r}: component {comp} has no variable {var!r}",
                           where, info.ref.scenario)
    if v.causality not in ("parameter", "input") or v.variability == "constant":
        raise HarnessError(f"{name} is {v.causality}/{v.variability}, not a settable parameter",
                           where, info.ref.scenario)
    return v


def coerce_value(value: Any, v: VarInfo, name: str, where: str) -> Value:
    """A SPEC value as the FMU variable's type; a value of another type is an error (no guessing)."""
    kind = v.type
    ok: Value | None = None
    if kind == "Real" and isinstance(value, int | float) and not isinstance(value, bool) and not (
            isinstance(value, float) and math.isnan(value)):
        ok = float(value)
    elif kind in ("Integer", "Enumeration") and isinstance(value, int) and not isinstance(value, bool):
        ok = int(value)
    elif kind == "Boolean" and isinstance(value, bool) or kind == "String" and isinstance(value, str):
        ok = value
    if ok is None:
        raise HarnessError(f"{name} is {'an' if kind[0] in 'IE' else 'a'} {kind}, got {value!r} "
                           f"({type(value).__name__})", where)
    return ok


def parse_set(text: str, info: ArchiveInfo) -> tuple[str, Value]:
    """A `--set component.parameter=value` applied to every variant (value typed by the FMU variable)."""
    if "=" not in text:
        raise HarnessError("expected component.parameter=value", "--set", text)
    name, raw = (s.strip() for s in text.split("=", 1))
    v = _variable(info, name, "--set")
    try:
        if v.type == "Real":
            value: Any = float(raw)
        elif v.type in ("Integer", "Enumeration"):
            value = int(raw)
        elif v.type == "Boolean":
            if raw.lower() not in ("true", "false", "1", "0"):
                raise ValueError
            value = raw.lower() in ("true", "1")
        else:
            value = raw
    except ValueError:
        raise HarnessError(f"{raw!r} is not a valid {v.type} value for {name}", "--set", text) from None
    return name, value


def _experiment(values: dict[str, Value], key: str, default: float | None, where: str) -> float:
    raw = values.get(key, default)
    if raw is None:
        raise HarnessError(f"no {key}: the archive has none, give {key} in the SPEC", where)
    if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw) or raw <= 0:
        raise HarnessError(f"{key} must be a positive number, got {raw!r}", where)
    return float(raw)


def plan_variants(spec: SweepSpec, info: ArchiveInfo, sets: list[str] | None = None,
                  save_traces: bool = False, algorithm: str = "gauss-seidel",
                  coupling: str = DEFAULT_COUPLING,
                  feedthrough: str = DEFAULT_FEEDTHROUGH) -> list[PlannedVariant]:
    """Every variant of `spec` on `info`, names and values checked; duplicates (same key) dropped."""
    from harness.validate import check_experiment, decimations  # noqa: F401  (checked in the task too)

    cli = dict(parse_set(s, info) for s in (sets or []))
    out: list[PlannedVariant] = []
    seen: set[str] = set()
    checked: dict[str, VarInfo] = {}
    types = {r.name: _variable(info, r.name, spec.label).type for r in spec.random
             if r.name not in EXPERIMENT_KEYS}
    for labels, raw in spec.expand(types):
        where = f"{spec.label}: variant {', '.join(f'{k}={v}' for k, v in labels.items()) or '0'}"
        merged = {**raw, **cli}
        params: dict[str, Value] = {}
        for name, value in merged.items():
            if name in EXPERIMENT_KEYS:
                continue
            if name not in checked:
                checked[name] = _variable(info, name, spec.label)
            params[name] = value if name in cli else coerce_value(value, checked[name], name, where)
        stop = _experiment(merged, "stop_time", info.stop, where)
        step = _experiment(merged, "step", info.step, where)
        if not stop > info.start:
            raise HarnessError(f"stop_time {stop:g} is not after the start time {info.start:g}", where)
        master = {"algorithm": algorithm, "coupling": coupling, "feedthrough": feedthrough}
        key = variant_key(canonical(info.ref.scenario, params, stop, step, master))
        if key in seen:
            continue
        seen.add(key)
        overrides = tuple((n.split(".", 1)[0], n.split(".", 1)[1], v) for n, v in params.items())
        task = VariantTask(key, overrides, stop, step, save_traces, algorithm, coupling, feedthrough)
        out.append(PlannedVariant(key, info.ref.scenario, labels, params, task))
    return out
