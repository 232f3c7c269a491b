"""`resources/requirements.txt` of an FMU: the packages its bundled code imports at run time.

Derived from the code itself (`runtime_imports`): an AST walk from the slave module through every
bundled module it imports, wherever the import statement stands (module level or inside a
function: a lazy import fails at run time all the same), collecting the top-level names that are
neither the standard library nor bundled. An import inside `try:` whose handler catches
ImportError (or a parent class) is optional (numba) and not required; so is one under
`if TYPE_CHECKING:`. Each name is mapped to its distribution in this environment; the line carries
the minimum version pyproject.toml states for it (the tested version when it states none) and, as
a comment, the tested version and the import name:

    numpy>=1.26  # tested 2.4.6; imported as numpy

pip reads the file as it is (`pip install -r`); resources/fmi2_boot.py checks it at
fmi2Instantiate; `harness deploy` installs it.
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path, PurePosixPath

from harness.errors import HarnessError

REPO_ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = REPO_ROOT / "pyproject.toml"
NAME = "requirements.txt"
_DECLARED = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)(?:\[[^\]]*\])?\s*(?:>=|==)\s*([0-9][0-9A-Za-z.]*)")
_OPTIONAL_ERRORS = frozenset({"ImportError", "ModuleNotFoundError", "Exception", "BaseException"})


@dataclass(frozen=True)
class Requirement:
    """One package an FMU needs: its distribution, the import name, the minimum and tested versions."""

    distribution: str
    module: str
    minimum: str
    tested: str

    def line(self) -> str:
        return f"{self.distribution}>={self.minimum}  # tested {self.tested}; imported as {self.module}"

    @property
    def spec(self) -> str:
        return f"{self.distribution}>={self.minimum}"


def _module_files(resources: dict[str, bytes]) -> dict[str, str]:
    """{dotted module name: member name} of the bundled Python files."""
    modules = {}
    for name in resources:
        if not name.endswith(".py"):
            continue
        parts = PurePosixPath(name).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts:
            modules[".".join(parts)] = name
    return modules


def _catches_import_error(node: ast.Try) -> bool:
    for handler in node.handlers:
        if handler.type is None:
            return True
        types = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
        if any(isinstance(t, ast.Name) and t.id in _OPTIONAL_ERRORS for t in types):
            return True
    return False


def _imports(tree: ast.AST) -> list[tuple[str, list[str], bool]]:
    """(module, names imported from it, optional) for every absolute import statement in `tree`."""
    found: list[tuple[str, list[str], bool]] = []

    def visit(node: ast.AST, optional: bool) -> None:
        if isinstance(node, ast.Import):
            found.extend((alias.name, [], optional) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.module, [a.name for a in node.names], optional))
        if isinstance(node, ast.Try):
            for child in node.body:
                visit(child, optional or _catches_import_error(node))
            for child in (*node.handlers, *node.orelse, *node.finalbody):
                visit(child, optional)
            return
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.orelse:
                visit(child, optional)
            return
        for child in ast.iter_child_nodes(node):
            visit(child, optional)

    visit(tree, False)
    return found


def runtime_imports(resources: dict[str, bytes], slave_module: str) -> dict[str, str]:
    """{top-level import name: the bundled file that first needs it} of what the slave module
    imports at run time, transitively through the bundled modules (optional imports left out)."""
    modules = _module_files(resources)
    bundled_tops = {m.split(".")[0] for m in modules}
    needed: dict[str, str] = {}
    todo, seen = [slave_module], set()
    while todo:
        module = todo.pop()
        if module in seen or module not in modules:
            continue
        seen.add(module)
        parts = module.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # the packages on the way
        member = modules[module]
        tree = ast.parse(resources[member].decode("utf-8"), filename=member)
        for imported, names, optional in _imports(tree):
            top = imported.split(".")[0]
            if top in bundled_tops:
                todo += [imported, *(f"{imported}.{n}" for n in names)]
            elif not optional and top not in sys.stdlib_module_names and top != "__future__":
                needed.setdefault(top, member)
    return needed


def _declared_minimums(pyproject: Path = PYPROJECT) -> dict[str, str]:
    """{normalised distribution name: minimum version} from pyproject's `name>=x` dependencies."""
    project = tomllib.loads(pyproject.read_text(encoding="utf-8")).get("project", {})
    minimums = {}
    for spec in project.get("dependencies", []):
        match = _DECLARED.match(spec)
        if match:
            minimums[_normalise(match.group(1))] = match.group(2)
    return minimums


def _normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def requirements(resources: dict[str, bytes], slave_module: str, label: str) -> list[Requirement]:
    """The requirements of an FMU whose resources/ members are `resources` (names before the
    build's renaming), its slave module `slave_module`; `label` names the FMU in errors."""
    distributions = metadata.packages_distributions()
    minimums = _declared_minimums()
    found = []
    for module, where in sorted(runtime_imports(resources, slave_module).items()):
        dists = distributions.get(module)
        if not dists:
            raise HarnessError(f"{where} imports {module}, which is not installed here: the FMU could not "
                               "be tested (install it, or make the import optional)", label)
        dist = dists[0]
        tested = metadata.version(dist)
        found.append(Requirement(dist, module, minimums.get(_normalise(dist), tested), tested))
    return found


def requirements_text(found: list[Requirement]) -> str:
    header = ["# The packages this FMU's bundled code imports at run time (written by harness build).",
              "# Install them into the Python that runs the FMU: python3 -m pip install -r requirements.txt",
              "# (or `harness deploy FMU`); fmi2Instantiate refuses a Python that lacks one."]
    return "\n".join([*header, *(r.line() for r in found)]) + "\n"


def parse_requirements(text: str) -> list[Requirement]:
    """The requirements of a requirements.txt, read as fmi2Instantiate reads them (fmi2_boot.py)."""
    from fmus.export.fmi2_boot import read_requirements

    try:
        return [Requirement(dist, module, minimum, tested) for dist, minimum, tested, module in
                read_requirements(text)]
    except ValueError as err:
        raise HarnessError(str(err), NAME) from None
