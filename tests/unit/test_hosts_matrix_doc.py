"""docs/HOSTS.md's second-installation matrix is the rendering of the saved measurement."""

from __future__ import annotations

import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent.parent
sys.path.insert(0, str(REPO / "bench"))
import second_installation as si  # noqa: E402


def test_the_hosts_doc_shows_the_saved_matrix() -> None:
    data = json.loads(si.DEFAULT_JSON.read_text())
    assert si.doc_section(si.HOSTS_DOC.read_text()) == si.markdown(data), (
        "docs/HOSTS.md is out of date: python bench/second_installation.py --update-docs"
    )


def test_the_matrix_covers_the_three_versions_and_the_refusals() -> None:
    data = json.loads(si.DEFAULT_JSON.read_text())
    assert [row["interpreter"].split()[1][:4] for row in data["matrix"]] == ["3.11", "3.12", "3.13"]
    assert set(data["refusals"]) == {"no numpy", "numpy 1.19.0", "no Python at all"}
    assert all(r.startswith("exit 5: ") for r in data["refusals"].values())
