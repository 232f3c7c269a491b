"""The environment a non-Python FMI host needs to run our (pythonfmu) FMUs on this installation.

A pythonfmu binary embeds the CPython interpreter the FMUs were built with. Measured needs (see
docs/HOSTS.md for the experiments and the exact failure messages):

* `PYTHONHOME` = the interpreter's prefix. pythonfmu calls `Py_Initialize` without a program
  name, so the embedded interpreter derives its home from the first `python3` on the host's
  `PATH` (e.g. the system's `/usr/bin/python3`, a different stdlib) unless PYTHONHOME is set.
* `PYTHONPATH` = the project environment's site-packages, so the FMU imports the pinned numpy /
  scipy of the venv, not whatever the base interpreter happens to have.
* `LD_LIBRARY_PATH` = the interpreter's LIBDIR, where `libpython3.11.so.1.0` lives (needed for
  a binary without our RPATH, and for libraries loaded by name; harmless otherwise).
* `LD_PRELOAD` = that libpython: hosts dlopen FMU binaries with RTLD_LOCAL, which hides
  libpython's symbols from numpy's C extensions (they do not link libpython themselves).
"""

from __future__ import annotations

import shlex
import sys
import sysconfig
from pathlib import Path

#: Order in which `format_shell` prints the variables.
VARIABLES = ("PYTHONHOME", "PYTHONPATH", "LD_LIBRARY_PATH", "LD_PRELOAD")


def libpython_dir() -> Path:
    """The directory of this interpreter's shared libpython (sysconfig LIBDIR)."""
    return Path(sysconfig.get_config_var("LIBDIR"))


def libpython_soname() -> str:
    """The soname of this interpreter's shared libpython, e.g. `libpython3.11.so.1.0`.

    Raises RuntimeError when the interpreter was not built with --enable-shared (then there is
    no libpython an FMU binary could load).
    """
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        raise RuntimeError(f"{sys.base_prefix}: Python was built without --enable-shared (no libpython)")
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    return str(name)


def site_packages() -> Path:
    """The project environment's site-packages (the venv's when run from the venv)."""
    return Path(sysconfig.get_paths()["purelib"])


def host_environment() -> dict[str, str]:
    """The variables a host tool must set to run our FMUs on this installation."""
    lib_dir = libpython_dir()
    return {
        "PYTHONHOME": str(Path(sys.base_prefix)),
        "PYTHONPATH": str(site_packages()),
        "LD_LIBRARY_PATH": str(lib_dir),
        "LD_PRELOAD": str(lib_dir / libpython_soname()),
    }


def format_shell(env: dict[str, str]) -> str:
    """`export NAME=value` lines (POSIX shell, values quoted), in `VARIABLES` order first."""
    names = [n for n in VARIABLES if n in env] + sorted(n for n in env if n not in VARIABLES)
    return "".join(f"export {name}={shlex.quote(env[name])}\n" for name in names)
