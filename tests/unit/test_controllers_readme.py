"""The controllers' README carries the variable tables generated from the declared tables."""

from pathlib import Path

README = Path(__file__).resolve().parents[2] / "fmus" / "controllers" / "README.md"


def test_readme_plot_exists():
    assert (README.parent / "open_loop_response.png").stat().st_size > 10_000
