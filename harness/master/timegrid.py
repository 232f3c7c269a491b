"""The host's one time rule: where a time lies on the grid t_k = t0 + k*h of the base step h.

The master counts time with an integer k and computes t_k = t0 + k*h, but the times it is given
come from elsewhere: a stop time, an event time or an output interval typed in decimal
(0.3 s is not 3 * 0.1), a step-size hint, times another engine summed as t += h. Every
comparison of such a time with the grid goes through this module, with one tolerance: a time
counts as on grid point k when it is within `tolerance(k)` steps of t_k, i.e.

    max(STEP_TOLERANCE, RELATIVE_TOLERANCE * |k|) steps, at most MAX_TOLERANCE steps.

The step-relative part covers decimal spellings of grid times; the part growing with k covers
the rounding of a running sum, which grows with the number of additions (tests/master/
test_timegrid.py measures it up to 10^7 steps, from starts no later than a few seconds: a sum
started far from 0 rounds every addition to the coarser spacing of its large values); the cap
keeps neighbouring grid points apart.
"""

from __future__ import annotations

import math

#: a time within this many steps of a grid point is at it ...
STEP_TOLERANCE = 1e-6
#: ... or within this fraction of its distance from the start, in steps ...
RELATIVE_TOLERANCE = 1e-9
#: ... but never further than this many steps
MAX_TOLERANCE = 1e-2


def tolerance(steps: float) -> float:
    """The tolerance, in steps, at `steps` steps from the start."""
    return min(MAX_TOLERANCE, max(STEP_TOLERANCE, RELATIVE_TOLERANCE * abs(steps)))


def steps_from(start: float, t: float, step: float) -> float:
    """(t - start) / step: where t lies on the grid, in (fractional) steps."""
    return (t - start) / step


def grid_index(t: float, start: float, step: float) -> int | None:
    """k when t is on grid point k (within the tolerance), else None."""
    x = steps_from(start, t, step)
    if not math.isfinite(x):
        return None
    k = round(x)
    return int(k) if abs(x - k) <= tolerance(x) else None


def on_grid(t: float, start: float, step: float) -> bool:
    """t is a grid point (within the tolerance)."""
    return grid_index(t, start, step) is not None


def first_index_at_or_after(t: float, start: float, step: float) -> int:
    """The first k with t_k at or after t (a t on the grid gives its own k)."""
    x = steps_from(start, t, step)
    return math.ceil(x - tolerance(x))


def n_steps(start: float, stop: float, step: float) -> int:
    """The number of base steps from start to reach stop: its grid index when stop is on the grid,
    else the steps to the first grid point after it."""
    return first_index_at_or_after(stop, start, step)


def whole_steps(duration: float, step: float) -> int | None:
    """duration / step when that is a whole number of at least one (within the tolerance), else None
    (an output interval, a step-size hint)."""
    k = grid_index(duration, 0.0, step)
    return k if k is not None and k >= 1 else None


def exceeds(duration: float, limit: float, step: float) -> bool:
    """`duration` is longer than `limit` by more than the tolerance (in steps of `step`)."""
    x = steps_from(limit, duration, step)
    return x > tolerance(limit / step)
