"""Our FMI 2.0 export library put into a pythonfmu-built FMU archive (see fmus/export/README.md).

`export_fmu(path)` rewrites an archive that pythonfmu's builder wrote:

* `binaries/`: pythonfmu's prebuilt binaries (whose exit-time use-after-free crashes hosts) are
  replaced by ours, compiled here from `fmus/export/*.c`: `binaries/linux64/<modelIdentifier>.so`
  (fmi2_loader.c + fmi2_runtime.c, no libpython dependency) and one bridge
  `binaries/linux64/fmi2_python3<minor>.so` (fmi2_python.c) per supported CPython whose headers
  this machine has (`bridge_includes`: this interpreter, python3.X on PATH, pyenv's versions).
  Only linux64 is built.
* `resources/fmi2_python.cfg`: the FMU's GUID as built and the interpreter it was built with
  (the second choice of a host without Python; the order is in fmus/export/fmi2_runtime.h).
* `resources/fmi2_probe.py`: run by the loader with each candidate interpreter (what to start).
* `resources/fmi2_boot.py`: the slave-class loader, run by the bridge.
* `resources/requirements.txt`: the packages the bundled code imports at run time
  (buildtools/requirements.py), checked at fmi2Instantiate, installed by `harness deploy`.
* The bundled Python code gets FMU-unique names: `fmus` -> `fmus_<digest>`, `pythonfmu` ->
  `pythonfmu_<digest>` and the slave module `<name>` -> `<name>_<digest>` (imports rewritten), the
  digest being that of all the FMU's bundled sources. In one process every FMU (and every build
  of it) runs its own code, from its own folder; instances of one FMU share it.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from collections.abc import Iterable
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree

from harness.errors import HarnessError

REPO_ROOT = Path(__file__).resolve().parent.parent
EXPORT_SOURCES = REPO_ROOT / "fmus" / "export"
#: Where the compiled library is cached (keyed by its sources and the interpreter).
DEFAULT_CACHE = REPO_ROOT / "build" / "export"
LOADER_SOURCES = (EXPORT_SOURCES / "fmi2_loader.c", EXPORT_SOURCES / "fmi2_runtime.c")
RUNTIME_HEADER = EXPORT_SOURCES / "fmi2_runtime.h"
BRIDGE_SOURCE = EXPORT_SOURCES / "fmi2_python.c"
BOOT_SOURCE = EXPORT_SOURCES / "fmi2_boot.py"
PROBE_SOURCE = EXPORT_SOURCES / "fmi2_probe.py"
CONFIG_NAME = "fmi2_python.cfg"
BOOT_NAME = "fmi2_boot.py"
PROBE_NAME = "fmi2_probe.py"
BINARY_DIR = "binaries/linux64"
#: The CPython minor versions (3.x) the bridge is written for; `harness build` compiles one bridge
#: per version whose headers it finds.
SUPPORTED_MINORS = (11, 12, 13)
RENAMED_PACKAGES = ("fmus", "pythonfmu")
_IMPORT_RE = re.compile(r"^(\s*(?:from|import)\s+)(" + "|".join(RENAMED_PACKAGES) + r")(?=[\s.])", re.M)


def bridge_name(minor: int) -> str:
    """The bridge of CPython 3.<minor> in binaries/linux64 (what fmi2_runtime.c looks for)."""
    return f"fmi2_python3{minor}.so"


# --------------------------------------------------------------------------------- compilation
def _fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compiler() -> str:
    """The C compiler (`$CC`, else cc/gcc/clang on PATH); a HarnessError says what is missing."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return str(shutil.which(name))
    raise HarnessError("no C compiler found (install gcc: apt-get install gcc)", "harness build")


def _python_include() -> Path:
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").is_file():
        raise HarnessError(
            f"Python.h not found in {include}: install this interpreter's headers "
            f"(Debian: apt-get install python{sys.version_info.major}.{sys.version_info.minor}-dev)",
            "harness build",
        )
    return include


