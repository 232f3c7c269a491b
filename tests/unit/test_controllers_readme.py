"""The controller design README shows its open-loop plot."""

from pathlib import Path

README = Path(__file__).resolve().parents[2] / "fmus" / "controllers" / "design" / "README.md"


def test_readme_plot_exists():
    assert (README.parent / "open_loop_response.png").stat().st_size > 10_000
