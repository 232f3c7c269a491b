"""Input couplings: what value a connected Real input holds over a communication step.

A `Coupling` is bound once to the transfer and the algorithm's schedule (`bind(transfer, schedule)`)
and returns the algorithm's `Pulls` (`harness.master.protocols`): one pull per component, and
`commence(k)` at the start of base step k.

An FMI 2.0 input set before `fmi2DoStep` is constant over the step. The zero-order hold
(`ZeroOrderHold`, `Transfer.pull` itself) sets it to the newest published output: for a
source not yet stepped that is y_k, a first-order (O(h)) coupling error. The couplings here set it to
the constant that best matches the source over the coming step [t_k, t_k + h] -- its average,
estimated from a polynomial through the recent published values (Lagrange, then integrated over the
step):

* a source not yet stepped (Jacobi; Gauss-Seidel links from a component later in the order, and
  self-links): nodes y_k, y_{k-1}, ... (extrapolation, the Adams-Bashforth weights);
  order 1 ("midpoint"): y_k + (y_k - y_{k-1}) / 2, the value at the middle of the step;
* a source already at t_{k+1} (Gauss-Seidel, source earlier in the order): nodes y_{k+1}, y_k, ...
  (interpolation, the Adams-Moulton weights); order 1: (y_k + y_{k+1}) / 2.

Both reproduce a polynomial of their order exactly (a ramp's average is its midpoint value); the
coupling error becomes O(h^(order+1)) for smooth signals. `limited` holds a value instead (y_k)
where the newest difference jumps: more than `JUMP_RATIO` times the previous one (a setpoint step,
contact onset); without it an extrapolated step overshoots by half the jump.

The `-ahead` couplings extrapolate only sources not yet stepped and give every input from a source
already at t_{k+1} its newest value y_{k+1}, as the zero-order hold does (`stepped_end`): the
Gauss-Seidel sweep keeps its semi-implicit structure in the stiff hydraulic-mechanical loop, and an
input that feeds through to an output sets that output at t_{k+1} from the input's t_{k+1} value
(the step average makes such an output lag by h/2). Same as the plain ones under Jacobi.

Only Real links between components stepping at the base step are extrapolated; Integer/Boolean
links and links from or to a decimated component keep the zero-order hold. The first steps use
the values available (order drops to what the history allows). Initialisation (fixed-point
propagation) always uses plain values (`Transfer.pull`). Overrides (scenario events) still win.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cache

import numpy as np

from harness.master.protocols import BoundPulls, Pulls, Schedule
from harness.master.transfer import Transfer


class Coupling:
    """How inputs are set from the published outputs: `bind` returns the `Pulls`."""

    name = "coupling"

    def bind(self, transfer: Transfer, schedule: Schedule) -> Pulls:  # pragma: no cover - abstract
        raise NotImplementedError


class ZeroOrderHold(Coupling):
    """Inputs hold the last published outputs (then the overrides): the transfer's own pulls."""

    name = "zero-order-hold"

    def bind(self, transfer: Transfer, schedule: Schedule) -> Pulls:
        return BoundPulls(lambda name: transfer.ports[name].pull)


#: a newest difference larger than this many times the previous one is taken as a jump
JUMP_RATIO = 4.0


@cache
def average_weights(nodes: tuple[int, ...]) -> tuple[float, ...]:
    """Weights w_i with sum_i w_i y(t_k + n_i h) = the average over [t_k, t_k + h] of the polynomial
    through the nodes n_i (in steps, relative to t_k); exact in rational arithmetic."""
    weights = []
    for i, ni in enumerate(nodes):
        # Lagrange basis l_i(s) = prod_{j != i} (s - n_j) / (n_i - n_j) as coefficients, then int_0^1
        coeffs = [Fraction(1)]
        denom = Fraction(1)
        for j, nj in enumerate(nodes):
            if j == i:
                continue
            coeffs = [Fraction(0), *coeffs]  # times s
            for p in range(len(coeffs) - 1):
                coeffs[p] -= nj * coeffs[p + 1]
            denom *= ni - nj
        weights.append(float(sum(c / (p + 1) for p, c in enumerate(coeffs)) / denom))
    return tuple(weights)


