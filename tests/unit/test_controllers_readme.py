"""The controllers' README carries the variable tables generated from the declared tables."""

from pathlib import Path

import pytest

from fmus.common.variables import markdown_table
from fmus.controllers.tables import FORCE_CONTROLLER_VARIABLES, RATE_CONTROLLER_VARIABLES, SETPOINT_VARIABLES

README = Path(__file__).resolve().parents[2] / "fmus" / "controllers" / "README.md"


@pytest.mark.parametrize(
    ("title", "table"),
    [
        ("Setpoint", SETPOINT_VARIABLES),
        ("RateController", RATE_CONTROLLER_VARIABLES),
        ("ForceController", FORCE_CONTROLLER_VARIABLES),
    ],
)
def test_readme_tables_match_the_declared_variables(title, table):
    assert f"### {title}\n\n" + markdown_table(table) in README.read_text()


def test_readme_plot_exists():
    assert (README.parent / "open_loop_response.png").stat().st_size > 10_000
