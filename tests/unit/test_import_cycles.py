"""No import cycle among the repository's modules, counting every import: at module level, inside
functions and under `if TYPE_CHECKING:`.

The module graph is built from the source (ast): a module is a `.py` file under one of `PACKAGES`,
named by its path (`harness/master/execution.py` -> `harness.master.execution`, a package's
`__init__.py` -> the package). Edges: `import a.b.c` -> the longest known module prefix of `a.b.c`;
`from a.b import n` -> `a.b.n` when that is a module (a submodule imported by name), else `a.b`;
relative imports are resolved against the importing module's package. A parent package imported
implicitly by Python (`a` when importing `a.b`) is not an edge: every package whose `__init__`
re-exports its submodules would otherwise be a cycle with each of them.
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Mapping
from pathlib import Path

from harness.master.graph import strongly_connected

ROOT = Path(__file__).resolve().parents[2]
#: the repository's own top-level folders of Python code
PACKAGES = ("harness", "fmus", "studies", "buildtools", "bench", "ssp")


def module_names(root: Path, packages: Iterable[str]) -> dict[str, Path]:
    """Every module of `packages` under `root` by dotted name."""
    found: dict[str, Path] = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found


def _package_of(name: str, path: Path) -> str:
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def _known_prefix(dotted: str, modules: Mapping[str, Path]) -> str | None:
    parts = dotted.split(".")
    for n in range(len(parts), 0, -1):
        candidate = ".".join(parts[:n])
        if candidate in modules:
            return candidate
    return None


def imports_of(name: str, path: Path, modules: Mapping[str, Path]) -> set[str]:
    """The modules of `modules` that module `name` (at `path`) imports, anywhere in its source."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                target = _known_prefix(alias.name, modules)
                if target is not None:
                    found.add(target)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _package_of(name, path).split(".")
                base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
                origin = ".".join([*base, *([node.module] if node.module else [])])
            else:
                origin = node.module or ""
            for alias in node.names:
                submodule = f"{origin}.{alias.name}"
                target = submodule if submodule in modules else _known_prefix(origin, modules)
                if target is not None:
                    found.add(target)
    found.discard(name)
    return found


def import_graph(root: Path, packages: Iterable[str] = PACKAGES) -> dict[str, set[str]]:
    modules = module_names(root, packages)
    return {name: imports_of(name, path, modules) for name, path in modules.items()}


def cycles(graph: Mapping[str, Iterable[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (the master's Tarjan), sorted."""
    sccs = strongly_connected({n: sorted(graph[n]) for n in sorted(graph)})
    return sorted(sorted(scc) for scc in sccs if len(scc) > 1)


def test_the_repository_has_no_import_cycle():
    found = cycles(import_graph(ROOT))
    assert found == [], "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


def _write(root: Path, files: Mapping[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_check_finds_a_planted_cycle_through_every_kind_of_import(tmp_path):
    # a -> b (relative, in a function), b -> c (submodule imported by name, under TYPE_CHECKING),
    # c -> a (plain import of a dotted name)
    _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/a.py": "def f():\n    from . import b\n",
        "pkg/b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.sub import c\n",
        "pkg/sub/__init__.py": "",
        "pkg/sub/c.py": "import os\nimport pkg.a\n",
        "pkg/d.py": "from .sub.c import anything\n",
    })
    graph = import_graph(tmp_path, ("pkg",))
    assert graph["pkg.a"] == {"pkg.b"}
    assert graph["pkg.b"] == {"pkg.sub.c"}
    assert graph["pkg.sub.c"] == {"pkg.a"}
    assert graph["pkg.d"] == {"pkg.sub.c"}
    assert cycles(graph) == [["pkg.a", "pkg.b", "pkg.sub.c"]]


def test_a_package_reexporting_its_submodules_is_no_cycle_but_a_reexport_loop_is(tmp_path):
    _write(tmp_path, {
        "pkg/__init__.py": "from pkg.x import X\n",
        "pkg/x.py": "from .y import Y\n",
        "pkg/y.py": "Y = 1\n",
    })
    assert cycles(import_graph(tmp_path, ("pkg",))) == []
    (tmp_path / "pkg/y.py").write_text("def later():\n    from pkg import X\n")
    assert cycles(import_graph(tmp_path, ("pkg",))) == [["pkg", "pkg.x", "pkg.y"]]
