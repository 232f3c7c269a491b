"""Gravity feed-forward estimator of the force scheme (pure, no FMI).

The paper: "the mechanism in the beginning of the move can estimate the weight of the top member and
then use this information in the feedforward term". While the platform holds still before the move,
the wrench that the limbs apply to the top member, w = H F_meas (base frame, moments about the CoM),
is the load they carry: the weight of the top member plus the share of the upper limb parts that the
actuators carry. `GravityEstimator` averages w over the samples with t_start <= t <= t_end, each
weighted by the communication step it starts (relative to the first sample's step: at a constant
step every weight is exactly 1, the plain mean; with variable steps the time average by the
rectangle rule, so the estimate does not depend on how densely a master sampled); after the
window (t > t_end) the estimate is frozen and returned as w_ff, and the controller adds the limb
forces F_ff = H^-1 w_ff at the current pose. Before and during the window w_ff = 0 (the controller
holds the platform with its PD law alone). Times are compared by `fmus.common.time_rule` (a sample
within 1 ns of an edge is inside), so a master that sums t += h takes the same samples as one that
computes t0 + k*h.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fmus.common.errors import ModelError
from fmus.common.time_rule import past, within


@dataclass(frozen=True)
class EstimationWindow:
    """The averaging window [t_start, t_end] (s) of the weight estimate."""

    t_start: float
    t_end: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.t_start) and math.isfinite(self.t_end)):
            raise ModelError(
                f"gravity feed-forward: t_ff_start, t_ff_end must be finite ({self.t_start}, {self.t_end})"
            )
        if self.t_end < self.t_start:
            raise ModelError(
                f"gravity feed-forward: t_ff_end ({self.t_end}) is before t_ff_start ({self.t_start})"
            )


@dataclass
class GravityEstimator:
    """State of the estimate: running weighted sum of the sampled wrenches, their count, the sum of
    their weights and the step that is the unit of the weights (the first sample's)."""

    window: EstimationWindow
    wrench_sum: np.ndarray = field(default_factory=lambda: np.zeros(6))
    samples: int = 0
    weight_sum: float = 0.0
    unit_step: float = 0.0

    @property
    def estimate(self) -> np.ndarray | None:
        """Mean sampled wrench (N, N m), or None before the first sample."""
        return None if self.samples == 0 else self.wrench_sum / self.weight_sum

    def feedforward(self, t: float) -> np.ndarray:
        """The feed-forward wrench w_ff at time t from the samples taken so far; takes no sample."""
        if not past(t, self.window.t_end):
            return np.zeros(6)
        if self.samples == 0:
            raise ModelError(
                f"gravity feed-forward: no sample fell in the estimation window [t_ff_start, t_ff_end] = "
                f"[{self.window.t_start}, {self.window.t_end}] s (communication step too long?)"
            )
        return self.wrench_sum / self.weight_sum

    def takes_sample(self, t: float) -> bool:
        """t lies inside the estimation window: `update` at t would take a sample."""
        return within(t, self.window.t_start, self.window.t_end)

    def add(self, wrench_measured: np.ndarray, step: float | None = None) -> None:
        """Take one sample of the measured wrench (the caller checked `takes_sample`), weighted by
        the communication `step` it starts over the first sample's (None: weight 1)."""
        weight = 1.0
        if step is not None and step > 0:
            if self.unit_step == 0.0:
                self.unit_step = step
            weight = step / self.unit_step
        self.wrench_sum = self.wrench_sum + np.asarray(wrench_measured, dtype=float) * weight
        self.weight_sum += weight
        self.samples += 1

    def update(self, t: float, wrench_measured: np.ndarray, step: float | None = None) -> np.ndarray:
        """Take the sample of time t (if inside the window; weighted by `step`, see `add`) and return
        the feed-forward wrench w_ff."""
        if self.takes_sample(t):
            self.add(wrench_measured, step)
        return self.feedforward(t)
