"""The README's adaptive-step table is the one studies.adaptive_steps renders from the saved JSON."""

from __future__ import annotations

import math

from studies.adaptive_steps import (
    BEGIN,
    DEFAULT_JSON,
    END,
    REPO,
    StepRun,
    load,
    markdown,
    verdicts,
    with_table,
)


def test_the_readme_table_is_the_rendering_of_the_saved_json():
    rows = load(REPO / DEFAULT_JSON)
    text = (REPO / "README.md").read_text(encoding="utf-8")
    assert with_table(text, markdown(rows), str(DEFAULT_JSON)) == text
    assert BEGIN.format(source=DEFAULT_JSON) in text and END in text


def _run(mode, value, err, steps):
    nan = math.nan
    return StepRun("s", "jacobi", mode, value, 0.3, err, steps, 0, steps, value, value, 1.0, nan, nan)


def test_the_verdict_takes_the_fewest_steps_within_the_rule():
    rows = [_run("fixed", 1e-3, 30e-6, 300), _run("fixed", 5e-4, 8e-6, 600), _run("defect", 1e-2, 5e-6, 200),
            _run("defect", 3e-2, 25e-6, 100)]
    (v,) = verdicts(rows)
    assert v["fixed"].accepted == 600 and v["adaptive"]["defect"].accepted == 200
