"""buildtools/requirements.py: the packages an FMU's bundled code imports at run time, and the
requirements.txt line format that fmi2Instantiate (resources/fmi2_boot.py) reads back."""

from __future__ import annotations

import sys

import numpy
import pytest

from buildtools.requirements import (
    Requirement,
    parse_requirements,
    requirements,
    requirements_text,
    runtime_imports,
)
from fmus.export.fmi2_boot import _at_least


def _sources(**files: str) -> dict[str, bytes]:
    return {name.replace("__", "/") + ".py": text.encode() for name, text in files.items()}


def test_imports_are_followed_through_the_bundled_modules_only_from_the_slave() -> None:
    resources = _sources(
        slave="import os\nfrom fmus.a import helper\n",
        fmus____init__="",
        fmus__a="import numpy as np\n\ndef f():\n    from scipy.linalg import expm\n    return expm\n",
        fmus__helper="import json\n",
        fmus__unused="import matplotlib\n",  # bundled, never imported by the slave: not needed
        pythonfmu__builder="import yaml\n",
    )
    assert runtime_imports(resources, "slave") == {"numpy": "fmus/a.py", "scipy": "fmus/a.py"}


def test_optional_and_type_checking_imports_are_not_required() -> None:
    resources = _sources(slave="\n".join([
        "from typing import TYPE_CHECKING",
        "try:",
        "    import numba",
        "except ImportError:",
        "    numba = None",
        "try:",
        "    import llvmlite",
        "except (ValueError, Exception):",
        "    pass",
        "try:",
        "    import needed_anyway",
        "except KeyError:",
        "    pass",
        "if TYPE_CHECKING:",
        "    import pandas",
        "else:",
        "    import numpy",
    ]))
    assert sorted(runtime_imports(resources, "slave")) == ["needed_anyway", "numpy"]


def test_each_requirement_names_its_distribution_minimum_and_tested_version() -> None:
    found = requirements(_sources(slave="import numpy\n"), "slave", "X.fmu")
    assert found == [Requirement("numpy", "numpy", "1.26", numpy.__version__)]  # pyproject: numpy>=1.26
    text = requirements_text(found)
    assert f"numpy>=1.26  # tested {numpy.__version__}; imported as numpy\n" in text
    assert parse_requirements(text) == found


def test_an_import_of_a_package_not_installed_here_is_refused_naming_the_file() -> None:
    with pytest.raises(Exception, match="fmus/a.py imports no_such_package_xyz, which is not installed"):
        requirements(_sources(slave="from fmus.a import g\n", fmus__a="import no_such_package_xyz\n"),
                     "slave", "X.fmu")


@pytest.mark.parametrize(("installed", "minimum", "ok"), [
    ("2.4.6", "1.26", True), ("1.26.0", "1.26", True), ("1.25.2", "1.26", False), ("1.3", "1.26", False),
    ("2.0.0rc1", "2.0", True), ("10.0", "9.9.9", True),
])
def test_version_comparison(installed: str, minimum: str, ok: bool) -> None:
    assert _at_least(installed, minimum) is ok


def test_the_stdlib_is_never_a_requirement() -> None:
    names = sorted(n for n in sys.stdlib_module_names if n.isidentifier() and not n.startswith("_"))[:200]
    resources = _sources(slave="".join(f"import {n}\n" for n in names))
    assert runtime_imports(resources, "slave") == {}


def _fmu_folder(root, name: str, *lines: str):
    folder = root / name
    (folder / "resources").mkdir(parents=True)
    (folder / "resources" / "requirements.txt").write_text("# header\n" + "".join(f"{ln}\n" for ln in lines))
    return folder


def test_deploy_merges_the_fmus_requirements(tmp_path) -> None:
    from harness.deploy import merged_specs

    a = _fmu_folder(tmp_path, "A", "numpy>=1.26  # tested 2.4.6; imported as numpy")
    b = _fmu_folder(tmp_path, "B", "numpy>=2.0  # tested 2.4.6; imported as numpy",
                    "scipy>=1.11  # tested 1.17.1; imported as scipy")
    assert merged_specs([a, b], tested=False) == ["numpy>=2.0", "scipy>=1.11"]
    assert merged_specs([a, b], tested=True) == ["numpy==2.4.6", "scipy==1.17.1"]


def test_deploy_refuses_two_tested_versions_of_one_package(tmp_path) -> None:
    from harness.deploy import merged_specs
    from harness.errors import HarnessError

    a = _fmu_folder(tmp_path, "A", "numpy>=1.26  # tested 2.4.6; imported as numpy")
    b = _fmu_folder(tmp_path, "B", "numpy>=1.26  # tested 2.5.0; imported as numpy")
    with pytest.raises(HarnessError, match="numpy was tested at 2.5.0 here and at 2.4.6"):
        merged_specs([a, b], tested=True)
    assert merged_specs([a, b], tested=False) == ["numpy>=1.26"]


def test_an_unreadable_requirements_line_is_an_error_naming_the_file(tmp_path) -> None:
    from harness.deploy import merged_specs
    from harness.errors import HarnessError

    bad = _fmu_folder(tmp_path, "A", "numpy<3")
    with pytest.raises(HarnessError, match="unreadable line 'numpy<3'"):
        merged_specs([bad], tested=False)
