"""Boot code of our FMI 2.0 export library, run by fmi2_python.c in a namespace of its own.

`harness build` copies this file to `resources/fmi2_boot.py` of every FMU. The bridge executes it
once per FMU binary (it is never imported, so two builds' copies cannot shadow each other) and calls:

* `load_slave_class(resources, guid)`: the FMU's slave class, after checking the GUID the host
  passed against the one the FMU was built with. The bundled packages carry FMU-unique names
  (`harness build` renames them, see buildtools/fmi_export.py), so every FMU, and every build of it,
  imports its own code in a process that loads several.
* `describe_exception(exc)`: one bounded line for the host's log: type, message, where.
* `describe_slave(slave)`: the time tolerance and the variables the bridge checks every call against.

Before the slave module is imported, `check_requirements` checks every package of
resources/requirements.txt (written by harness build): installed, recent enough, importable; else
the instance is refused with one line naming the package and the command that installs it.
`python -I fmi2_boot.py --check RESOURCES` runs the same check in any interpreter (`harness doctor`).
"""

from __future__ import annotations

import importlib
import re
import sys
import traceback
from importlib import metadata
from pathlib import Path
from xml.etree import ElementTree

MAX_MESSAGE = 2000
#: time tolerance (s, relative beyond 1 s) for a slave class that names none; the project's slaves
#: carry the one of fmus/common/time_rule.py as `time_tolerance`
DEFAULT_TIME_TOLERANCE = 1e-9
REQUIREMENTS = "requirements.txt"
#: `numpy>=1.26  # tested 2.4.6; imported as numpy` (buildtools/requirements.py writes it)
REQUIREMENT_LINE = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*>=\s*([0-9][0-9A-Za-z.]*)\s*"
                              r"(?:#\s*tested\s+(\S+);\s*imported as\s+([A-Za-z_]\w*))?\s*$")


class MissingRequirementError(ImportError):
    """A package of requirements.txt is missing, too old or does not import."""


def read_requirements(text: str) -> list[tuple[str, str, str, str]]:
    """(distribution, minimum, tested, module) per requirement line of a requirements.txt."""
    found = []
    for line in text.splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        match = REQUIREMENT_LINE.match(line)
        if not match:
            raise ValueError(f"{REQUIREMENTS}: unreadable line {line!r}")
        dist, minimum, tested, module = match.groups()
        found.append((dist, minimum, tested or minimum, module or dist.replace("-", "_").lower()))
    return found


def _version(text: str) -> tuple[int, ...]:
    """The leading numeric release of a version string: "2.0.1rc1" -> (2, 0, 1)."""
    parts = []
    for part in text.split("."):
        digits = re.match(r"\d+", part)
        if not digits:
            break
        parts.append(int(digits.group()))
        if digits.group() != part:
            break
    return tuple(parts)


def _at_least(installed: str, minimum: str) -> bool:
    have, need = _version(installed), _version(minimum)
    width = max(len(have), len(need))
    return have + (0,) * (width - len(have)) >= need + (0,) * (width - len(need))


def _pip() -> str:
    """The command that runs pip of this interpreter (a host binary embedding Python is no python)."""
    exe = sys.executable or ""
    return f"{exe} -m pip" if Path(exe).name.startswith("python") else "python3 -m pip"


def requirement_problems(resources: Path) -> tuple[list[str], list[str]]:
    """(satisfied, problems): one line per requirement of resources/requirements.txt in this
    interpreter. Each problem names the package and the command that installs it."""
    try:
        text = (resources / REQUIREMENTS).read_text(encoding="utf-8")
    except FileNotFoundError:
        return [], []
    here = f"Python {sys.version.split()[0]} ({sys.executable or 'embedded'})"
    satisfied, problems = [], []
    for dist, minimum, tested, module in read_requirements(text):
        spec = f"{dist}>={minimum}"
        need = f"this FMU needs {spec} (tested {tested})"
        try:
            installed = metadata.version(dist)
        except metadata.PackageNotFoundError:
            installed = None
        if installed is None:
            problems.append(f"{dist} is missing in {here}: {need}; install it: {_pip()} install '{spec}'")
            continue
        if not _at_least(installed, minimum):
            problems.append(f"{dist} {installed} in {here} is too old: {need}; "
                            f"upgrade it: {_pip()} install --upgrade '{spec}'")
            continue
        try:
            importlib.import_module(module)
        except Exception as err:  # noqa: BLE001 - any failure to import is the package's problem
            first = " ".join(str(err).split())[:300]
            problems.append(f"{dist} {installed} in {here} does not import ({type(err).__name__}: {first}); "
                            f"reinstall it: {_pip()} install --force-reinstall '{spec}'")
            continue
        satisfied.append(f"{dist} {installed} ({spec}, tested {tested})")
    return satisfied, problems


def check_requirements(resources: Path) -> None:
    """Raise MissingRequirementError naming every package of requirements.txt this interpreter lacks."""
    problems = requirement_problems(resources)[1]
    if problems:
        raise MissingRequirementError("; ".join(problems) + " (or `harness deploy` the FMU into this Python)")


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
    check_requirements(folder)
    if resources not in sys.path:
        sys.path.insert(0, resources)
    if module_name in sys.modules:  # the same code from another extraction of this FMU
        _serve_from(folder, module_name.rpartition("_")[2])
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise ImportError(f"{module_name}: {err}") from err
    classes = [obj for obj in vars(module).values() if _is_slave_class(obj) and obj.__module__ == module_name]
    if not classes:
        raise TypeError(f"{module_name} defines no Fmi2Slave subclass")
    return max(classes, key=lambda cls: len(cls.__mro__))


def describe_exception(exc: BaseException) -> str:
    """`Type: message (at file:line in function)`, on one line of at most MAX_MESSAGE characters."""
    text = " ".join(str(exc).split()) or "(no message)"
    where = ""
    frames = traceback.extract_tb(exc.__traceback__) if exc.__traceback__ else []
    if frames and type(exc).__name__ not in ("ModelError", "MissingRequirementError"):  # they name the cause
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
def main(argv: list[str]) -> int:
    """`python -I fmi2_boot.py --check RESOURCES`: the requirement check of fmi2Instantiate, printed."""
    if len(argv) != 2 or argv[0] != "--check":
        print("usage: python -I fmi2_boot.py --check RESOURCES", file=sys.stderr)
        return 2
    satisfied, problems = requirement_problems(Path(argv[1]))
    for line in satisfied:
        print(f"ok {line}")
    for line in problems:
        print(f"missing {line}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