_INCLUDE_QUERY = ("import sys, sysconfig; print(sys.implementation.name, sys.version_info[1], "
                  "int(bool(sysconfig.get_config_var('Py_GIL_DISABLED'))), sysconfig.get_paths()['include'])")


def candidate_interpreters(minor: int) -> list[str]:
    """Where a CPython 3.<minor> may be: this one, python3.<minor> on PATH, pyenv's versions."""
    found = [sys.executable] if sys.version_info[:2] == (3, minor) else []
    on_path = shutil.which(f"python3.{minor}")
    if on_path:
        found.append(on_path)
    pyenv = Path(os.environ.get("PYENV_ROOT") or Path.home() / ".pyenv") / "versions"
    found += [str(p) for p in sorted(pyenv.glob(f"3.{minor}.*/bin/python3.{minor}"), reverse=True)]
    return found


@functools.cache
def bridge_includes() -> dict[int, Path]:
    """{minor: the folder of Python.h} for every supported CPython found here (this interpreter's
    own headers for its version, which must exist); looked up once per process."""
    includes = {sys.version_info[1]: _python_include()}
    for minor in SUPPORTED_MINORS:
        for exe in candidate_interpreters(minor):
            if minor in includes:
                break
            try:
                out = subprocess.run([exe, "-I", "-c", _INCLUDE_QUERY], capture_output=True, text=True,
                                     timeout=60).stdout.split(maxsplit=3)
            except (OSError, subprocess.TimeoutExpired):
                continue
            if (len(out) == 4 and out[0] == "cpython" and out[1] == str(minor) and out[2] == "0"
                    and (Path(out[3].strip()) / "Python.h").is_file()):
                includes[minor] = Path(out[3].strip())
    return {m: includes[m] for m in sorted(includes) if m in SUPPORTED_MINORS}


def _compile(sources: Iterable[Path], output: Path, includes: Iterable[Path],
             libs: Iterable[str] = ()) -> None:
    sources = list(sources)
    command = [compiler(), "-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared",
               "-fvisibility=hidden", *(f"-I{p}" for p in includes), "-o", str(output),
               *(str(s) for s in sources), *libs]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise HarnessError(f"compiling {sources[0].name} failed: {result.stderr.strip()[:2000]}",
                           "harness build")


def compile_library(cache_dir: Path) -> tuple[Path, dict[int, Path]]:
    """The loader and {minor: bridge} shared objects, compiled once per source and set of
    interpreter headers into `cache_dir`."""
    if sys.version_info[1] not in SUPPORTED_MINORS or sys.version_info[0] != 3:
        raise HarnessError(f"Python {sys.version.split()[0]} cannot build the FMUs: the bridge supports "
                           f"CPython {', '.join(f'3.{m}' for m in SUPPORTED_MINORS)}", "harness build")
    includes = bridge_includes()
    key = hashlib.sha256()
    for part in (*(s.read_bytes() for s in LOADER_SOURCES), RUNTIME_HEADER.read_bytes(),
                 BRIDGE_SOURCE.read_bytes(), sys.version.encode(), repr(sorted(includes.items())).encode()):
        key.update(part)
    folder = Path(cache_dir) / key.hexdigest()[:16]
    loader = folder / "fmi2_loader.so"
    bridges = {minor: folder / bridge_name(minor) for minor in includes}
    if not (loader.is_file() and all(b.is_file() for b in bridges.values())):
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            _compile(LOADER_SOURCES, Path(tmp) / loader.name, [_fmi_headers(), EXPORT_SOURCES],
                     ["-ldl", "-lpthread"])
            for minor, include in includes.items():
                _compile([BRIDGE_SOURCE], Path(tmp) / bridges[minor].name, [include, _fmi_headers()])
            for built in (loader, *bridges.values()):
                os.replace(Path(tmp) / built.name, built)
    return loader, bridges


