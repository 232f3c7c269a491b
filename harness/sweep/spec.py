"""SPEC files of `harness sweep`: parsing, checking against the archive, expansion into variants.

A SPEC is a small TOML file with exactly one of three ways to make variants (docs/SWEEP.md):

    [sweep]                          # optional: name, metric, stop_time, step for every variant
    name = "gains"
    metric = "settling_time"

    [set]                            # optional: fixed overrides applied to every variant
    "setpoint.t_start" = 0.1

    [grid]                           # full product of the axes
    "rate.kp" = [0.5, 1.0, 2.0]      # one parameter per axis ...
    stop_time = [0.3, 0.5]           # (stop_time and step may be axes too)
    [[grid.pose]]                    # ... or a bundle axis: several parameters that move together
    label = "centre"
    "setpoint.z_1" = 1.402

    [[variant]]                      # explicit variants (instead of [grid])
    "rate.kp" = 1.0
    stop_time = 0.2

    [random]                         # random samples (instead of [grid]), reproducible by seed
    samples = 20
    seed = 1
    "rate.kp" = [0.5, 2.0]                           # uniform in [low, high]
    "rate.kv" = {low = 1e-3, high = 1e-1, log = true}
    "platform.substeps" = {choices = [1, 2, 4]}

Parameter names are `component.variable`, as with `harness run --set`. `stop_time` and `step` are
the two names without a component. Values are TOML values; they are checked against the FMU
variable's type (a Real takes a number, an Integer an integer, a Boolean true/false, a String a
string) in `resolve`, before any task starts.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.errors import HarnessError

EXPERIMENT_KEYS = ("stop_time", "step")
MODES = ("grid", "variant", "random")
Value = float | int | bool | str


@dataclass(frozen=True)
class Axis:
    """One grid axis: `points[i]` maps parameter names to values, `labels[i]` names the point."""

    name: str
    points: tuple[dict[str, Value], ...]
    labels: tuple[str, ...]

    @property
    def parameters(self) -> list[str]:
        return list(dict.fromkeys(k for p in self.points for k in p))


@dataclass(frozen=True)
class RandomParam:
    """One randomly sampled parameter: uniform [low, high] (log-uniform if `log`) or `choices`."""

    name: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    integer: bool = False
    choices: tuple[Value, ...] | None = None


@dataclass
class SweepSpec:
    """A parsed SPEC file (not yet checked against an archive)."""

    path: Path
    mode: str
    name: str
    metric: str | None
    base: dict[str, Value]
    axes: list[Axis] = field(default_factory=list)
    variants: list[tuple[str, dict[str, Value]]] = field(default_factory=list)
    random: list[RandomParam] = field(default_factory=list)
    samples: int = 0
    seed: int | None = None

    @property
    def label(self) -> str:
        return str(self.path)

    def parameter_names(self) -> list[str]:
        """Every name the spec sets, in first-use order."""
        names = list(self.base)
        for axis in self.axes:
            names += axis.parameters
        for _, values in self.variants:
            names += list(values)
        names += [r.name for r in self.random]
        return list(dict.fromkeys(names))

    def swept(self) -> list[str]:
        """Names of the dimensions that vary: grid axes with more than one point, random parameters,
        or (explicit variants) the parameters that take more than one value."""
        if self.mode == "grid":
            return [a.name for a in self.axes if len(a.points) > 1]
        if self.mode == "random":
            return [r.name for r in self.random]
        out = []
        for name in dict.fromkeys(k for _, v in self.variants for k in v):
            values = {json.dumps(v.get(name), sort_keys=True) for _, v in self.variants}
            if len(values) > 1:
                out.append(name)
        return out

    def expand(self, types: dict[str, str] | None = None) -> list[tuple[dict[str, str], dict[str, Value]]]:
        """Every variant as (labels by dimension, raw values by parameter name); base values first.

        `types` (FMU type by parameter name) makes a random range with integer bounds draw
        integers for an Integer parameter; without it, or for a Real, the draw is uniform.
        """
        types = types or {}
        out: list[tuple[dict[str, str], dict[str, Value]]] = []
        if self.mode == "grid":
            for combo in itertools.product(*(range(len(a.points)) for a in self.axes)):
                values = dict(self.base)
                labels = {}
                for axis, i in zip(self.axes, combo, strict=True):
                    values.update(axis.points[i])
                    labels[axis.name] = axis.labels[i]
                out.append((labels, values))
        elif self.mode == "variant":
            for label, v in self.variants:
                values = dict(self.base)
                values.update(v)
                out.append(({"variant": label}, values))
        else:
            import numpy as np

            rng = np.random.default_rng(self.seed)
            for i in range(self.samples):
                values = dict(self.base)
                for r in self.random:
                    values[r.name] = _draw(rng, r, types.get(r.name) in ("Integer", "Enumeration"))
                out.append(({"sample": str(i)}, values))
        return out


def _draw(rng: Any, r: RandomParam, integer_type: bool) -> Value:
    if r.choices is not None:
        return r.choices[int(rng.integers(len(r.choices)))]
    assert r.low is not None and r.high is not None
    if r.integer and integer_type:
        return int(rng.integers(int(r.low), int(r.high) + 1))
    if r.log:
        return float(math.exp(rng.uniform(math.log(r.low), math.log(r.high))))
    return float(rng.uniform(r.low, r.high))


# ------------------------------------------------------------------------------------ parsing
def _err(spec: Path | str, where: str, message: str) -> HarnessError:
    return HarnessError(message, str(spec), where)


def _check_name(path: Path, where: str, name: str) -> None:
    if name in EXPERIMENT_KEYS:
        return
    comp, _, var = name.partition(".")
    if not comp or not var:
        raise _err(path, where, f"{name!r} is not component.parameter (or stop_time / step)")


def _scalar(path: Path, where: str, value: Any) -> Value:
    if isinstance(value, bool | int | float | str):
        return value
    raise _err(path, where, f"expected a number, boolean or string, got {type(value).__name__}")


def _random_param(path: Path, name: str, raw: Any) -> RandomParam:
    where = f"[random] {name}"
    _check_name(path, where, name)
    if isinstance(raw, list):
        if len(raw) != 2:
            raise _err(path, where, "a range is [low, high]")
        raw = {"low": raw[0], "high": raw[1]}
    if not isinstance(raw, dict):
        raise _err(path, where, "expected [low, high], {low, high[, log]} or {choices = [...]}")
    unknown = set(raw) - {"low", "high", "log", "choices"}
    if unknown:
        raise _err(path, where, f"unknown key(s) {', '.join(sorted(unknown))}")
    if "choices" in raw:
        choices = raw["choices"]
        if not isinstance(choices, list) or not choices:
            raise _err(path, where, "choices must be a non-empty list")
        return RandomParam(name, choices=tuple(_scalar(path, where, c) for c in choices))
    low, high = raw.get("low"), raw.get("high")
    for v in (low, high):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise _err(path, where, f"low and high must be finite numbers, got {v!r}")
    if not low < high:
        raise _err(path, where, f"low ({low}) must be below high ({high})")
    log = raw.get("log", False)
    if not isinstance(log, bool):
        raise _err(path, where, "log must be true or false")
    if log and low <= 0:
        raise _err(path, where, "a log range needs low > 0")
    return RandomParam(name, float(low), float(high), log, isinstance(low, int) and isinstance(high, int)
                       and not log)


def _axis(path: Path, name: str, raw: Any) -> Axis:
    where = f"[grid] {name}"
    if not isinstance(raw, list):
        raise _err(path, where, "a grid axis is a list of values or an array of tables [[grid.NAME]]")
    if not raw:
        raise _err(path, where, "empty grid axis")
    if all(isinstance(p, dict) for p in raw):
        points, labels = [], []
        for i, p in enumerate(raw):
            p = dict(p)
            label = p.pop("label", None)
            if not p:
                raise _err(path, f"{where}[{i}]", "a bundle point sets no parameter")
            for k, v in p.items():
                _check_name(path, f"{where}[{i}]", k)
                _scalar(path, f"{where}[{i}].{k}", v)
            points.append(p)
            labels.append(str(label) if label is not None else str(i))
        if len(set(labels)) != len(labels):
            raise _err(path, where, "duplicate labels")
        return Axis(name, tuple(points), tuple(labels))
    if any(isinstance(p, dict | list) for p in raw):
        raise _err(path, where, "mixes tables and values")
    _check_name(path, where, name)
    values = [_scalar(path, where, v) for v in raw]
    return Axis(name, tuple({name: v} for v in values), tuple(_fmt(v) for v in values))


def _fmt(v: Value) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def load_spec(path: Path | str) -> SweepSpec:
    """Parse a SPEC file; any problem is a one-line HarnessError naming the file and the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise _err(path, "", "no such SPEC file") from None
    except OSError as err:
        raise _err(path, "", f"cannot read the SPEC file: {err.strerror}") from None
    except tomllib.TOMLDecodeError as err:
        raise _err(path, "", f"not valid TOML: {err}") from None
    except UnicodeDecodeError:
        raise _err(path, "", "not a UTF-8 text file") from None
    unknown = set(data) - {"sweep", "set", *MODES}
    if unknown:
        raise _err(path, "", f"unknown table(s) {', '.join(sorted(unknown))} (expected sweep, set, grid, "
                             "variant, random)")
    modes = [m for m in MODES if m in data]
    if len(modes) != 1:
        raise _err(path, "", "a SPEC needs exactly one of [grid], [[variant]] or [random]"
                             + (f" (found {', '.join(modes)})" if modes else ""))
    mode = modes[0]
    head = data.get("sweep", {})
    if not isinstance(head, dict):
        raise _err(path, "sweep", "must be a table")
    unknown = set(head) - {"name", "metric", *EXPERIMENT_KEYS}
    if unknown:
        raise _err(path, "[sweep]", f"unknown key(s) {', '.join(sorted(unknown))}")
    base: dict[str, Value] = {k: _scalar(path, f"[sweep] {k}", head[k]) for k in EXPERIMENT_KEYS if k in head}
    fixed = data.get("set", {})
    if not isinstance(fixed, dict):
        raise _err(path, "set", "must be a table of component.parameter = value")
    for k, v in fixed.items():
        _check_name(path, f"[set] {k}", k)
        base[k] = _scalar(path, f"[set] {k}", v)
    metric = head.get("metric")
    if metric is not None and not isinstance(metric, str):
        raise _err(path, "[sweep] metric", "must be a string")
    spec = SweepSpec(path, mode, str(head.get("name", path.stem)), metric, base)
    body = data[mode]
    if mode == "grid":
        if not isinstance(body, dict) or not body:
            raise _err(path, "[grid]", "empty grid: give at least one axis")
        spec.axes = [_axis(path, k, v) for k, v in body.items()]
        seen: dict[str, str] = {}
        for axis in spec.axes:
            for p in axis.parameters:
                if p in seen:
                    raise _err(path, f"[grid] {axis.name}", f"{p} is also set by axis {seen[p]}")
                seen[p] = axis.name
    elif mode == "variant":
        if not isinstance(body, list) or not body or not all(isinstance(v, dict) for v in body):
            raise _err(path, "[[variant]]", "expected a non-empty array of tables [[variant]]")
        labels = []
        for i, raw in enumerate(body):
            raw = dict(raw)
            label = str(raw.pop("label", i))
            for k, v in raw.items():
                _check_name(path, f"[[variant]] {i}", k)
                raw[k] = _scalar(path, f"[[variant]] {i}.{k}", v)
            labels.append(label)
            spec.variants.append((label, raw))
        if len(set(labels)) != len(labels):
            raise _err(path, "[[variant]]", "duplicate labels")
    else:
        if not isinstance(body, dict):
            raise _err(path, "[random]", "must be a table")
        body = dict(body)
        samples, seed = body.pop("samples", None), body.pop("seed", None)
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise _err(path, "[random] samples", f"must be a positive integer, got {samples!r}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise _err(path, "[random] seed", f"must be a non-negative integer, got {seed!r}")
        if not body:
            raise _err(path, "[random]", "no parameter ranges given")
        spec.samples, spec.seed = samples, seed
        spec.random = [_random_param(path, k, v) for k, v in body.items()]
    return spec


# ------------------------------------------------------------------------------------ keys
#: The master options of a variant: part of its key and columns of its results row.
MASTER_OPTIONS = ("algorithm", "coupling", "feedthrough")


def canonical(scenario: str, parameters: dict[str, Value], stop_time: float, step: float,
              master: dict[str, str]) -> dict[str, Any]:
    """The canonical variant dict (values already coerced to the FMU variable types); `master`
    holds the master options (`MASTER_OPTIONS`: algorithm, coupling, feed-through mode)."""
    return {
        "scenario": scenario,
        "parameters": {k: parameters[k] for k in sorted(parameters)},
        "stop_time": float(stop_time),
        "step": float(step),
        "master": {k: str(master[k]) for k in MASTER_OPTIONS},
    }


def variant_key(canon: dict[str, Any]) -> str:
    """A stable hash of the canonical variant dict: 16 hex digits of SHA-256 over its sorted JSON."""
    text = json.dumps(canon, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
