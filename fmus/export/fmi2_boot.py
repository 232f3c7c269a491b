"""Boot code of our FMI 2.0 export library, run by fmi2_python.c in a namespace of its own.

`harness build` copies this file to `resources/fmi2_boot.py` of every FMU. The bridge executes it
once per FMU binary (it is never imported, so two builds' copies cannot shadow each other) and calls:

* `load_slave_class(resources, guid)`: the FMU's slave class, after checking the GUID the host
  passed against the one the FMU was built with. The bundled packages carry FMU-unique names
  (`harness build` renames them, see buildtools/fmi_export.py), so every FMU, and every build of it,
  imports its own code in a process that loads several.
* `describe_exception(exc)`: one bounded line for the host's log: type, message, where.
* `describe_slave(slave)`: the time tolerance and the variables the bridge checks every call against.
"""

from __future__ import annotations

import importlib
import sys
import traceback
from pathlib import Path
from xml.etree import ElementTree

MAX_MESSAGE = 2000
#: time tolerance (s, relative beyond 1 s) for a slave class that names none; the project's slaves
#: carry the one of fmus/common/time_rule.py as `time_tolerance`
DEFAULT_TIME_TOLERANCE = 1e-9


def _recorded(resources: Path, key: str) -> list[str]:
    """The values of `key=` lines of resources/fmi2_python.cfg (written by harness build)."""
    try:
        lines = (resources / "fmi2_python.cfg").read_text(encoding="utf-8").splitlines()
    except OSError:
        return []
    return [line.partition("=")[2] for line in lines if line.startswith(f"{key}=")]


def _built_guid(resources: Path) -> str | None:
    """The GUID the FMU was built with (recorded beside the binaries, so a modelDescription.xml
    swapped in from another FMU is caught too); the modelDescription's if none was recorded."""
    recorded = _recorded(resources, "guid")
    if recorded:
        return recorded[0]
    try:
        return ElementTree.parse(resources.parent / "modelDescription.xml").getroot().get("guid")
    except (OSError, ElementTree.ParseError):
        return None


def _missing_recorded_paths(resources: Path) -> list[str]:
    """The interpreter paths recorded at build time that no longer exist (a moved venv)."""
    return [p for p in _recorded(resources, "path") if not Path(p).exists()]


def _is_slave_class(obj: object) -> bool:
    return isinstance(obj, type) and any(base.__name__ == "Fmi2Slave" for base in obj.__mro__[1:])


def _serve_from(folder: Path, digest: str) -> None:
    """This FMU's packages, imported already from an earlier extraction (which a host may have
    deleted since, as fmpy does after each simulate_fmu), also look in `folder` for submodules
    not imported yet."""
    for name, module in list(sys.modules.items()):
        path = getattr(module, "__path__", None)
        if not name.partition(".")[0].endswith(f"_{digest}") or not isinstance(path, list):
            continue
        package_dir = folder.joinpath(*name.split("."))
        if package_dir.is_dir() and str(package_dir) not in path:
            path.append(str(package_dir))


def load_slave_class(resources: str, guid: str) -> type:
    """Import the FMU's slave module (named in resources/slavemodule.txt) and return the most
    derived Fmi2Slave subclass it defines."""
    folder = Path(resources)
    expected = _built_guid(folder)
    if expected is not None and guid != expected:
        raise ValueError(f"GUID {guid!r} is not this FMU's: it was built as {expected!r}")
    try:
        module_name = (folder / "slavemodule.txt").read_text(encoding="utf-8").strip()
    except OSError as err:
        raise FileNotFoundError(f"{folder}/slavemodule.txt: {err.strerror}") from None
    if not module_name.isidentifier() or not (folder / f"{module_name}.py").is_file():
        raise FileNotFoundError(f"{folder}/slavemodule.txt names {module_name!r}: no such module there")
    if resources not in sys.path:
        sys.path.insert(0, resources)
    if module_name in sys.modules:  # the same code from another extraction of this FMU
        _serve_from(folder, module_name.rpartition("_")[2])
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        missing = _missing_recorded_paths(folder)
        hint = f"; the Python paths recorded at build time are gone: {', '.join(missing)}" if missing else ""
        raise ImportError(f"{module_name}: {err}{hint}") from err
    classes = [obj for obj in vars(module).values() if _is_slave_class(obj) and obj.__module__ == module_name]
    if not classes:
        raise TypeError(f"{module_name} defines no Fmi2Slave subclass")
    return max(classes, key=lambda cls: len(cls.__mro__))


def describe_exception(exc: BaseException) -> str:
    """`Type: message (at file:line in function)`, on one line of at most MAX_MESSAGE characters."""
    text = " ".join(str(exc).split()) or "(no message)"
    where = ""
    frames = traceback.extract_tb(exc.__traceback__) if exc.__traceback__ else []
    if frames and type(exc).__name__ != "ModelError":  # a model error names its cause already
        last = frames[-1]
        where = f" (at {Path(last.filename).name}:{last.lineno} in {last.name})"
    line = f"{type(exc).__name__}: {text}{where}"
    return line if len(line) <= MAX_MESSAGE else line[: MAX_MESSAGE - 3] + "..."


def _enum_name(value: object) -> str:
    return "" if value is None else str(getattr(value, "name", value))


def describe_slave(slave: object) -> tuple[float, list[tuple[int, str, str, str, str, str]]]:
    """(time tolerance, rows): one row per registered variable, (value reference, name, type,
    causality, variability, initial), '' where the variable does not set one."""
    tolerance = float(getattr(slave, "time_tolerance", DEFAULT_TIME_TOLERANCE))
    rows = [
        (int(vr), str(var.name), type(var).__name__, _enum_name(var.causality), _enum_name(var.variability),
         _enum_name(var.initial))
        for vr, var in slave.vars.items()
    ]
    return tolerance, rows