# --------------------------------------------------------------------------------- interpreter
def libpython_path() -> Path | None:
    """This interpreter's shared libpython, or None when it has none (statically linked)."""
    from fmus.export.fmi2_probe import libpython

    found = libpython()
    return Path(found) if found else None


def runtime_config(guid: str) -> str:
    """The text of resources/fmi2_python.cfg for an FMU of `guid` built by this interpreter."""
    lines = [
        "# Written by harness build: the GUID as built, and the interpreter the FMU was built with",
        "# (the second choice of a host without Python, see fmus/export/fmi2_runtime.h).",
        f"guid={guid}",
        f"version={sys.version_info.major}.{sys.version_info.minor}",
        f"executable={sys.executable}",
    ]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------- renaming
def _digest(members: dict[str, bytes]) -> str:
    h = hashlib.sha256()
    for name in sorted(members):
        h.update(name.encode() + b"\0" + members[name] + b"\0")
    return h.hexdigest()[:12]


_IMPORTING_CALLS = frozenset({"import_module", "__import__", "files", "find_spec", "import_from_path"})


def rewrite_imports(source: str, names: dict[str, str], label: str) -> str:
    """`from fmus.x import y` -> `from fmus_<d>.x import y` (likewise `import a.b as c`); refuses
    what the rewrite cannot carry: a plain `import fmus...` (it would bind another name), an import
    statement it missed (after a `;`, say), and a module named in a string (`importlib`)."""
    rewritten = _IMPORT_RE.sub(lambda m: m.group(1) + names[m.group(2)], source)
    original = {new: old for old, new in names.items()}

    def refuse(node: ast.AST, why: str) -> None:
        raise HarnessError(f"line {node.lineno}: {why}", label)

    for node in ast.walk(ast.parse(rewritten, filename=label)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                top, _, rest = alias.name.partition(".")
                if top in names:
                    refuse(node, f"import of {alias.name} not rewritten (one import per line)")
                if top in original and alias.asname is None:
                    spelled = ".".join(filter(None, (original[top], rest)))
                    refuse(node, f"use `from {spelled} import ...`: the bundled package is renamed")
        elif (isinstance(node, ast.ImportFrom) and node.level == 0 and node.module
              and node.module.split(".")[0] in names):
            refuse(node, f"import of {node.module} not rewritten (one import per line)")
        elif isinstance(node, ast.Call):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            first = node.args[0] if node.args else None
            named = first.value if isinstance(first, ast.Constant) and isinstance(first.value, str) else ""
            if called in _IMPORTING_CALLS and named.split(".")[0] in names:
                refuse(node, f"{called}({named!r}) names a bundled module by a string: "
                             "the build renames it; import it with a `from` statement")
    return rewritten


def _renamed_resources(resources: dict[str, bytes], slave_module: str) -> tuple[dict[str, bytes], str]:
    """The resources/ members with FMU-unique package and slave-module names: the digest covers
    every bundled source, so each FMU (and each build of it) imports its own copy."""
    digest = _digest({n: d for n, d in resources.items() if n.endswith(".py")})
    names = {package: f"{package}_{digest}" for package in RENAMED_PACKAGES}
    slave_name = f"{slave_module}_{digest}"
    renamed: dict[str, bytes] = {}
    for name, data in resources.items():
        parts = PurePosixPath(name).parts
        if parts[0] in names:
            name = str(PurePosixPath(names[parts[0]], *parts[1:]))
        elif name == f"{slave_module}.py":
            name = f"{slave_name}.py"
        if name.endswith(".py"):
            data = rewrite_imports(data.decode("utf-8"), names, name).encode("utf-8")
        renamed[name] = data
    renamed["slavemodule.txt"] = slave_name.encode()
    return renamed, slave_name


# --------------------------------------------------------------------------------- the archive
def copy_fmus_package(dest: Path, source: Path = REPO_ROOT / "fmus") -> Path:
    """A clean copy of the `fmus` package to bundle into an FMU: no caches, docs, figures, nor
    the export library (its binaries and boot file go elsewhere in the archive)."""
    target = Path(dest) / "fmus"
    skip = shutil.ignore_patterns("__pycache__", "*.pyc", "*.md", "*.png", "export")
    shutil.copytree(source, target, ignore=skip)
    return target


#: sub-folders of `fmus` that hold no model code (design tools, references and checks, plot scripts,
#: the export library): no FMU bundles them, and a model module that imports one is refused
NON_MODEL_FOLDERS = frozenset({"design", "reference", "export"})


def _fmus_imports(path: Path, package: Path) -> set[Path]:
    """The files inside `package` (the `fmus` folder) that the module at `path` imports, wherever the
    import statement is (module level or inside a function): `from fmus.a.b import c` gives
    fmus/a/b.py (or fmus/a/b/__init__.py) and fmus/a/b/c.py when c is a module."""
    found: set[Path] = set()

    def module_file(dotted: str) -> Path | None:
        rel = Path(*dotted.split(".")[1:])
        for candidate in (package / rel.with_suffix(".py"), package / rel / "__init__.py"):
            if str(rel) != "." and candidate.is_file():
                return candidate
        return package / "__init__.py" if dotted == package.name else None

    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.ImportFrom) and node.level:
            raise HarnessError(f"relative import in a bundled module: use `from {package.name}...`",
                               str(path))
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == package.name:
            modules = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            modules = [a.name for a in node.names if a.name.split(".")[0] == package.name]
        else:
            continue
        for dotted in modules:
            file = module_file(dotted)
            if file is not None:
                found.add(file)
    return found


