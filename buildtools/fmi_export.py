"""Our FMI 2.0 export library put into a pythonfmu-built FMU archive (see fmus/export/README.md).

`export_fmu(path)` rewrites an archive that pythonfmu's builder wrote:

* `binaries/`: pythonfmu's prebuilt binaries (whose exit-time use-after-free crashes hosts) are
  replaced by ours, compiled here from `fmus/export/*.c` against this interpreter's headers:
  `binaries/linux64/<modelIdentifier>.so` (fmi2_loader.c, no libpython dependency) and
  `binaries/linux64/fmi2_python.so` (fmi2_python.c). Only linux64 is built.
* `resources/fmi2_python.cfg`: the FMU's GUID as built, and the interpreter it starts in a host
  that has none (version, libpython, executable, module search path), read at fmi2Instantiate:
  no environment to set.
* `resources/fmi2_boot.py`: the slave-class loader, run by the bridge.
* The bundled Python code gets FMU-unique names: `fmus` -> `fmus_<digest>`, `pythonfmu` ->
  `pythonfmu_<digest>` and the slave module `<name>` -> `<name>_<digest>` (imports rewritten), the
  digest being that of all the FMU's bundled sources. In one process every FMU (and every build
  of it) runs its own code, from its own folder; instances of one FMU share it.
"""

from __future__ import annotations

import ast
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
LOADER_SOURCE = EXPORT_SOURCES / "fmi2_loader.c"
BRIDGE_SOURCE = EXPORT_SOURCES / "fmi2_python.c"
BOOT_SOURCE = EXPORT_SOURCES / "fmi2_boot.py"
BRIDGE_NAME = "fmi2_python.so"
CONFIG_NAME = "fmi2_python.cfg"
BOOT_NAME = "fmi2_boot.py"
BINARY_DIR = "binaries/linux64"
RENAMED_PACKAGES = ("fmus", "pythonfmu")
_IMPORT_RE = re.compile(r"^(\s*(?:from|import)\s+)(" + "|".join(RENAMED_PACKAGES) + r")(?=[\s.])", re.M)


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


def _compile(source: Path, output: Path, includes: Iterable[Path], libs: Iterable[str] = ()) -> None:
    command = [compiler(), "-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared",
               "-fvisibility=hidden", *(f"-I{p}" for p in includes), "-o", str(output), str(source), *libs]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise HarnessError(f"compiling {source.name} failed: {result.stderr.strip()[:2000]}", "harness build")


def compile_library(cache_dir: Path) -> tuple[Path, Path]:
    """(loader, bridge) shared objects, compiled once per source and interpreter into `cache_dir`."""
    key = hashlib.sha256()
    for part in (LOADER_SOURCE.read_bytes(), BRIDGE_SOURCE.read_bytes(), sys.version.encode(),
                 str(_python_include()).encode()):
        key.update(part)
    folder = Path(cache_dir) / key.hexdigest()[:16]
    loader, bridge = folder / "fmi2_loader.so", folder / BRIDGE_NAME
    if not (loader.is_file() and bridge.is_file()):
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            _compile(LOADER_SOURCE, Path(tmp) / loader.name, [_fmi_headers()], ["-ldl", "-lpthread"])
            _compile(BRIDGE_SOURCE, Path(tmp) / bridge.name, [_python_include(), _fmi_headers()])
            os.replace(Path(tmp) / loader.name, loader)
            os.replace(Path(tmp) / bridge.name, bridge)
    return loader, bridge


# --------------------------------------------------------------------------------- interpreter
def libpython_path() -> Path | None:
    """This interpreter's shared libpython, or None when it has none (statically linked)."""
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY") or ""
    if not name.startswith("libpython") or ".so" not in name:
        return None
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        multiarch = sysconfig.get_config_var("MULTIARCH") or ""
        for candidate in (Path(folder or "") / name, Path(folder or "") / multiarch / name):
            if folder and candidate.is_file():
                return candidate.resolve()
    return None


def _search_path(exclude: Iterable[Path]) -> list[str]:
    """This interpreter's module search path without the project checkout (the FMU bundles it)."""
    excluded = [p.resolve() for p in exclude]
    kept = []
    for entry in sys.path:
        if not entry or not Path(entry).exists():
            continue
        path = Path(entry).resolve()
        if any(path == e or e in path.parents for e in excluded) and "site-packages" not in path.parts:
            continue
        if str(path) not in kept:
            kept.append(str(path))
    return kept


def runtime_config(project_root: Path, guid: str) -> str:
    """The text of resources/fmi2_python.cfg for this interpreter and an FMU of `guid`."""
    libpython = libpython_path()
    lines = [
        "# The Python this FMU starts in a host that runs none (written by harness build).",
        f"guid={guid}",
        f"version={sys.version_info.major}.{sys.version_info.minor}",
        f"libpython={libpython or ''}",
        f"executable={sys.executable}",
        *(f"path={p}" for p in _search_path([project_root])),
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


def export_fmu(fmu_path: Path, cache_dir: Path = DEFAULT_CACHE, project_root: Path = REPO_ROOT) -> None:
    """Rewrite the pythonfmu-built archive `fmu_path` in place for our export library."""
    from buildtools.fmu_postprocess import model_identifier, replace_archive

    fmu_path = Path(fmu_path)
    identifier = model_identifier(fmu_path)
    loader, bridge = compile_library(cache_dir)
    with zipfile.ZipFile(fmu_path) as zin:
        infos = zin.infolist()
        contents = {info.filename: zin.read(info) for info in infos if not info.is_dir()}
    resources = {n[len("resources/"):]: d for n, d in contents.items() if n.startswith("resources/")}
    slave_module = resources.pop("slavemodule.txt", b"").decode().strip()
    if f"{slave_module}.py" not in resources:
        raise HarnessError(f"resources/slavemodule.txt names {slave_module!r}, not bundled", str(fmu_path))
    renamed, _ = _renamed_resources(resources, slave_module)
    guid = ElementTree.fromstring(contents["modelDescription.xml"]).get("guid", "")
    renamed[CONFIG_NAME] = runtime_config(project_root, guid).encode()
    renamed[BOOT_NAME] = BOOT_SOURCE.read_bytes()
    others = {n: d for n, d in contents.items() if not n.startswith(("resources/", "binaries/"))}
    members = {
        **others,
        f"{BINARY_DIR}/{identifier}.so": loader.read_bytes(),
        f"{BINARY_DIR}/{BRIDGE_NAME}": bridge.read_bytes(),
        **{f"resources/{n}": d for n, d in sorted(renamed.items())},
    }

    def write(zout: zipfile.ZipFile) -> None:
        for name, data in members.items():
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.endswith(".so") else 0o644) << 16
            zout.writestr(info, data)

    replace_archive(fmu_path, write)