@dataclass(frozen=True)
class Scheme:
    """A coupling: polynomial `order` (0 = hold), whether jumps are held (`limited`), whether
    sources already stepped give their newest value (`stepped_end`)."""

    name: str
    order: int
    limited: bool = False
    stepped_end: bool = False

    def ahead(self, available: int) -> tuple[float, ...]:
        """Weights on y_k, y_{k-1}, ... for a source not yet stepped (`available` values known)."""
        n = min(self.order, available - 1)
        return average_weights(tuple(-i for i in range(n + 1)))

    def behind(self, available: int) -> tuple[float, ...]:
        """Weights on y_{k+1}, y_k, y_{k-1}, ... for a source already at t_{k+1} (`available`
        values known up to y_k)."""
        n = min(self.order, available)
        return average_weights(tuple(1 - i for i in range(n + 1)))


SCHEMES: dict[str, Scheme] = {
    s.name: s
    for s in (
        Scheme("zoh", 0),
        Scheme("midpoint", 1),
        Scheme("midpoint-limited", 1, limited=True),
        Scheme("quadratic", 2),
        Scheme("midpoint-ahead", 1, stepped_end=True),
        Scheme("quadratic-ahead", 2, stepped_end=True),
    )
}
#: "auto": the coupling each algorithm runs best with (measured: README "The co-simulation against a
#: monolithic reference"): the midpoint for both, with the feed-through resolution
#: (`harness.master.algorithms`); `midpoint-ahead` damps a growing oscillation and the hold under
#: Jacobi calls a stable loop unstable, so neither is the default.
AUTO = "auto"
AUTO_COUPLING = {"gauss-seidel": "midpoint", "jacobi": "midpoint"}
COUPLINGS = (AUTO, *SCHEMES)
DEFAULT_COUPLING = AUTO


def resolve_coupling(name: str, algorithm: str) -> str:
    """The concrete coupling `name` means under `algorithm` ("auto": AUTO_COUPLING)."""
    if name == AUTO:
        if algorithm not in AUTO_COUPLING:
            raise ValueError(f"no automatic coupling for algorithm {algorithm!r}")
        return AUTO_COUPLING[algorithm]
    return name


@cache
def _weight_array(scheme: Scheme, available: int, stepped: bool) -> np.ndarray:
    return np.array(scheme.behind(available) if stepped else scheme.ahead(available))


def jumped(newest: np.ndarray, previous: np.ndarray, ratio: float = JUMP_RATIO) -> np.ndarray:
    """Where the newest difference is a jump: more than `ratio` times the previous difference (a
    start from rest counts: previous 0, newest not)."""
    return np.abs(newest) > ratio * np.abs(previous)


def coupled_value(
    scheme: Scheme, history: np.ndarray | Sequence[np.ndarray], live: np.ndarray | None
) -> np.ndarray:
    """The input value over [t_k, t_{k+1}]: `history` = rows y_k, y_{k-1}, ... (newest first, at
    least one); `live` = y_{k+1} when the source has already stepped, else None."""
    if live is not None and scheme.stepped_end:
        return live
    hist = np.asarray(history)
    return _combined(scheme, hist, live, _weight_array(scheme, len(hist), live is not None))


def _combined(scheme: Scheme, hist: np.ndarray, live: np.ndarray | None, weights: np.ndarray) -> np.ndarray:
    """`coupled_value` with its weights given (`_weight_array(scheme, len(hist), live is not None)`)."""
    m = len(hist)
    # written as y_k + weighted differences to y_k (the weights sum to 1): a constant stays exact
    base = hist[0]
    if live is None:
        out = base + weights[1:] @ (hist[1 : len(weights)] - base)
        newest, mid, old = (hist[0], hist[1], hist[2]) if m >= 3 else (None, None, None)
    else:
        out = base + weights[0] * (live - base) + weights[2:] @ (hist[1 : len(weights) - 1] - base)
        newest, mid, old = (live, hist[0], hist[1]) if m >= 2 else (None, None, None)
    if scheme.limited and newest is not None and len(weights) > 1:
        out = np.where(jumped(newest - mid, mid - old), hist[0], out)
    return out


