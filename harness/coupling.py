"""Input couplings: what value a connected Real input holds over a communication step.

An FMI 2.0 input set before `fmi2DoStep` is constant over the step. The zero-order hold (today's
coupling, `harness.master.algorithms.ZeroOrderHold`) sets it to the newest published output: for a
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
propagation) always uses plain values (`Execution.pull`). Overrides (scenario events) still win.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from harness.master.algorithms import Coupling, GaussSeidel, ZeroOrderHold

if TYPE_CHECKING:
    from harness.master.execution import Execution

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
#: "auto": the coupling each algorithm runs best with (measured, README "Accuracy"): the midpoint for
#: both, with the master's feed-through resolution (harness.master.algorithms). Resolved, the
#: controllers act on the sample of their communication point and the midpoint extrapolates their
#: output over the step; the z error of the force move falls ~10x at 1e-4 s against the hold
#: (step_force: Gauss-Seidel 4.97 -> 0.49 um, Jacobi 11.1 -> 0.60 um) and the rate loop's growth at
#: 1.5 x its gain margin stays that of the continuous analysis (3.4 at 2.5e-4 .. 1e-3 s, 0.42 at 0.8 x).
#: `midpoint-ahead` is not the default: it damps a growing oscillation (growth 1.8 / 0.93 / 0.28 at
#: 2.5e-4 / 5e-4 / 1e-3 s); nor the hold under Jacobi (it calls the loop unstable at 0.8 x its margin).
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
    m = len(hist)
    # written as y_k + weighted differences to y_k (the weights sum to 1): a constant stays exact
    base = hist[0]
    if live is None:
        weights = _weight_array(scheme, m, False)
        out = base + weights[1:] @ (hist[1 : len(weights)] - base)
        newest, mid, old = (hist[0], hist[1], hist[2]) if m >= 3 else (None, None, None)
    else:
        weights = _weight_array(scheme, m, True)
        out = base + weights[0] * (live - base) + weights[2:] @ (hist[1 : len(weights) - 1] - base)
        newest, mid, old = (live, hist[0], hist[1]) if m >= 2 else (None, None, None)
    if scheme.limited and newest is not None and len(weights) > 1:
        out = np.where(jumped(newest - mid, mid - old), hist[0], out)
    return out


class Extrapolation(Coupling):
    """Inputs set to the step average of the source estimated by `scheme` (see the module text)."""

    def __init__(self, scheme: Scheme) -> None:
        self.scheme = scheme
        self.name = scheme.name

    def bind(self, execution: Execution) -> Callable[[str], None]:
        ex = execution
        depth = max(self.scheme.order, 1) + (1 if self.scheme.limited else 0)
        position = {n: i for i, n in enumerate(ex.algorithm.order)}
        sees_new = isinstance(ex.algorithm, GaussSeidel)
        owner = {}
        for name, w in ex.wiring.items():
            block = w.out_blocks.get("Real")
            if block is not None:
                owner[id(block.values)] = name
        def extrapolated(w, src_name) -> bool:
            return src_name is not None and w.decimation == 1 and ex.wiring[src_name].decimation == 1

        # one history for all sources: columns [offset, offset + n) hold one source's Real outputs
        names = list(dict.fromkeys(
            owner[id(src)] for w in ex.wiring.values() for _d, _i, src, _s in w.links
            if extrapolated(w, owner.get(id(src)))
        ))
        sources = [ex.wiring[n].out_blocks["Real"].values for n in names]
        columns, offset = {}, 0
        for n, arr in zip(names, sources, strict=True):
            columns[n] = slice(offset, offset + len(arr))
            offset += len(arr)
        history = np.zeros((depth + 1, offset))  # rows y_k, y_{k-1}, ... (newest first)
        plans: dict[str, list[tuple]] = {}
        for name, w in ex.wiring.items():
            plan = []
            for dst, d_idx, src, s_idx in w.links:
                src_name = owner.get(id(src))
                if not extrapolated(w, src_name):
                    plan.append((dst, d_idx, src, s_idx, None, False))
                    continue
                stepped = sees_new and position[src_name] < position[name]
                col = columns[src_name]
                where = s_idx if stepped else _shifted(s_idx, col.start)
                plan.append((dst, d_idx, src, where, col, stepped))
            plans[name] = plan
        scheme = self.scheme
        state = {"k": -1, "n": 0}  # the base step seen last; rows of the history filled
        ahead = np.zeros(offset)  # every source's extrapolated step average
        behind: dict[int, np.ndarray] = {}  # source column start -> its interpolated step average

        def snapshot() -> None:
            # first pull of base step k: every published value is still y_k
            state["n"] = m = min(state["n"] + 1, depth + 1)
            history[1:] = history[:-1]
            if sources:
                np.concatenate(sources, out=history[0])
            ahead[:] = coupled_value(scheme, history[:m], None)
            behind.clear()

        def pull(name: str) -> None:
            if ex.k != state["k"]:
                state["k"] = ex.k
                snapshot()
            w = ex.wiring[name]
            for dst, d_idx, src, where, col, stepped in plans[name]:
                if col is None:
                    dst[d_idx] = src[where]
                elif not stepped:
                    dst[d_idx] = ahead[where]
                else:
                    value = behind.get(col.start)
                    if value is None:  # the source has published y_{k+1} (earlier in the order)
                        value = behind[col.start] = coupled_value(scheme, history[: state["n"], col], src)
                    dst[d_idx] = value[where]
            w.write_inputs()  # as Execution.pull: the overrides win, then the inputs are written

        return pull


def _shifted(idx, offset: int):
    """An index (slice or array) into one source's outputs, as an index into the joint history."""
    if isinstance(idx, slice):
        return slice(idx.start + offset, idx.stop + offset)
    return np.asarray(idx) + offset


def make_coupling(name: str) -> Coupling:
    """The coupling named `name` (one of COUPLINGS); "zoh" is the master's own zero-order hold."""
    if name not in SCHEMES:
        raise ValueError(f"unknown coupling {name!r} (one of {', '.join(COUPLINGS)})")
    scheme = SCHEMES[name]
    return ZeroOrderHold() if scheme.order == 0 else Extrapolation(scheme)
