"""Rewrite the variable tables at the end of fmus/controllers/README.md from the declared tables.

Run: .venv/bin/python -m fmus.controllers.readme_tables
"""

from __future__ import annotations

from pathlib import Path

from fmus.common.variables import markdown_table
from fmus.controllers.tables import FORCE_CONTROLLER_VARIABLES, RATE_CONTROLLER_VARIABLES, SETPOINT_VARIABLES

README = Path(__file__).with_name("README.md")
TABLES = (
    ("Setpoint", SETPOINT_VARIABLES),
    ("RateController", RATE_CONTROLLER_VARIABLES),
    ("ForceController", FORCE_CONTROLLER_VARIABLES),
)


def main(path: Path = README) -> Path:
    text = path.read_text()
    head = text[: text.index("## Variables")] + "## Variables\n"
    path.write_text(head + "".join(f"\n### {title}\n\n" + markdown_table(table) for title, table in TABLES))
    return path


if __name__ == "__main__":
    print(main())
