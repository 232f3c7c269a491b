"""buildtools/fmi_export.py: the archive an FMU build writes, and the import rewriting it relies on."""

from __future__ import annotations

import sys
import zipfile

import pytest
from host_support import BuiltFmu

from buildtools.fmi_export import bridge_includes, bridge_name, rewrite_imports
from harness.errors import HarnessError

NAMES = {"fmus": "fmus_abc", "pythonfmu": "pythonfmu_abc"}


def test_from_imports_are_rewritten_wherever_they_stand() -> None:
    source = "\n".join([
        "import os",
        "from fmus.common.slave import TableSlave",
        "from fmus import common",
        "import fmus.common.kinematics as kin",
        "from pythonfmu.enums import Fmi2Status",
        "from fmusx import other  # another package",
        "from . import sibling",
        "def f():",
        "    from fmus.hydraulics.actuator import derivatives",
        "    return derivatives",
    ])
    out = rewrite_imports(source, NAMES, "m.py").splitlines()
    assert out[1] == "from fmus_abc.common.slave import TableSlave"
    assert out[2] == "from fmus_abc import common"
    assert out[3] == "import fmus_abc.common.kinematics as kin"
    assert out[4] == "from pythonfmu_abc.enums import Fmi2Status"
    assert out[5] == "from fmusx import other  # another package"
    assert out[6] == "from . import sibling"
    assert out[8] == "    from fmus_abc.hydraulics.actuator import derivatives"


@pytest.mark.parametrize(("source", "why"), [
    ("import fmus.common.slave", "use `from fmus.common.slave import ...`"),
    ("import os; from fmus.common import slave", "import of fmus.common not rewritten"),
    ("import importlib\nm = importlib.import_module('fmus.common')", "import_module('fmus.common')"),
    ("m = __import__('pythonfmu.enums')", "__import__('pythonfmu.enums')"),
])
def test_what_the_rewrite_cannot_carry_is_refused_by_line(source: str, why: str) -> None:
    with pytest.raises(HarnessError, match="line [12]: ") as caught:
        rewrite_imports(source, NAMES, "m.py")
    assert why in str(caught.value)


def test_the_archive_holds_our_binaries_and_renamed_code(toy_fmu: BuiltFmu) -> None:
    from fmpy import read_model_description

    with zipfile.ZipFile(toy_fmu.fmu) as zf:
        names = zf.namelist()
        cfg = zf.read("resources/fmi2_python.cfg").decode()
        slave = zf.read("resources/slavemodule.txt").decode()
    bridges = [f"binaries/linux64/{bridge_name(m)}" for m in sorted(bridge_includes())]
    assert f"binaries/linux64/{bridge_name(sys.version_info[1])}" in bridges  # this Python's, always
    assert sorted(n for n in names if n.startswith("binaries/")) == sorted(
        ["binaries/linux64/ToyHost.so", *bridges])  # one bridge per CPython found, no other platform
    tops = {n.split("/")[1] for n in names if n.startswith("resources/") and n.count("/") > 1}
    assert "fmus" not in tops and "pythonfmu" not in tops
    digest = slave.rpartition("_")[2]
    assert tops == {f"fmus_{digest}", f"pythonfmu_{digest}"}
    assert f"resources/{slave}.py" in names and "resources/fmi2_boot.py" in names
    assert f"guid={read_model_description(str(toy_fmu.fmu)).guid}" in cfg.splitlines()
    assert f"executable={sys.executable}" in cfg.splitlines()  # the second choice of a host without Python
    assert "resources/fmi2_probe.py" in names
    md = read_model_description(str(toy_fmu.fmu))
    assert "logPythonRuntime" in [c.name for c in md.logCategories]
