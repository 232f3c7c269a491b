"""The adaptive master's time grid, step controller and no-sliver rule (harness.master.step_control),
and the archives' known time events (harness.time_events)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest

from harness.master.step_control import QUANTA_PER_STEP, StepController, StepGrid, next_quanta

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("h", [1e-4, 2e-4, 5e-4, 1e-3, 0.01, 1 / 3])
def test_the_grid_at_the_first_step_is_the_fixed_step_grid_bit_for_bit(h):
    grid = StepGrid.for_first_step(0.0, h)
    for k in (0, 1, 7, 200, 4000, 123457):
        assert grid.time(k * QUANTA_PER_STEP) == 0.0 + k * h
    assert grid.quanta_of(h) == QUANTA_PER_STEP and grid.quanta_at_or_after(200 * h) == 200 * QUANTA_PER_STEP


def test_no_sliver_step_before_a_time_that_must_be_hit():
    assert next_quanta(100, 40, 10) == 40  # the rest fits
    assert next_quanta(100, 150, 10) == 75  # half the way, not 100 + a sliver of 50
    assert next_quanta(100, 1000, 10) == 100
    assert next_quanta(100, 101, 10) == 51


def test_the_controller_shrinks_on_rejection_grows_within_its_limit_and_not_right_after_a_rejection():
    c = StepController(pi=False)
    assert c.factor(1e-12, True) == c.grow
    assert c.factor(float("inf"), False) == c.shrink
    assert c.factor(4.0, False) == pytest.approx(0.8 * 4.0**-0.5)  # order 2: err^(-1/2)
    assert c.factor(0.01, True) == 1.0  # accepted after a rejection: no growth
    assert c.factor(0.5, True) == pytest.approx(0.8 * 0.5**-0.5)
    pi = StepController(pi=True, order=1.0)
    assert pi.factor(0.5, True) == pytest.approx(0.8 * 0.5**-0.7 * 1.0**0.4)


@pytest.mark.parametrize(("name", "expected"), [("step_force", (0.1,)), ("step_force_ff", (0.03, 0.08, 0.1))])
def test_the_known_time_events_of_the_archives(name, expected):
    from harness.run import RunOptions, prepare
    from harness.time_events import archive_events

    archive = REPO / "build" / "ssp" / f"{name}.ssp"
    if not archive.exists():
        pytest.skip(f"{archive} not built")
    with tempfile.TemporaryDirectory() as tmp:
        prep = prepare(archive, Path(tmp), RunOptions())
        assert archive_events(prep) == pytest.approx(expected)
        later = archive_events(prep, extra=[("setpoint", "t_start", 0.2)])
        assert 0.2 in later and 0.1 not in later
