"""The tuning procedure's bookkeeping (the co-simulated ladder itself runs from the command line)."""

import math

import pytest

from fmus.controllers.design.gains import DEFAULT_RATE_GAINS, RATE_TUNING_SCALE
from studies.tuning import MARGIN, Trial, base_margin, choose, proposal, scaled_sets


def test_the_ladder_starts_from_the_proposal_not_from_the_tuned_defaults():
    assert proposal("rate").kp * RATE_TUNING_SCALE == pytest.approx(DEFAULT_RATE_GAINS.kp)
    kp_set = scaled_sets("rate", RATE_TUNING_SCALE)[0]
    assert kp_set.startswith("controller.kp=")
    assert float(kp_set.split("=")[1]) == pytest.approx(DEFAULT_RATE_GAINS.kp)


def test_the_shipped_scale_keeps_the_required_margin():
    assert base_margin("rate") / RATE_TUNING_SCALE >= MARGIN
    assert base_margin("rate") / (RATE_TUNING_SCALE * math.sqrt(2)) < MARGIN  # the next rung would not


def test_choose_takes_the_fastest_admissible_trial():
    trials = [Trial("rate", 1.0, 3.0, 1.2, 0.0, True), Trial("rate", 1.4, 2.2, 0.8, 0.05, True),
              Trial("rate", 2.0, 1.5), Trial("rate", 1.2, 2.5, 0.5, 0.2, True)]
    assert choose(trials).scale == 1.4  # 1.2 settles faster but overshoots 20 %; 2.0 was not run
    assert choose([Trial("rate", 2.0, 1.5)]) is None
