"""The paper's two figures and its tuning rule, as the calibration studies use them.

The targets (the paper's settling times, the tolerance, the move), the rule as the linear analysis
sees it (`linear_rule`: proposal, gain margin, last linearly stable rung, linear z response there)
and the bookkeeping of one parameter point on its way through the co-simulated rule (`Candidate`).
Read by studies/calibration.py (calibrated on the rate figure) and studies/joint_calibration.py (on
both figures).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmus.common.parameters import PlatformParameters
from fmus.common.schemes import Scheme
from fmus.controllers.design.linear_analysis import (
    LinearModel,
    gain_margin,
    linear_model,
    propose_force_gains,
    propose_rate_gains,
    scaled_gains,
    step_response,
)
from fmus.controllers.force_controller.force_control import ForceGains
from fmus.controllers.rate_controller.rate_control import RateGains
from harness.metrics import StepMetrics, step_metrics
from studies.tuning import LADDER, edge_rung

TARGET = 0.122  # s: the paper's rate scheme, "The final position is obtained in 0.122s"
TOLERANCE = 0.10
PAPER_FORCE = 0.058  # s: "The final z-position is reached in 0.058s"
PAPER_IMPROVEMENT = 0.53
STEP = 2e-3  # m: the paper's move in z
RATE_KV_RATIOS = np.array([0.0, 1e-4, 1e-3, 1e-2])  # kv / kp grid of the rate proposal
FORCE_ZETA, FORCE_ZETA_MIN = 0.7, 0.2  # as the shipped force proposal (fmus/controllers/design/gains.py)
#: co-simulated runs: stop time (s) and the stability-check window (s) per scheme
RUNS = {"rate": ("step_rate", 0.7, 0.2), "force": ("step_force", 0.4, 0.1),
        "force_ff": ("step_force_ff", 0.4, 0.1)}
READINGS = ("settling_time", "settling_time_5", "time_to_98")


# --------------------------------------------------------------------------- the linear rule
@dataclass(frozen=True)
class LinearRule:
    """The paper's rule as the linear analysis sees it, and the linear z response at its rung."""

    proposal: RateGains | ForceGains
    margin: float  # linear gain margin of the proposal
    rung: int  # last linearly stable rung: gains = proposal x sqrt(2)^rung
    response: StepMetrics  # linear z step response at that rung

    @property
    def gains(self) -> RateGains | ForceGains:
        return scaled_gains(self.proposal, LADDER**self.rung)


def _rate_proposal(model: LinearModel) -> RateGains:
    return propose_rate_gains(model, kv_ratio_grid=RATE_KV_RATIOS).gains


def _force_proposal(model: LinearModel) -> ForceGains:
    return propose_force_gains(model, zeta=FORCE_ZETA, zeta_min=FORCE_ZETA_MIN).gains


#: each scheme's gain proposal (the paper's rule) with the settings above
PROPOSAL_OF = {Scheme.RATE: _rate_proposal, Scheme.FORCE: _force_proposal}


def linear_rule(p: PlatformParameters, scheme: Scheme | str, t_end: float = 1.5) -> LinearRule:
    """Proposal, gain margin, last stable rung and the linear z step response there."""
    model = linear_model(params=p)
    prop = PROPOSAL_OF[Scheme.parse(scheme)](model)
    margin = gain_margin(model, scheme, prop)
    rung = edge_rung(margin)
    response = step_response(model, scheme, scaled_gains(prop, LADDER**rung), np.array([0, 0, STEP, 0, 0, 0]),
                             np.linspace(0.0, t_end, 3001))
    z0 = p.nominal_pose[2]
    return LinearRule(prop, margin, rung, step_metrics(response.t, z0 + response.q[:, 2], 0.0, z0, z0 + STEP))


@dataclass
class Candidate:
    """One parameter point on its way through the co-simulated rule."""

    label: str
    point: dict[str, float]
    proposal: RateGains | ForceGains | None = None
    linear_rung: int = 0
    linear_time: float = math.nan
    tested: dict[int, float] | None = None  # rung -> co-simulated growth ratio (inf: failed run)
    rows: dict[int, dict[str, str]] | None = None

    def stable(self, k: int) -> bool:
        """Rung k decayed in the co-simulation: the platform's speed fell over the last two windows
        and z settled (a run that saturates into a bounded oscillation or drifts off is not stable)."""
        return self.tested[k] < 1.0 and math.isfinite(_f(self.rows.get(k), "settling_time"))

    def chosen(self) -> int | None:
        """The rule's rung: the one below the lowest unstable rung, once both were co-simulated."""
        tested = self.tested or {}
        unstable = [k for k in tested if not self.stable(k)]
        if not unstable:
            return None
        k = min(unstable) - 1
        return k if k in tested else None

    def next_rungs(self) -> list[int]:
        tested = self.tested or {}
        if not tested:
            return [self.linear_rung, self.linear_rung + 1]
        unstable = [k for k in tested if not self.stable(k)]
        if not unstable:
            return [max(tested) + 1]
        k = min(unstable) - 1
        return [] if k in tested or k < 0 else [k]


def _f(row: dict[str, str] | None, name: str) -> float:
    try:
        return float(row[name]) if row else math.nan
    except (TypeError, ValueError, KeyError):
        return math.nan
