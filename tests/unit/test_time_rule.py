"""The one time-comparison rule (fmus.common.time_rule) against times counted both ways a master may
count them: t0 + k*h from an integer counter (harness, libcosim) and a running sum t += h (Ecos)."""

from decimal import Decimal
from itertools import accumulate

import numpy as np
import pytest

from fmus.common.time_rule import past, reached, tolerance, within
from fmus.controllers.force_controller.feedforward import EstimationWindow, GravityEstimator
from fmus.controllers.setpoint.setpoint import SINE, SMOOTH, SetpointParameters, pose_and_rates

N_STEPS = 10_000
STEPS = (1e-4, 1e-3, 5e-4)


def counted(h: float) -> list[float]:
    """t_k = 0 + k*h, k = 0..N_STEPS."""
    return [k * h for k in range(N_STEPS + 1)]


def summed(h: float) -> list[float]:
    """t_0 = 0, t_{k+1} = t_k + h (one rounding per addition, as a summing engine does)."""
    return list(accumulate([h] * N_STEPS, initial=0.0))


def edge_at(k: int, h: float) -> float:
    """The edge a user writes for step k: the double nearest the decimal k*h (e.g. 0.03, 0.08)."""
    return float(Decimal(k) * Decimal(repr(h)))


EDGE_STEPS = (1, 7, 300, 800, 999, 1000, 4321, 5000, 9999)


@pytest.mark.parametrize("times", [counted, summed], ids=["t0+k*h", "t+=h"])
@pytest.mark.parametrize("h", STEPS)
def test_each_edge_is_reached_at_its_own_step_on_both_sides(times, h):
    t = times(h)
    for k in EDGE_STEPS:
        edge = edge_at(k, h)
        assert not reached(t[k - 1], edge) and reached(t[k], edge) and reached(t[k + 1], edge), (k, edge)
        assert not past(t[k], edge) and past(t[k + 1], edge), (k, edge)
        assert not past(t[k - 1], edge)


@pytest.mark.parametrize("h", STEPS)
def test_window_counts_the_same_samples_both_ways(h):
    k0, k1 = 300, 800  # the window [k0 h, k1 h]: k1 - k0 + 1 samples
    start, end = edge_at(k0, h), edge_at(k1, h)
    for t in (counted(h), summed(h)):
        assert sum(within(tk, start, end) for tk in t) == k1 - k0 + 1


def test_the_plain_comparison_would_miss_edges_of_a_running_sum():
    """Why the rule exists: without the tolerance, summed times fall on the wrong side of edges."""
    misses = 0
    for h in STEPS:
        t = summed(h)
        for k in EDGE_STEPS:
            edge = edge_at(k, h)
            misses += (t[k] >= edge) != reached(t[k], edge)
    assert misses > 0
    h = 1e-4  # the scenario's window 0.03 .. 0.08 s: 499 plain samples of the running sum, not 501
    assert sum(0.03 <= tk <= 0.08 for tk in summed(h)) == 499
    assert sum(within(tk, 0.03, 0.08) for tk in summed(h)) == 501


def test_tolerance_is_below_every_step_and_above_the_rounding():
    for edge in (0.0, 0.1, 2.5, 10.0, 1e4):
        tol = tolerance(edge)
        assert tol <= 1e-9 * max(1.0, edge)
        assert tol > 1e6 * np.spacing(max(edge, 1.0))  # a running sum of 1e4 steps stays well inside


@pytest.mark.parametrize("times", [counted, summed], ids=["t0+k*h", "t+=h"])
def test_gravity_estimator_takes_every_window_sample(times):
    est = GravityEstimator(EstimationWindow(0.03, 0.08))
    wrench = np.array([0.0, 0.0, 2822.0, 0.0, 0.0, 0.0])
    for tk in times(1e-4)[:1000]:
        w_ff = est.update(tk, wrench)
        assert est.feedforward(tk).tolist() == w_ff.tolist()  # the look at t agrees with the sample at t
    assert est.samples == 501
    assert w_ff.tolist() == wrench.tolist()


@pytest.mark.parametrize("times", [counted, summed], ids=["t0+k*h", "t+=h"])
def test_setpoint_profiles_switch_at_the_communication_point_of_their_edge(times):
    t = times(1e-3)
    k0 = 100  # t_start = 0.1 s
    step = SetpointParameters()
    smooth = SetpointParameters(profile=SMOOTH, duration=0.05)  # ends at 0.15 s: step 150
    sine = SetpointParameters(profile=SINE, amplitude=(0.0, 0.0, 0.01, 0.0, 0.0, 0.0),
                              phase=(0.0, 0.0, 1.0, 0.0, 0.0, 0.0))  # jumps at t_start
    for params in (step, smooth, sine):
        before, at = pose_and_rates(params, t[k0 - 1])[0][2], pose_and_rates(params, t[k0])[0][2]
        assert before == params.pose_0[2]
        assert (at != before) == (params is not smooth)  # the quintic starts with zero slope
    assert pose_and_rates(smooth, t[150])[0][2] == 1.4 + 1.0 * (1.402 - 1.4)  # the end, exactly s = 1
    assert pose_and_rates(smooth, t[150])[1][2] == 0.0
    assert pose_and_rates(smooth, t[149])[0][2] < pose_and_rates(smooth, t[150])[0][2]


def test_gravity_estimator_weights_samples_by_their_step():
    """At a constant step the weights are exactly 1 (the plain mean, bit for bit); with variable
    steps the estimate is the rectangle-rule time average over the window, whatever the sampling."""
    window = EstimationWindow(0.0, 0.1)
    plain, weighted = GravityEstimator(window), GravityEstimator(window)
    rng = np.random.default_rng(1)
    for _ in range(50):
        w = rng.normal(size=6) * 1e3
        plain.add(w)
        weighted.add(w, 2e-3)
    assert weighted.estimate.tolist() == plain.estimate.tolist()
    # a wrench 1 over [0, 0.05) and 3 over [0.05, 0.1]: sampled densely in the first half (1e-3),
    # sparsely in the second (1e-2); the time average is 2, the plain mean of the samples 1.18
    est = GravityEstimator(window)
    t = 0.0
    while t < 0.1 - 1e-12:
        step = 1e-3 if t < 0.05 - 1e-12 else 1e-2
        est.update(t, np.full(6, 1.0 if t < 0.05 - 1e-12 else 3.0), step)
        t += step
    assert np.allclose(est.estimate, 2.0, rtol=0, atol=1e-9)
