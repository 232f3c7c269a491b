"""Checks of an extracted FMU's binary before anything loads it (a bad binary can kill the process).

`dlopen` of a truncated shared object maps pages beyond the end of the file and the process dies
with SIGBUS when they are touched; a pythonfmu FMU whose `resources/slavemodule.txt` names a
missing module dies with SIGSEGV inside its C library. Both are checked here without loading:

* the binary `binaries/<platform>/<modelIdentifier><ext>` exists and, like every other library in
  that folder, is a regular, non-empty file;
* on Linux each is an ELF shared object of this machine's class, byte order and architecture, and
  the file is long enough for its program headers, every loadable segment and its section headers;
* a pythonfmu FMU (`resources/slavemodule.txt`) names a module that exists in `resources/`, is
  valid Python and defines a class (pythonfmu's library crashes on a module without its class).

`harness validate` also loads every binary in a child process (`harness.load_check`), which catches
what a static check cannot.
"""

from __future__ import annotations

import ast
import platform
import struct
import sys
from pathlib import Path

from harness.errors import HarnessError

_ELF_MACHINES = {"x86_64": 62, "aarch64": 183, "arm64": 183}
_PT_LOAD = 1


def platform_folder() -> tuple[str, str]:
    """(FMI 2.0 binaries folder, shared library extension) of this machine."""
    if sys.platform.startswith("linux"):
        return ("linux64" if sys.maxsize > 2**32 else "linux32"), ".so"
    if sys.platform == "darwin":
        return "darwin64", ".dylib"
    return ("win64" if sys.maxsize > 2**32 else "win32"), ".dll"


def check_binary(unzipdir: Path, model_identifier: str, label: str) -> None:
    """HarnessError naming `label` if the FMU's binary cannot be loaded safely."""
    folder, ext = platform_folder()
    if not model_identifier or "/" in model_identifier or "\\" in model_identifier:
        raise HarnessError(f"modelIdentifier {model_identifier!r} is not a file name", label)
    binary = unzipdir / "binaries" / folder / f"{model_identifier}{ext}"
    where = f"binaries/{folder}/{model_identifier}{ext}"
    if not binary.is_file():
        raise HarnessError(
            f"no binary for this platform: {where} is missing (modelIdentifier {model_identifier!r})", label
        )
    # the binary and every other library beside it (an FMU may ship helpers it loads)
    for lib in [binary, *sorted(p for p in binary.parent.iterdir() if p.suffix == ext and p != binary)]:
        where = f"binaries/{folder}/{lib.name}"
        data = lib.read_bytes() if lib.is_file() else b""
        if not data:
            raise HarnessError(f"the binary {where} is empty", label)
        problem = elf_problem(data) if ext == ".so" else None
        if problem:
            raise HarnessError(f"the binary {where} {problem}", label)
    _check_python_slave(unzipdir, label)


def elf_problem(data: bytes) -> str | None:
    """Why `data` is not a complete ELF shared object for this machine (None if it is)."""
    if data[:4] != b"\x7fELF":
        return "is not an ELF file"
    if len(data) < 64:
        return f"is truncated ({len(data)} bytes, shorter than an ELF header)"
    cls, order = data[4], data[5]
    if cls != 2 or order != 1:
        return "is not a 64-bit little-endian ELF file"
    e_type, e_machine = struct.unpack_from("<HH", data, 16)
    if e_type != 3:
        return f"is not a shared object (ELF type {e_type})"
    want = _ELF_MACHINES.get(platform.machine())
    if want is not None and e_machine != want:
        return f"is built for another architecture (ELF machine {e_machine}, this is {platform.machine()})"
    e_phoff, e_shoff = struct.unpack_from("<QQ", data, 32)
    e_phentsize, e_phnum, e_shentsize, e_shnum = struct.unpack_from("<HHHH", data, 54)
    size = len(data)
    need = max(e_phoff + e_phentsize * e_phnum, e_shoff + e_shentsize * e_shnum)
    if e_phentsize < 56 and e_phnum:
        return "has malformed program headers"
    if e_phoff + e_phentsize * e_phnum <= size:
        for i in range(e_phnum):
            p_type, _flags, p_offset = struct.unpack_from("<IIQ", data, e_phoff + i * e_phentsize)
            (p_filesz,) = struct.unpack_from("<Q", data, e_phoff + i * e_phentsize + 32)
            if p_type == _PT_LOAD:
                need = max(need, p_offset + p_filesz)
    if need > size:
        return f"is truncated ({size} bytes, its headers need {need})"
    return None


def _check_python_slave(unzipdir: Path, label: str) -> None:
    marker = unzipdir / "resources" / "slavemodule.txt"
    if not marker.is_file():
        return
    try:
        module = marker.read_text(encoding="utf-8").strip()
    except (OSError, UnicodeError) as err:
        raise HarnessError(f"resources/slavemodule.txt is unreadable: {err}", label) from None
    if not module.isidentifier():
        raise HarnessError(f"resources/slavemodule.txt names {module!r}, not a Python module name", label)
    resources = unzipdir / "resources"
    source = next(
        (p for p in (resources / f"{module}.py", resources / module / "__init__.py") if p.is_file()), None
    )
    if source is None:
        raise HarnessError(
            f"resources/slavemodule.txt names the module {module!r}, which is not in resources/", label
        )
    try:
        tree = ast.parse(source.read_bytes(), str(source))
    except (SyntaxError, ValueError) as err:
        raise HarnessError(f"the slave module {module!r} is not valid Python: {err}", label) from None
    if not any(isinstance(node, ast.ClassDef) for node in tree.body):
        raise HarnessError(f"the slave module {module!r} defines no slave class", label)
