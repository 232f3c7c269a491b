"""`harness env`: the environment for a host that embeds a Python interpreter of its own.

Our FMUs need no environment in a host without Python: they find an interpreter themselves
(fmus/export/fmi2_runtime.h, docs/HOSTS.md). A host that runs a Python of its own (a modelling tool
with an embedded CPython 3.11-3.13, a Python program with another venv) lends that interpreter to
the FMUs, which then import their packages (resources/requirements.txt) from wherever that
interpreter finds them. For such a host these variables point it at this installation:

* `PYTHONHOME` = this interpreter's prefix (an embedding host started without a home derives it
  from the first `python3` on PATH);
* `PYTHONPATH` = the project environment's site-packages (the pinned numpy and scipy);
* `LD_LIBRARY_PATH` and `LD_PRELOAD` = this interpreter's libpython and its folder, for a host
  that loads libpython by name (printed only when this Python has a shared libpython).

Do not preload our libpython into a host that embeds a different Python build.
"""

from __future__ import annotations

import shlex
import sys
import sysconfig
from pathlib import Path

#: Order in which `format_shell` prints the variables.
VARIABLES = ("PYTHONHOME", "PYTHONPATH", "LD_LIBRARY_PATH", "LD_PRELOAD")


def site_packages() -> Path:
    """The project environment's site-packages (the venv's when run from the venv)."""
    return Path(sysconfig.get_paths()["purelib"])


def host_environment() -> dict[str, str]:
    """The variables an embedding host sets to run our FMUs on this installation."""
    from buildtools.fmi_export import libpython_path

    env = {"PYTHONHOME": str(Path(sys.base_prefix)), "PYTHONPATH": str(site_packages())}
    libpython = libpython_path()
    if libpython is not None:
        env["LD_LIBRARY_PATH"] = str(libpython.parent)
        env["LD_PRELOAD"] = str(libpython)
    return env


def format_shell(env: dict[str, str]) -> str:
    """`export NAME=value` lines (POSIX shell, values quoted), in `VARIABLES` order first."""
    names = [n for n in VARIABLES if n in env] + sorted(n for n in env if n not in VARIABLES)
    return "".join(f"export {name}={shlex.quote(env[name])}\n" for name in names)
