"""The host's one time rule (harness.master.timegrid) against times counted the ways engines count
them: t0 + k*h from an integer counter (harness, libcosim), a running sum t += h (Ecos, many
hand-written masters), and decimal spellings of grid times (a user's 0.3 s)."""

from __future__ import annotations

import math
from decimal import Decimal
from itertools import accumulate, repeat

import numpy as np
import pytest

from harness.master import timegrid
from harness.master.timegrid import (
    MAX_TOLERANCE,
    exceeds,
    first_index_at_or_after,
    grid_index,
    n_steps,
    on_grid,
    tolerance,
    whole_steps,
)

STEPS = (1e-5, 1e-4, 5e-4, 1e-3, 0.1)


def summed(h: float, n: int, start: float = 0.0) -> np.ndarray:
    """t_0 = start, t_{k+1} = t_k + h: one rounding per addition, as a summing engine does."""
    return np.fromiter(accumulate(repeat(h, n), initial=start), dtype=float, count=n + 1)


@pytest.mark.parametrize("h", STEPS)
@pytest.mark.parametrize("start", [0.0, 0.5, 3.0])
def test_every_summed_time_is_the_grid_point_it_counts(h, start):
    n = 200_000
    t = summed(h, n, start)
    ks = np.arange(0, n + 1, 997)
    assert [grid_index(float(x), start, h) for x in t[ks]] == ks.tolist()
    # and a start-time-relative integer count gives them too
    assert [grid_index(start + int(k) * h, start, h) for k in ks] == ks.tolist()


def test_the_rule_covers_the_drift_of_ten_million_additions(h=1e-4):
    """The rounding of t += h grows with the number of additions (about 2e-3 steps after 10^7):
    the part of the tolerance that grows with k covers it, the step-relative part alone would not."""
    n = 10_000_000
    t = summed(h, n)
    k = np.arange(n + 1)
    drift = np.abs((t - k * h) / h)
    assert drift.max() > 100 * timegrid.STEP_TOLERANCE  # the drift is real: a fixed tolerance fails
    worst = np.argsort(drift)[-200:]  # the points furthest off, and a sample of the rest
    for i in [*worst.tolist(), *range(0, n + 1, 9973)]:
        assert grid_index(float(t[i]), 0.0, h) == i
    last = float(t[-1])
    assert grid_index(last, 0.0, h) == n and n_steps(0.0, last, h) == n


def test_decimal_times_are_their_grid_points_and_between_points_are_not():
    for h in STEPS:
        for k in (1, 3, 7, 10, 300, 999, 1000, 4321, 10**5):
            typed = float(Decimal(k) * Decimal(repr(h)))  # what a user writes for t_k
            assert grid_index(typed, 0.0, h) == k
            assert n_steps(0.0, typed, h) == k
            assert first_index_at_or_after(typed, 0.0, h) == k
            assert grid_index(typed + 0.5 * h, 0.0, h) is None
            assert grid_index(typed + 1e-3 * h, 0.0, h) is None
            assert n_steps(0.0, typed + 0.25 * h, h) == k + 1  # off the grid: the next point
            assert first_index_at_or_after(typed - 0.25 * h, 0.0, h) == k
    assert grid_index(0.3, 0.0, 0.1) == 3 and 0.3 / 0.1 != 3  # the classic one


def test_the_tolerance_is_one_rule_and_never_joins_neighbouring_points():
    assert tolerance(0) == tolerance(10) == timegrid.STEP_TOLERANCE
    assert tolerance(1e7) == pytest.approx(1e-2) and tolerance(1e9) == MAX_TOLERANCE < 0.5
    assert tolerance(-5e6) == tolerance(5e6)
    for k in (10, 10**5, 10**8):
        h = 1e-3
        assert on_grid(k * h + 0.9 * tolerance(k) * h, 0.0, h)
        assert not on_grid(k * h + 1.5 * tolerance(k) * h, 0.0, h)


def test_whole_steps_and_exceeds():
    assert whole_steps(0.01, 1e-4) == 100
    assert whole_steps(1e-4, 1e-4) == 1
    assert whole_steps(0.015, 0.01) is None
    assert whole_steps(0.0, 0.01) is None and whole_steps(-0.02, 0.01) is None
    assert whole_steps(math.inf, 0.01) is None and whole_steps(math.nan, 0.01) is None
    assert not exceeds(1e-3, 10 * 1e-4, 1e-4)  # 10 x 1e-4 is 0.0010000000000000002
    assert exceeds(1.01e-3, 1e-3, 1e-4)
    assert not exceeds(0.3, 3 * 0.1, 0.1) and not exceeds(3 * 0.1, 0.3, 0.1)