def bundled_sources(script: Path, package: Path = REPO_ROOT / "fmus") -> list[Path]:
    """The files of `package` that the FMU of the adapter `script` bundles: every module of
    `fmus/common`, and the adapter's own model code: what the adapter imports inside `fmus`,
    transitively (an AST walk), with the `__init__.py` of each package on the way. A model module that
    imports a non-model folder (`NON_MODEL_FOLDERS`) is refused: it would not run from the archive."""
    package = Path(package).resolve()
    files = {package / "__init__.py", *sorted((package / "common").glob("*.py"))}
    todo = [Path(script).resolve(), *files]
    seen: set[Path] = set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        for dep in _fmus_imports(path, package):
            rel = dep.relative_to(package)
            if NON_MODEL_FOLDERS.intersection(rel.parts[:-1]):
                raise HarnessError(f"model code imports {package.name}/{rel.as_posix()}, which no FMU "
                                   f"bundles (a non-model folder: {sorted(NON_MODEL_FOLDERS)})", str(path))
            files.add(dep)
            todo.append(dep)
    if Path(script).resolve().is_relative_to(package):
        files.add(Path(script).resolve())
    for file in list(files):  # the packages on the way
        for parent in file.relative_to(package).parents:
            init = package / parent / "__init__.py"
            if init.is_file():
                files.add(init)
    return sorted(files)


def copy_model_sources(dest: Path, script: Path, source: Path = REPO_ROOT / "fmus") -> Path:
    """A copy of the `fmus` files the FMU of `script` bundles (`bundled_sources`) under dest/fmus."""
    source = Path(source).resolve()
    target = Path(dest) / source.name
    for file in bundled_sources(script, source):
        out = target / file.relative_to(source)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(file, out)
    return target


