"""The layering rules, checked on the source (an AST scan of every import, also inside functions):
`fmus/` imports nothing from `harness`, `buildtools` or `studies`; inside `fmus/` only the FMI
adapters (`*_fmu.py`) and `fmus/common/slave.py` import pythonfmu; the master imports no build
tooling."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FMUS = ROOT / "fmus"


def imported_packages(path: Path) -> set[str]:
    """The top-level package of every absolute import in `path`."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute | ast.Name)
            and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            found.add(node.args[0].value.split(".")[0])
    return found


def test_the_scan_sees_every_kind_of_import(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(
        "import os.path\nfrom harness.master import X\nfrom . import y\n"
        "def f():\n    import pythonfmu.enums\n    importlib.import_module('studies.compare')\n"
    )
    assert imported_packages(src) == {"os", "harness", "pythonfmu", "studies"}


@pytest.mark.parametrize("path", sorted(FMUS.rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT)))
def test_fmus_import_nothing_from_the_master_the_build_tools_or_the_studies(path):
    assert not imported_packages(path) & {"harness", "buildtools", "studies"}


def test_only_the_adapters_and_slave_py_import_pythonfmu():
    offenders = [
        str(p.relative_to(ROOT))
        for p in sorted(FMUS.rglob("*.py"))
        if "pythonfmu" in imported_packages(p)
        and not p.name.endswith("_fmu.py")
        and p != FMUS / "common" / "slave.py"
    ]
    assert offenders == []


def test_the_master_imports_no_build_tooling_and_no_study():
    offenders = [
        str(p.relative_to(ROOT))
        for folder in ("harness/master", "harness/ssp")
        for p in sorted((ROOT / folder).rglob("*.py"))
        if imported_packages(p) & {"buildtools", "studies"}
    ]
    assert offenders == []
