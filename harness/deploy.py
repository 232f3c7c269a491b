"""`harness deploy` and `harness doctor`: get a Python ready for our FMUs, and say whether it is.

* `harness deploy FMU...` installs the packages of the FMUs' resources/requirements.txt into this
  environment (or, with `--python EXE`, into that interpreter's) with pip; `--tested` pins the
  versions the FMUs were tested with (the build's results to the last bit).
* `harness doctor FMU...` prints which interpreter a host without Python would run each FMU on,
  and why, by calling the FMU's own loader (`fmi2py_runtime_choice` in
  binaries/linux64/<model>.so: the order of fmus/export/fmi2_runtime.h, never restated here), then
  runs the FMU's own requirement check (resources/fmi2_boot.py --check) in that interpreter.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from harness.errors import HarnessError

REQUIREMENTS = "resources/requirements.txt"
_CHOICE_BUFFER = 1 << 17


@contextmanager
def unpacked(fmu: Path) -> Iterator[Path]:
    """The folder of an FMU: itself when unzipped, else a temporary extraction."""
    fmu = Path(fmu)
    if fmu.is_dir():
        yield fmu
        return
    if not fmu.is_file():
        raise HarnessError("no such FMU", str(fmu))
    try:
        with tempfile.TemporaryDirectory(prefix="harness_fmu_") as tmp, zipfile.ZipFile(fmu) as zf:
            zf.extractall(tmp)
            yield Path(tmp)
    except zipfile.BadZipFile:
        raise HarnessError("not an FMU (not a zip archive)", str(fmu)) from None


def read_fmu_requirements(fmu: Path):
    """The Requirements of one FMU (folder or archive)."""
    from buildtools.requirements import parse_requirements

    with unpacked(fmu) as folder:
        path = folder / REQUIREMENTS
        if not path.is_file():
            raise HarnessError(f"has no {REQUIREMENTS} (built by an older harness: rebuild it)", str(fmu))
        return parse_requirements(path.read_text(encoding="utf-8"))


def merged_specs(fmus: Sequence[Path], tested: bool) -> list[str]:
    """pip specifiers covering every FMU: the highest minimum per package, or (tested) the one
    tested version, refused when two FMUs were tested with different ones."""
    from fmus.export.fmi2_boot import _version

    chosen: dict[str, tuple[str, str, str, str]] = {}  # key: (minimum, tested, fmu, name)
    for fmu in fmus:
        for req in read_fmu_requirements(fmu):
            key = req.distribution.lower()
            if key in chosen and tested and chosen[key][1] != req.tested:
                raise HarnessError(f"{req.distribution} was tested at {req.tested} here and at "
                                   f"{chosen[key][1]} in {chosen[key][2]}: deploy them without --tested",
                                   str(fmu))
            if key not in chosen or _version(req.minimum) > _version(chosen[key][0]):
                chosen[key] = (req.minimum, req.tested, str(fmu), req.distribution)
    return [f"{name}=={t}" if tested else f"{name}>={m}" for m, t, _, name in
            (chosen[k] for k in sorted(chosen))]


def deploy(fmus: Sequence[Path], python: str | None, tested: bool, dry_run: bool) -> int:
    specs = merged_specs(fmus, tested)
    target = python or sys.executable
    command = [sys.executable, "-m", "pip"]
    if python and os.path.abspath(python) != os.path.abspath(sys.executable):  # a venv's python is a link
        command += ["--python", python]
    command += ["install", *specs]
    print(f"deploying into {target}: {' '.join(specs) or '(nothing to install)'}", flush=True)
    if dry_run or not specs:
        print(" ".join(command))
        return 0
    result = subprocess.run(command)
    if result.returncode != 0:
        raise HarnessError(f"pip failed (exit status {result.returncode})", "harness deploy")
    return 0


# --------------------------------------------------------------------------------- doctor
def runtime_choice(folder: Path) -> dict[str, list[str]]:
    """What the FMU's own loader chooses for a host without Python: {key: values}."""
    binaries = folder / "binaries" / "linux64"
    loaders = [p for p in binaries.glob("*.so") if not p.name.startswith("fmi2_python")]
    if not loaders:
        raise HarnessError("has no linux64 binary", str(folder))
    try:
        lib = ctypes.CDLL(str(loaders[0]))
        choose = lib.fmi2py_runtime_choice
    except (OSError, AttributeError) as err:
        raise HarnessError(f"its binary cannot say which Python it would use ({err}): rebuild it",
                           str(loaders[0])) from None
    choose.argtypes = (ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t)
    out = ctypes.create_string_buffer(_CHOICE_BUFFER)
    choose(str(folder / "resources").encode(), out, _CHOICE_BUFFER)
    answer: dict[str, list[str]] = {}
    for line in out.value.decode(errors="replace").splitlines():
        key, _, value = line.partition("=")
        answer.setdefault(key, []).append(value)
    return answer


def doctor_report(fmu: Path) -> tuple[list[str], bool]:
    """(lines, ready) for one FMU."""
    with unpacked(fmu) as folder:
        answer = runtime_choice(folder)
        first = {key: values[0] for key, values in answer.items()}
        lines = [f"{Path(fmu).name}: supports CPython {first.get('supported', '?')}"]
        if "error" in first:
            lines.append(f"  a host without Python: no interpreter: {first['error']}")
            return lines, False
        exe = first["executable"]
        lines.append(f"  a host without Python uses Python {first['release']} at {exe}: {first['why']}")
        boot = folder / "resources" / "fmi2_boot.py"
        check = subprocess.run([exe, "-I", str(boot), "--check", str(folder / "resources")],
                               capture_output=True, text=True, timeout=300)
        lines += [f"  {line}" for line in check.stdout.splitlines()]
        if check.returncode not in (0, 1):
            lines.append(f"  the requirement check did not run: {check.stderr.strip()[-500:]}")
        ready = check.returncode == 0
        lines.append("  ready" if ready else "  not ready: `harness deploy --python "
                     f"{exe} {fmu}` installs what is missing")
        return lines, ready


def doctor(fmus: Sequence[Path]) -> int:
    ready = True
    for fmu in fmus:
        lines, ok = doctor_report(fmu)
        print("\n".join(lines), flush=True)
        ready = ready and ok
    return 0 if ready else 1


# --------------------------------------------------------------------------------- CLI
def add_deploy_parsers(sub: argparse._SubParsersAction) -> None:
    """`deploy` and `doctor` on the harness CLI."""
    p = sub.add_parser("deploy", help="install the packages FMUs need (their requirements.txt) with pip")
    p.add_argument("fmus", type=Path, nargs="+", metavar="FMU")
    p.add_argument("--python", metavar="EXE", help="install into this interpreter's environment "
                   "(default: the one running harness)")
    p.add_argument("--tested", action="store_true", help="the exact versions the FMUs were tested with")
    p.add_argument("--dry-run", action="store_true", help="print the pip command only")
    p.set_defaults(func=lambda a: deploy(a.fmus, a.python, a.tested, a.dry_run))
    p = sub.add_parser("doctor", help="which Python a host without Python would run FMUs on, and whether "
                       "it has what they need")
    p.add_argument("fmus", type=Path, nargs="+", metavar="FMU")
    p.set_defaults(func=lambda a: doctor(a.fmus))
