"""Input couplings (harness.coupling) on mock components: exactness on polynomials, limiting across
jumps, and the convergence order of a co-simulated linear ODE against its analytic solution."""

from __future__ import annotations

import math

import numpy as np
import pytest
from master_mocks import MockSlave

from harness.coupling import SCHEMES, average_weights, coupled_value, make_coupling, resolve_coupling
from harness.master import Connection, Execution, GaussSeidel, Jacobi, ZeroOrderHold


def test_weights_are_the_adams_coefficients():
    # textbook Adams-Bashforth (extrapolation) and Adams-Moulton (interpolation) coefficients
    assert average_weights((0,)) == (1.0,)
    assert np.allclose(average_weights((0, -1)), (3 / 2, -1 / 2))
    assert np.allclose(average_weights((0, -1, -2)), (23 / 12, -16 / 12, 5 / 12))
    assert np.allclose(average_weights((1, 0)), (1 / 2, 1 / 2))
    assert np.allclose(average_weights((1, 0, -1)), (5 / 12, 8 / 12, -1 / 12))


@pytest.mark.parametrize("name", [n for n in SCHEMES if n != "zoh"])
def test_a_polynomial_of_the_order_has_its_exact_step_average(name):
    scheme = SCHEMES[name]
    coef = np.array([0.3, -1.7, 2.9])[: scheme.order + 1]

    def y(t):
        return np.array([sum(c * t**p for p, c in enumerate(coef))])

    def mean(t0, t1):  # the integral of the polynomial over the step, divided by its length
        return sum(c * (t1 ** (p + 1) - t0 ** (p + 1)) / (p + 1) for p, c in enumerate(coef)) / (t1 - t0)

    h, k = 0.05, 10  # fine enough that the limited variants see no jump
    hist = [y(h * (k - i)) for i in range(4)]
    assert coupled_value(scheme, hist, None)[0] == pytest.approx(mean(k * h, (k + 1) * h), rel=1e-12)
    live = y((k + 1) * h)
    behind = live[0] if scheme.stepped_end else mean(k * h, (k + 1) * h)  # -ahead: the newest value
    assert coupled_value(scheme, hist, live)[0] == pytest.approx(behind, rel=1e-12)
    const = [np.array([4.5])] * 4
    assert coupled_value(scheme, const, None)[0] == 4.5
    assert coupled_value(scheme, const, const[0])[0] == 4.5


def test_limited_holds_across_a_jump_the_plain_one_overshoots():
    before, after = np.array([0.0]), np.array([2.0])
    hist = [after, before, before]  # the source jumped at t_k
    assert coupled_value(SCHEMES["midpoint"], hist, None)[0] == pytest.approx(3.0)
    assert coupled_value(SCHEMES["midpoint-limited"], hist, None)[0] == 2.0
    ramp = [np.array([3.0]), np.array([2.0]), np.array([1.0])]
    assert coupled_value(SCHEMES["midpoint-limited"], ramp, None)[0] == pytest.approx(3.5)


def _ramp_source(log):
    """y = 1 + 2 t, published at the end of each step (from the step's end time)."""

    def step(v, s, t, h):
        s["t"] = t + h

    return MockSlave("src", outputs={"y": ()}, output_fn=lambda v, s: {"y": 1.0 + 2.0 * s["t"]},
                     step_fn=step, state={"t": 0.0}, log=log)


def _sink(log):
    """Records the input it steps on."""

    def step(v, s, t, h):
        s["seen"].append((t, v["u"]))

    return MockSlave("sink", inputs={"u": 0.0}, outputs={"y": ()}, output_fn=lambda v, s: {"y": 0.0},
                     step_fn=step, state={"seen": []}, log=log)


@pytest.mark.parametrize("algorithm", [Jacobi, GaussSeidel])
def test_a_ramp_source_is_seen_at_the_middle_of_each_step(algorithm):
    log: list = []
    src, sink = _ramp_source(log), _sink(log)
    h = 0.1
    ex = Execution([src, sink], [Connection("src", "y", "sink", "u")], h, 0.0,
                   algorithm(make_coupling("midpoint")))
    ex.initialize(1.0)
    ex.run(10)
    seen = sink.state["seen"]
    # Jacobi extrapolates (exact from the second step on); Gauss-Seidel averages y_k and y_{k+1}
    first = 1 if algorithm is Jacobi else 0
    for t, u in seen[first:]:
        assert u == pytest.approx(1.0 + 2.0 * (t + h / 2), abs=1e-12)


