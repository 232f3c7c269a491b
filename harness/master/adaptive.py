"""The adaptive master: error-controlled communication steps with rollback.

It drives an initialised `Execution` and its `Algorithm` through a narrow interface:

* `save()` / `restore()`: every component's FMU state (`Slave.save_state` / `restore_state`,
  fmi2GetFMUstate / fmi2SetFMUstate into one reused slot per component), the published output
  buffers (`Transfer.joint`), the coupling's history (`Algorithm.pulls.memory`, a
  `protocols.CouplingMemory`: `save` / `restore`) and the accepted points of this master;
* `macro_step(n, m)`: one macro step from grid point n over m quanta (`step_control.StepGrid`):
  the manipulators told the time, the coupling history resampled to the step if it changed
  (below), `Algorithm.set_step(t_n, h)`, then `Algorithm.step(j)` for j = 0 .. L-1, L the least
  common multiple of the components' decimations (a multi-rate archive keeps its step ratios: a
  macro step is L base steps of h, each decimated component steps every N of them as at a fixed
  step);
* `coupled()`: the coupled signals (`error_estimate.coupled_indices`) after a step.

A step is tried, its error estimated (`error_estimate`: the coupling defect, or step doubling),
accepted when the normalised error is at most 1 or the step is the minimum step (counted as
`forced`), else every component is restored and the step retried shorter (`StepController`). A
step that a component refuses (a `StepFailedError`, e.g. fmi2Discard) counts as a rejection with
an infinite error. Only accepted points reach the observers: every observer at every accepted
point, except the `outputs` (the recorder), which are sampled at every accepted point when no
output interval is given, else at each multiple of it (the steps are cut to hit those times).

Steps never jump over a known time event (`events`: the command times of the archive,
`harness.time_events`): a step ends on it, and the next starts at most at the first step. The
stop time and the output times are hit likewise (`step_control.next_quanta`: no sliver steps).

The coupling history after a step change: the extrapolating couplings assume equally spaced values
y_k, y_{k-1}, ... one step apart. When the step changes, the rows are replaced by the polynomial
through the accepted points (of the coupling's own degree) evaluated at t_n - h, t_n - 2h, ...: the
coupling then extrapolates the same polynomial over the new step. With a constant step nothing is
resampled, so a run whose minimum and maximum step are both the first step is the fixed-step run
at that step, bit for bit (with the coupling defect; step doubling records the ends of its pairs).

Fixed-point iteration (`iterations` N > 0, the midpoint coupling): a macro step estimated by the
defect is repeated up to N times from the restored state, each time with the inputs from sources
not yet stepped set to the average of the line from their start value to their end value of the
previous try (instead of the extrapolation), until an iterate moves the coupled signals by at most
`ITERATION_CONVERGED` in the norm: an implicit-like (trapezoidal) coupling. Each iteration costs a
restore and a macro step.

Manipulators are told `step_commencing(k, t)` before each try, with k the index of the base step
of the first step's fixed grid that t lies in: an `InputOverride` takes effect where it would at
the fixed first step (the first point t_k >= its start), and that point is a time event (a step
ends there). It depends on time only, so a retried step sees the same overrides.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from harness import signals
from harness.errors import HarnessError, StepFailedError
from harness.master.error_estimate import (
    DEFAULT_ESTIMATE,
    ESTIMATES,
    SignalScale,
    coupled_indices,
    coupled_names,
    defect,
)
from harness.master.step_control import QUANTA_PER_STEP, StepController, StepGrid, next_quanta
from harness.master.timegrid import first_index_at_or_after

if TYPE_CHECKING:
    from harness.master.execution import Execution
    from harness.master.protocols import CouplingMemory

#: the default minimum and maximum step, as factors of the first step
MIN_STEP_FACTOR = 1 / 64
MAX_STEP_FACTOR = 10.0
#: fixed-point iterations stop when an iterate moves the coupled signals by at most this (the norm)
ITERATION_CONVERGED = 0.1


@dataclass(frozen=True)
class AdaptiveSettings:
    """What the adaptive master needs; steps in s (None: the defaults above)."""

    tolerance: float
    first_step: float
    min_step: float | None = None
    max_step: float | None = None
    estimate: str = DEFAULT_ESTIMATE
    events: tuple[float, ...] = ()
    output_interval: float | None = None
    safety: float = 0.8
    grow: float = 2.0
    shrink: float = 0.2
    pi: bool = True
    #: fixed-point iterations of each defect-estimated macro step (0: explicit coupling)
    iterations: int = 0

    def __post_init__(self) -> None:
        if self.estimate not in ESTIMATES:
            raise ValueError(f"unknown error estimate {self.estimate!r} (one of {', '.join(ESTIMATES)})")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise ValueError(f"the tolerance must be positive and finite, got {self.tolerance}")
        if self.iterations < 0:
            raise ValueError(f"the iterations must be at least 0, got {self.iterations}")


@dataclass
class AdaptiveStats:
    """What an adaptive run did. Step counts are macro steps: `accepted` the kept ones (under step
    doubling both half steps of a kept pair), `tried` every one computed (accepted, rejected and
    the extra ones of step doubling: three per pair tried); the step range is of the kept steps."""

    accepted: int = 0
    rejected: int = 0
    forced: int = 0  # accepted at the minimum step with an error above the tolerance
    tried: int = 0
    min_step: float = math.inf
    max_step: float = 0.0
    saves: int = 0
    restores: int = 0
    save_seconds: float = 0.0
    restore_seconds: float = 0.0
    components: int = 0
    iterations: int = 0  # fixed-point iterations done (each a restore and a macro step)
    iteration_seconds: float = 0.0  # their wall time, the restores excluded
    end_time: float = 0.0
    #: per accepted step: (t_end, h, normalised error, rejections before it)
    steps: list[tuple[float, float, float, int]] = field(default_factory=list)

    def write_steps(self, path) -> None:
        """`steps` as CSV: time_s (end of the step), step_s, error (normalised), rejected_before."""
        with open(path, "w", encoding="utf-8") as fh:
            fh.write("time_s,step_s,error,rejected_before\n")
            for t, h, err, rejected in self.steps:
                fh.write(f"{t!r},{h!r},{err!r},{rejected}\n")

    def summary(self) -> str:
        if self.accepted == 0:
            return "no step taken"
        text = (f"{self.accepted} steps taken, {self.rejected} rejected, step {self.min_step:.3g} .. "
                f"{self.max_step:.3g} s")
        if self.forced:
            text += f", {self.forced} at the minimum step above the tolerance"
        return text


class AdaptiveMaster:
    """Error-controlled macro steps over an initialised execution (see the module text)."""

    def __init__(
        self, execution: Execution, settings: AdaptiveSettings, outputs: Sequence[object] = ()
    ) -> None:
        self.ex = execution
        self.settings = settings
        self.outputs = list(outputs)
        self.stats = AdaptiveStats(components=len(execution.slaves))
        self.controller = StepController(settings.safety, settings.grow, settings.shrink, order=1.0,
                                         pi=settings.pi)
        self.grid = StepGrid.for_first_step(execution.start_time, settings.first_step)
        first = QUANTA_PER_STEP
        lo = settings.min_step if settings.min_step is not None else settings.first_step * MIN_STEP_FACTOR
        hi = settings.max_step if settings.max_step is not None else settings.first_step * MAX_STEP_FACTOR
        self.m_min = max(1, self.grid.quanta_of(lo, up=True))
        self.m_max = max(self.m_min, self.grid.quanta_of(hi))
        self.m_first = min(self.m_max, max(self.m_min, first))
        ports = execution.transfer.ports
        self.repeat = math.lcm(*(p.decimation for p in ports.values())) if ports else 1
        self.n = 0
        self._joint = {kind: execution.joint(kind) for kind in ("Real", "Integer", "Boolean")}
        self._saved_joint = {kind: a.copy() for kind, a in self._joint.items()}
        memory: CouplingMemory | None = getattr(execution.algorithm.pulls, "memory", None)
        self._memory = memory
        self._saved_memory = None if memory is None else memory.save()
        self.index = coupled_indices(execution)
        self.names = coupled_names(execution, self.index)
        self.scale = SignalScale(execution, self.index, settings.tolerance)
        #: accepted points (grid index, every published Real output), oldest first
        self.record: list[tuple[int, np.ndarray]] = [(0, self._joint["Real"].copy())]
        self._saved_record: list[tuple[int, np.ndarray]] = []
        events = {self.grid.quanta_at_or_after(t) for t in settings.events}
        for m in execution.manipulators:  # an override's start and end on the first step's grid
            for t in (getattr(m, "t_start", None), getattr(m, "t_end", None)):
                if t is not None:
                    k = first_index_at_or_after(t, execution.start_time, settings.first_step)
                    events.add(k * QUANTA_PER_STEP)
        self.events = sorted(events)
        if settings.iterations and (memory is None or len(memory.rows) != 2 or self.repeat != 1):
            raise HarnessError("fixed-point iterations need the midpoint coupling and no step-size hints",
                               "--iterations")
        self._out_every = (None if settings.output_interval is None
                           else self.grid.quanta_of(settings.output_interval))
        if self._out_every is not None and self._out_every < 1:
            raise HarnessError("the output interval is shorter than the time grid", "--interval")

    # ---------------------------------------------------------------- the narrow interface
    def save(self) -> None:
        """Every component's state, the published buffers, the coupling history, the record."""
        t0 = _time.perf_counter()
        for s in self.ex.slaves:
            s.save_state()
        self.stats.save_seconds += _time.perf_counter() - t0
        self.stats.saves += 1
        for kind, a in self._joint.items():
            self._saved_joint[kind][:] = a
        if self._memory is not None:
            self._saved_memory = self._memory.save()
        self._saved_record = list(self.record)

    def restore(self) -> None:
        """Back to the point of the last `save` (it can be restored again)."""
        t0 = _time.perf_counter()
        for s in self.ex.slaves:
            s.restore_state()
        self.stats.restore_seconds += _time.perf_counter() - t0
        self.stats.restores += 1
        for kind, a in self._joint.items():
            a[:] = self._saved_joint[kind]
        if self._memory is not None:
            self._memory.restore(self._saved_memory)
        self.record = list(self._saved_record)

    def macro_step(self, n: int, m: int, end: np.ndarray | None = None) -> None:
        """One macro step from grid point n over m quanta per base step (`repeat` base steps);
        `end` (every published Real output at the step's end, from an earlier try of the same
        step): the coupling interpolates towards it instead of extrapolating (`iterations`)."""
        ex = self.ex
        t = self.grid.time(n)
        h = m * self.grid.quantum
        k_fixed = n // QUANTA_PER_STEP
        for manipulator in ex.manipulators:
            manipulator.step_commencing(k_fixed, t)
        self._resample(n, m)
        if end is not None:
            # the row the snapshot shifts to y_{k-1}: 2 y_k - end, so that the first-order coupling's
            # y_k + (y_k - y_{k-1}) / 2 is (y_k + end) / 2, the average of the line towards `end`
            memory = self._memory
            memory.rows[0] = 2.0 * self._joint["Real"][memory.index] - end[memory.index]
            memory.filled = max(memory.filled, 1)
        if self._memory is not None:
            self._memory.rearm()  # the first pull of the step snapshots the history
        algorithm = ex.algorithm
        algorithm.set_step(t, h)
        for j in range(self.repeat):
            algorithm.step(j)
        self.stats.tried += 1

    def coupled(self) -> np.ndarray:
        """The coupled signals now (a copy)."""
        return self._joint["Real"][self.index]

    # ---------------------------------------------------------------- coupling history
    def _resample(self, n: int, m: int) -> None:
        """Rows of the coupling's history at t_n - h, t_n - 2h, ... when the spacing changed."""
        if self._memory is None:
            return
        memory = self._memory
        history, index = memory.rows, memory.index
        depth = len(history) - 1
        pts = self.record[-(depth + 1):]
        if len(pts) < 2 or pts[-1][0] != n:
            return
        gaps = [b[0] - a[0] for a, b in zip(pts[:-1], pts[1:], strict=True)]
        if all(g == m * self.repeat for g in gaps):
            return
        nodes = np.array([p[0] - n for p in pts], dtype=float)
        values = np.array([p[1][index] for p in pts])
        for r in range(min(depth, memory.filled)):
            history[r] = _lagrange(nodes, values, -(r + 1) * m * self.repeat)

    # ---------------------------------------------------------------- the run
    def _target(self, n: int, n_stop: int) -> int:
        target = n_stop
        for e in self.events:
            if e > n:
                target = min(target, e)
                break
        if self._out_every is not None:
            target = min(target, (n // self._out_every + 1) * self._out_every)
        return target

    def _restarts(self, n: int) -> bool:
        """No line through two accepted points of one law ends at n: the first step, or the first
        after a time event (the defect estimate then doubles that step)."""
        last = self.record[-2][0] if len(self.record) >= 2 else None
        return last is None or any(last < e <= n for e in self.events)

    def _try(self, n: int, m: int, doubled: bool) -> tuple[float, int]:
        """Try the step from n (m quanta per base step; `doubled`: a pair of them, estimated by
        step doubling, else one, estimated by the defect); (normalised error, quanta advanced)."""
        span = m * self.repeat
        y_old = self._joint["Real"][self.index]
        if doubled:
            # the kept solution: two steps of m; the estimate: one step of 2m from the same state
            self.macro_step(n, 2 * m)
            y_big = self.coupled()
            self.restore()
            self.macro_step(n, m)
            self.record.append((n + span, self._joint["Real"].copy()))
            self.macro_step(n + span, m)
            y_new = self.coupled()
            return self.scale.norm(y_new - y_big, y_old, y_new) * self._per_unit_step(m), 2 * span
        self.macro_step(n, m)
        y_new = self.coupled()
        for _ in range(self.settings.iterations):
            end = self._joint["Real"].copy()
            self.restore()
            t0 = _time.perf_counter()
            self.macro_step(n, m, end)
            self.stats.iterations += 1
            self.stats.iteration_seconds += _time.perf_counter() - t0
            y_prev, y_new = y_new, self.coupled()
            if self.scale.norm(y_new - y_prev, y_old, y_new) <= ITERATION_CONVERGED:
                break
        hist = [(self.grid.time(p), y[self.index]) for p, y in self.record[-2:]]
        e = defect(y_new, self.grid.time(n + span), hist, True)
        return self.scale.norm(e, y_old, y_new) * self._per_unit_step(m), span

    def _per_unit_step(self, m: int) -> float:
        """The estimate per unit step: times first step / h (the error of a first-order scheme
        accumulates over 1/h steps, so the global error then follows the tolerance)."""
        return self.m_first / m

    def run(self, stop_time: float) -> AdaptiveStats:
        """Step to `stop_time` (hit exactly on the grid); the statistics."""
        ex = self.ex
        st = self.stats
        n_stop = self.grid.quanta_at_or_after(stop_time)
        every = [o.sample for o in ex.observers if o not in self.outputs]
        outputs = [o.sample for o in self.outputs]
        m = self.m_first
        rejected_here = 0
        signals.raise_pending()
        while self.n < n_stop:
            n = self.n
            # a restart under the defect estimate is doubled, unless the step is fixed anyway
            doubling = self.settings.estimate == "doubling" or (self._restarts(n) and self.m_min < self.m_max)
            per = 2 * self.repeat if doubling else self.repeat
            rest = self._target(n, n_stop) - n
            span_wanted = next_quanta(m * per, rest, self.m_min * per)
            m_try = max(1, span_wanted // per)
            if doubling and m_try * per > rest:
                m_try = 0
            self.save()
            if m_try == 0:  # less than one doubled step left: one plain step, no estimate
                self.macro_step(n, max(1, rest // self.repeat))
                err, span = 0.0, max(1, rest // self.repeat) * self.repeat
            else:
                try:
                    err, span = self._try(n, m_try, doubling)
                except StepFailedError:
                    if any(getattr(s, "fatal_seen", False) for s in ex.slaves) or m_try <= self.m_min:
                        raise
                    err, span = math.inf, 0
            accepted = err <= 1.0 or m_try <= self.m_min
            factor = self.controller.factor(err, accepted)
            if not accepted:
                self.restore()
                st.rejected += 1
                rejected_here += 1
                m = max(self.m_min, min(m_try - 1, int(m_try * factor)))
                continue
            if err > 1.0:
                st.forced += 1
            self.n = n = n + span
            self.record.append((n, self._joint["Real"].copy()))
            del self.record[:-4]
            pair = doubling and m_try > 0  # two kept macro steps of h
            h = (span // (2 if pair else 1)) / self.repeat * self.grid.quantum
            st.accepted += 2 if pair else 1
            st.min_step, st.max_step = min(st.min_step, h), max(st.max_step, h)
            t = self.grid.time(n)
            st.steps.append((t, h, err, rejected_here))
            rejected_here = 0
            ex.k = st.accepted
            for sample in every:
                sample(st.accepted, t)
            if self._out_every is None:
                for sample in outputs:
                    sample(st.accepted, t)
            elif n % self._out_every == 0:
                for sample in outputs:
                    sample(n // self._out_every, t)
            m = max(self.m_min, min(self.m_max, int(m_try * factor))) if m_try else m
            if n in self.events:
                m = min(m, self.m_first // 2 if self.settings.estimate == "defect" else self.m_first)
            if signals.received:
                signals.raise_pending()
        st.end_time = self.grid.time(self.n)
        return st


def _lagrange(nodes: np.ndarray, values: np.ndarray, x: float) -> np.ndarray:
    """The polynomial through (nodes[i], values[i]) evaluated at x (rows of `values`)."""
    out = np.zeros(values.shape[1:])
    for i, xi in enumerate(nodes):
        w = 1.0
        for j, xj in enumerate(nodes):
            if j != i:
                w *= (x - xj) / (xi - xj)
        out += w * values[i]
    return out