class ExtrapolationMemory:
    """The history an extrapolating coupling keeps (`harness.master.protocols.CouplingMemory`):
    `rows` y_k, y_{k-1}, ... (newest first; columns: the joint Real positions `index`), `filled`
    (rows that hold values), `rearm()` (the next `commence` snapshots whatever its k), `save()` /
    `restore(saved)` (rows and counters). The adaptive master (`harness.master.adaptive`) rolls it
    back with the components and resamples it when the step changes."""

    __slots__ = ("rows", "index", "_state")

    def __init__(self, rows: np.ndarray, index: np.ndarray, state: dict[str, int]) -> None:
        self.rows = rows
        self.index = index
        self._state = state

    @property
    def filled(self) -> int:
        return self._state["n"]

    @filled.setter
    def filled(self, n: int) -> None:
        self._state["n"] = int(n)

    def rearm(self) -> None:
        self._state["k"] = -1

    def save(self) -> tuple[np.ndarray, dict[str, int]]:
        return self.rows.copy(), dict(self._state)

    def restore(self, saved: tuple[np.ndarray, dict[str, int]]) -> None:
        rows, state = saved
        self.rows[:] = rows
        self._state.update(state)


class Extrapolation(Coupling):
    """Inputs set to the step average of the source estimated by `scheme` (see the module text).

    Bound once per execution: one history of the Real outputs of every extrapolated source
    (columns [offset, offset + n) hold one source's published Real block), shifted and refilled
    by one `take` from the joint buffer (`Transfer.joint`) at the first pull of a base step, when
    the step averages of the sources not yet stepped (`ahead`) are computed for all of them at
    once. A pull then fills each input block: by one `take` when all its values come from one
    array (`ahead`, or the joint buffer for held links), else by one indexed copy per array and
    per stepped source, the averages of sources already stepped computed at most once per source
    and step."""

    def __init__(self, scheme: Scheme) -> None:
        self.scheme = scheme
        self.name = scheme.name

    def bind(self, transfer: Transfer, schedule: Schedule) -> Pulls:
        ex = transfer
        ports = transfer.ports
        scheme = self.scheme
        depth = max(scheme.order, 1) + (1 if scheme.limited else 0)

        def extrapolated(dst: str, src: str, kind: str) -> bool:
            return kind == "Real" and ports[dst].decimation == 1 and ports[src].decimation == 1

        # the sources in the order of their first link (destinations in declaration order, then
        # the connections' order): the history's columns as before the joint buffer
        names: list[str] = []
        for name, w in ports.items():
            for c in ex.connections:
                if c.dst != name or c.src in names:
                    continue
                if extrapolated(name, c.src, w.slave.variables[c.dst_var].type):
                    names.append(c.src)
        joint = ex.joint("Real")
        columns: dict[str, tuple[slice, slice]] = {}  # source -> (history columns, joint slice)
        offset = 0
        for n in names:
            where = ex.joint_slice(n, "Real")
            size = where.stop - where.start
            columns[n] = (slice(offset, offset + size), where)
            offset += size
        snap_index = np.array(
            [j for _cols, where in columns.values() for j in range(where.start, where.stop)], dtype=np.intp
        )
        history = np.zeros((depth + 1, offset))  # rows y_k, y_{k-1}, ... (newest first)
        ahead = np.zeros(offset)  # every source's extrapolated step average
        behind: dict[str, np.ndarray] = {}  # source -> its interpolated step average
        weights = [_weight_array(scheme, m, False) for m in range(1, depth + 2)]
        takes: dict[str, list[tuple]] = {}  # name -> (take, index, out): whole blocks from one array
        singles: dict[str, list[tuple]] = {}  # name -> (array or None, index, out, d, source)
        for name, w in ports.items():
            takes[name], singles[name] = [], []
            for kind, conns in w.feeds.items():
                out = w.inputs[kind].values
                # per input: (array, index) it is read from; array None: a stepped source's average
                reads: list[tuple[np.ndarray | None, int, str]] = []
                for c in conns:
                    plain = not extrapolated(name, c.src, kind)
                    stepped = not plain and schedule.sees_stepped(c.src, name)
                    if plain or (stepped and scheme.stepped_end):
                        reads.append((ex.joint(kind), ex.joint_index(c.src, c.src_var), c.src))
                    elif stepped:
                        reads.append((None, ports[c.src].output_index[c.src_var][1], c.src))
                    else:
                        cols, where = columns[c.src]
                        column = cols.start + ex.joint_index(c.src, c.src_var) - where.start
                        reads.append((ahead, column, c.src))
                if reads[0][0] is not None and all(a is reads[0][0] for a, _i, _s in reads):
                    index = np.array([i for _a, i, _s in reads], dtype=np.intp)
                    takes[name].append((reads[0][0].take, index, out))
                else:
                    singles[name].extend((a, i, out, d, src) for d, (a, i, src) in enumerate(reads))
        state = {"k": -1, "n": 0}  # the base step seen last; rows of the history filled
        take_snapshot = joint.take
        full = depth + 1
        tail = weights[-1][1:]  # weights on y_{k-1}, ... once the history is full
        diff = np.zeros((len(tail), offset))
        fast = not scheme.limited

        def snapshot() -> None:
            # first pull of base step k: every published value is still y_k
            state["n"] = m = min(state["n"] + 1, full)
            history[1:] = history[:-1]
            take_snapshot(snap_index, None, history[0], "wrap")
            if m == full and fast:  # _combined's arithmetic, into ready buffers
                np.subtract(history[1 : len(tail) + 1], history[0], out=diff)
                np.add(history[0], tail @ diff, out=ahead)
            else:
                ahead[:] = _combined(scheme, history[:m], None, weights[m - 1])
            behind.clear()

        def behind_of(src: str) -> np.ndarray:
            """The step average of `src`, already at t_{k+1}, once per step (`_combined`'s
            arithmetic; with two weights, into ready buffers: base + w0 (live - base) + 0)."""
            cols, where = columns[src]
            n = state["n"]
            w = _weight_array(scheme, n, True)
            if len(w) == 2 and not scheme.limited:
                diff_b, value = behind_buffers[src]
                base = history[0, cols]
                np.subtract(joint[where], base, out=diff_b)
                np.multiply(w[0], diff_b, out=diff_b)
                np.add(base, diff_b, out=value)
                np.add(value, 0.0, out=value)  # the empty weighted sum of the general form
            else:
                value = _combined(scheme, history[:n, cols], joint[where], w)
            behind[src] = value
            return value

        behind_buffers = {src: (np.zeros(c.stop - c.start), np.zeros(c.stop - c.start))
                          for src, (c, _w) in columns.items()}

        def groups_of(name: str) -> tuple[list[tuple], list[tuple]]:
            """The value-by-value reads of `name`, grouped: (out, array, dst, idx) from one array,
            (out, source, dst, idx) from one stepped source's average (distinct destinations)."""
            arrays: dict[tuple[int, int], list] = {}
            sources: dict[tuple[int, str], list] = {}
            for array, i, out, d, src in singles[name]:
                if array is None:
                    entry = sources.setdefault((id(out), src), [out, src, [], []])
                else:
                    entry = arrays.setdefault((id(out), id(array)), [out, array, [], []])
                entry[2].append(d)
                entry[3].append(i)
            as_index = lambda e: (e[0], e[1], np.array(e[2], np.intp), np.array(e[3], np.intp))  # noqa: E731
            return [as_index(e) for e in arrays.values()], [as_index(e) for e in sources.values()]

        def pull_of(name: str) -> Callable[[], None]:
            """The pull of component `name`, without arguments."""
            block_takes = takes[name]
            from_arrays, from_stepped = groups_of(name)
            forced, writes = ports[name].forced, ports[name].writes

            def pull() -> None:
                for take, index, out in block_takes:
                    take(index, None, out, "wrap")
                for out, array, dst, idx in from_arrays:
                    out[dst] = array[idx]
                for out, src, dst, idx in from_stepped:
                    value = behind.get(src)
                    if value is None:  # the source has published y_{k+1} (earlier in the order)
                        value = behind_of(src)
                    out[dst] = value[idx]
                # as Port.pull: the overrides win, then the inputs are written
                for arr, idx, value in forced:
                    arr[idx] = value
                for write in writes:
                    write()

            return pull

        pulls = {name: pull_of(name) for name in ports}

        def commence(k: int) -> None:
            """Base step k begins (every published value is still y_k): the step averages."""
            if k != state["k"]:
                state["k"] = k
                snapshot()

        return BoundPulls(pulls.__getitem__, commence, ExtrapolationMemory(history, snap_index, state))


def make_coupling(name: str) -> Coupling:
    """The coupling named `name` (one of COUPLINGS); "zoh" is the master's own zero-order hold."""
    if name not in SCHEMES:
        raise ValueError(f"unknown coupling {name!r} (one of {', '.join(COUPLINGS)})")
    scheme = SCHEMES[name]
    return ZeroOrderHold() if scheme.order == 0 else Extrapolation(scheme)