def _oscillator(algorithm, coupling: str, h: float, stop: float = 2.0) -> float:
    """a' = b, b' = -a (a(0) = 1, b(0) = 0) split into two components, each integrating its state
    exactly for its constant input: the only error is the coupling's. Returns |a(stop) - cos(stop)|."""

    def integrate(sign):
        def step(v, s, t, dt):
            s["x"] += sign * dt * v["u"]
        return step

    a = MockSlave("a", inputs={"u": 0.0}, outputs={"y": ()}, output_fn=lambda v, s: {"y": s["x"]},
                  step_fn=integrate(1.0), state={"x": 1.0})
    b = MockSlave("b", inputs={"u": 0.0}, outputs={"y": ()}, output_fn=lambda v, s: {"y": s["x"]},
                  step_fn=integrate(-1.0), state={"x": 0.0})
    conns = [Connection("b", "y", "a", "u"), Connection("a", "y", "b", "u")]
    coupling = ZeroOrderHold() if coupling == "zoh" else make_coupling(coupling)
    ex = Execution([a, b], conns, h, 0.0, algorithm(coupling))
    ex.initialize(stop)
    ex.run(round(stop / h))
    return abs(a.state["x"] - math.cos(stop))


@pytest.mark.parametrize("algorithm", [Jacobi, GaussSeidel])
@pytest.mark.parametrize(("coupling", "order"), [("zoh", 1), ("midpoint", 2), ("quadratic", 2)])
def test_convergence_order_of_a_coupled_linear_ode(algorithm, coupling, order):
    errors = [_oscillator(algorithm, coupling, h) for h in (0.02, 0.01, 0.005)]
    rates = [math.log2(e0 / e1) for e0, e1 in zip(errors, errors[1:], strict=False)]
    assert all(abs(r - order) < 0.25 for r in rates) or (order == 2 and coupling == "quadratic"
                                                          and all(r > order - 0.25 for r in rates)), rates


def test_quadratic_beats_midpoint_beats_zoh_on_the_ode():
    for algorithm in (Jacobi, GaussSeidel):
        e = {c: _oscillator(algorithm, c, 0.01) for c in ("zoh", "midpoint", "quadratic")}
        assert e["quadratic"] < e["midpoint"] < e["zoh"] / 10, e


def test_links_from_a_decimated_component_keep_the_hold():
    seen = {}
    for name in ("zoh", "midpoint"):
        log: list = []
        src, sink = _ramp_source(log), _sink(log)
        coupling = ZeroOrderHold() if name == "zoh" else make_coupling(name)
        ex = Execution([src, sink], [Connection("src", "y", "sink", "u")], 0.1, 0.0, Jacobi(coupling),
                       decimation={"src": 2})
        ex.initialize(1.0)
        ex.run(10)
        seen[name] = sink.state["seen"]
    assert seen["midpoint"] == seen["zoh"]


def test_an_unknown_coupling_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown coupling 'cubic'"):
        make_coupling("cubic")
    assert isinstance(make_coupling("zoh"), ZeroOrderHold)


def test_auto_is_the_midpoint_for_both_algorithms():
    assert resolve_coupling("auto", "gauss-seidel") == "midpoint"
    assert resolve_coupling("auto", "jacobi") == "midpoint"
    assert resolve_coupling("quadratic", "jacobi") == "quadratic"
    with pytest.raises(ValueError, match="no automatic coupling"):
        resolve_coupling("auto", "newton")


def test_gauss_seidel_averages_of_stepped_sources_are_coupled_value_bit_for_bit():
    """The stepped-source average computed into ready buffers (harness.coupling, two weights) is the
    general formula's value to the bit, signed zeros and magnitudes included."""
    values = [0.0, -0.0, 1e300, -1e300, 3.0, -0.0, 5e-324, 2.5, -7.25, 1e-300]
    log: list = []

    def step(v, s, t, h):
        s["i"] += 1

    src = MockSlave("src", outputs={"y": ()}, output_fn=lambda v, s: {"y": values[s["i"] % len(values)]},
                    step_fn=step, state={"i": 0}, log=log)
    sink = _sink(log)
    ex = Execution([src, sink], [Connection("src", "y", "sink", "u")], 0.1, 0.0,
                   GaussSeidel(make_coupling("midpoint")))
    ex.initialize(1.0)
    ex.run(len(values) - 1)
    seen = [u for _t, u in sink.state["seen"]]
    for k, u in enumerate(seen):
        hist = [np.array([values[k]])]
        expected = coupled_value(SCHEMES["midpoint"], hist, np.array([values[k + 1]]))[0]
        bits = np.array([u, expected]).view(np.int64)
        assert bits[0] == bits[1], (k, u, expected)