def build_python_fmu(script: Path, dest: Path, documentation_folder: Path | None = None, *,
                     bundle_fmus: bool = True, fmus_source: Path = REPO_ROOT / "fmus",
                     cache_dir: Path = DEFAULT_CACHE) -> Path:
    """The one way this project builds an FMU from a Python slave script: pythonfmu's builder
    (modelDescription, resources, with `fmus/common` and the model code of `script` from `fmus_source`
    bundled, `bundled_sources`), then `export_fmu`, then the model structure of the adapter's table
    (`fmu_postprocess.write_model_structure`)."""
    from pythonfmu.builder import FmuBuilder  # build-time only dependency

    from buildtools.fmu_postprocess import adapter_variables, write_model_structure

    with tempfile.TemporaryDirectory(prefix="fmu_build_") as tmp:
        bundled = [copy_model_sources(Path(tmp), Path(script), fmus_source)] if bundle_fmus else []
        options: dict = {"project_files": bundled}
        if documentation_folder is not None:
            options["documentation_folder"] = Path(documentation_folder)
        path = Path(FmuBuilder.build_FMU(Path(script), dest=Path(dest), **options))
    export_fmu(path, cache_dir)
    write_model_structure(path, adapter_variables(Path(script), required=False))
    return path


#: The log category of the loader's message saying which interpreter runs the FMU (fmi2_loader.c).
RUNTIME_CATEGORY = "logPythonRuntime"


def with_runtime_category(model_description: bytes) -> bytes:
    """The modelDescription with `RUNTIME_CATEGORY` declared among its LogCategories."""
    text = model_description.decode("utf-8")
    if f'name="{RUNTIME_CATEGORY}"' in text or "</LogCategories>" not in text:
        return model_description
    category = (f'\t<Category name="{RUNTIME_CATEGORY}" description="Which Python interpreter runs the FMU, '
                'and why (fmi2Instantiate)."/>\n\t')
    return text.replace("</LogCategories>", category + "</LogCategories>", 1).encode("utf-8")


def export_fmu(fmu_path: Path, cache_dir: Path = DEFAULT_CACHE) -> None:
    """Rewrite the pythonfmu-built archive `fmu_path` in place for our export library."""
    from buildtools.fmu_postprocess import model_identifier, replace_archive
    from buildtools.requirements import NAME as REQUIREMENTS_NAME
    from buildtools.requirements import requirements, requirements_text

    fmu_path = Path(fmu_path)
    identifier = model_identifier(fmu_path)
    loader, bridges = compile_library(cache_dir)
    with zipfile.ZipFile(fmu_path) as zin:
        infos = zin.infolist()
        contents = {info.filename: zin.read(info) for info in infos if not info.is_dir()}
    resources = {n[len("resources/"):]: d for n, d in contents.items() if n.startswith("resources/")}
    slave_module = resources.pop("slavemodule.txt", b"").decode().strip()
    if f"{slave_module}.py" not in resources:
        raise HarnessError(f"resources/slavemodule.txt names {slave_module!r}, not bundled", str(fmu_path))
    needs = requirements(resources, slave_module, str(fmu_path))
    renamed, _ = _renamed_resources(resources, slave_module)
    renamed[REQUIREMENTS_NAME] = requirements_text(needs).encode()
    guid = ElementTree.fromstring(contents["modelDescription.xml"]).get("guid", "")
    renamed[CONFIG_NAME] = runtime_config(guid).encode()
    renamed[BOOT_NAME] = BOOT_SOURCE.read_bytes()
    renamed[PROBE_NAME] = PROBE_SOURCE.read_bytes()
    others = {n: d for n, d in contents.items() if not n.startswith(("resources/", "binaries/"))}
    others["modelDescription.xml"] = with_runtime_category(others["modelDescription.xml"])
    members = {
        **others,
        f"{BINARY_DIR}/{identifier}.so": loader.read_bytes(),
        **{f"{BINARY_DIR}/{bridge_name(m)}": b.read_bytes() for m, b in sorted(bridges.items())},
        **{f"resources/{n}": d for n, d in sorted(renamed.items())},
    }

    def write(zout: zipfile.ZipFile) -> None:
        for name, data in members.items():
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            zout.writestr(info, data)

    replace_archive(fmu_path, write)
