"""The one rule for comparing a communication time with a time edge (pure, no FMI).

A master that computes its times as t0 + k*h (as `harness` and libcosim do) and one that sums
t += h (as Ecos does) hand an FMU times that differ by rounding: after 1e4 steps of 1e-4 s the sum
is off by ~1e-13 s, and either may land a hair before an edge such as 0.1 that it means to reach
(0.09 + 0.01 = 0.09999999999999999). Every time comparison in `fmus` therefore goes through these
functions: a time within `tolerance(edge)` of an edge counts as being at the edge.

The tolerance is 1 ns, relative (1e-9 |edge|) beyond 1 s: far above the rounding of either way of
counting time, far below any communication step the models are run with.
"""

from __future__ import annotations

TIME_TOLERANCE = 1e-9  # s below 1 s; relative beyond


def tolerance(edge: float) -> float:
    """How close (s) a time must be to `edge` to count as at it."""
    return TIME_TOLERANCE * max(1.0, abs(edge))


def reached(t: float, edge: float) -> bool:
    """t is at or after `edge` (within the tolerance)."""
    return t >= edge - tolerance(edge)


def past(t: float, edge: float) -> bool:
    """t is after `edge` by more than the tolerance."""
    return t > edge + tolerance(edge)


def within(t: float, start: float, end: float) -> bool:
    """t lies in the closed window [start, end], each edge with the tolerance."""
    return reached(t, start) and not past(t, end)
