"""harness/README.md names only files that exist (a module renamed or removed must leave it too)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "harness" / "README.md"
#: where a name in the README may live: the repository, the harness, the master, the SSP reader,
#: the build tooling (its own table)
PLACES = (ROOT, ROOT / "harness", ROOT / "harness" / "master", ROOT / "harness" / "ssp", ROOT / "buildtools")


def named_files(text: str) -> set[str]:
    """Every `path.py` or `folder/` written in backticks."""
    names = set()
    for quoted in re.findall(r"`([^`\s]+)`", text):
        if re.fullmatch(r"[\w./-]+\.py|[\w./-]+/", quoted):
            names.add(quoted)
    return names


def test_every_file_the_harness_readme_names_exists():
    names = named_files(README.read_text(encoding="utf-8"))
    assert {"transfer.py", "timegrid.py", "plugins/stewart.py", "results.py"} <= names
    missing = sorted(n for n in names if not any((place / n).exists() for place in PLACES))
    assert missing == [], missing


def test_the_check_sees_a_missing_file():
    found = named_files("the `progress.py` bar and `harness/master/` and `x y`")
    assert found == {"progress.py", "harness/master/"}
    assert not any((place / "progress.py").exists() for place in PLACES)
