"""What an FMU's loader needs from a candidate Python, printed by that Python itself.

`harness build` copies this file to `resources/fmi2_probe.py`. In a host that runs no Python the
loader (fmus/export/fmi2_runtime.c) runs each candidate interpreter once as
`<python> -I <resources>/fmi2_probe.py` (no shell, isolated: PYTHON* variables, the user site and the
current folder ignored) and reads one `key=value` a line: its version, its executable, its shared
libpython and its module search path (a venv's site-packages included, as `site` set it up). The
embedded interpreter then starts from exactly these. The last line is `end=1`.
"""

from __future__ import annotations

import os
import sys
import sysconfig


def libpython() -> str:
    """The shared libpython of this interpreter (resolved path), or "" when it has none."""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    if not name.startswith("libpython") or ".so" not in name:
        return ""
    multiarch = sysconfig.get_config_var("MULTIARCH") or ""
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        if not folder:
            continue
        for candidate in (os.path.join(folder, name), os.path.join(folder, multiarch, name)):
            if os.path.isfile(candidate):
                return os.path.realpath(candidate)
    return ""


def facts() -> list[tuple[str, str]]:
    """The probe's answer, in order."""
    info = sys.version_info
    return [
        ("implementation", sys.implementation.name),
        ("version", f"{info.major}.{info.minor}"),
        ("release", f"{info.major}.{info.minor}.{info.micro}"),
        ("free_threaded", "1" if sysconfig.get_config_var("Py_GIL_DISABLED") else "0"),
        ("executable", sys.executable),
        ("libpython", libpython()),
        *(("path", entry) for entry in sys.path if entry and os.path.exists(entry)),
    ]


def main() -> int:
    lines = [f"{key}={value}" for key, value in facts()]
    if any("\n" in line or "\r" in line for line in lines):
        print("error=a path contains a line break", file=sys.stderr)
        return 1
    sys.stdout.write("\n".join([*lines, "end=1"]) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
