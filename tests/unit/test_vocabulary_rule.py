"""The rule of issue 12: no name list and no connection is spelled outside fmus/common/vocabulary.py.

The source tree is parsed (ast) and three kinds of spelling are refused:

* a tuple/list/set literal of three or more strings that are all signal names of the system (pose,
  twist, desired values, wrenches, actuator outputs), bare or as `component.variable` columns;
* an f-string that rebuilds a vocabulary name pattern: `f"L[{k}]"` (use `limb`/`limb_names`),
  `f"actuator{k}"` (use `actuator`/`ACTUATORS`), `f"{a}_d"` (use DESIRED...);
* a `Connection(...)` built from string literals (use the vocabulary's connection functions);
* a single per-limb or actuator signal name spelled where a variable or connection is named: the
  first argument of `vector`, `names`, `limb`, `limb_names`, `Variable`, an argument of `Connection`
  or `column`, a `depends_on` entry (`"L"`, `"L[{i}]"`), or a literal list of such names (use
  LIMB_LENGTH, VALVE_CURRENT, `limb_pattern`, ...); this part also applies to the vocabulary itself,
  outside its constant definitions;
* a `component.variable` column of the system spelled in a string (`"platform.top_mass"`, also as
  the literal part of an f-string: use `column(PLATFORM, TOP_MASS)`).

The signal names the scan knows are written here by hand, not imported, so a name the vocabulary
drops or renames is still found. To extend the rule to a folder, add it to
`SCANNED`; `ALLOWED` lists the files the rule does not apply to.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: folders (and files) whose Python sources must not spell names or connections
SCANNED = ("harness", "studies", "bench", "ssp", "buildtools", "fmus")
#: the one module that spells them
ALLOWED = {Path("fmus/common/vocabulary.py")}

POSE = {"x", "y", "z", "alpha", "beta", "gamma"}
TWIST = {"vx", "vy", "vz", "wx", "wy", "wz"}
SIGNALS = (
    POSE
    | TWIST
    | {f"{a}_d" for a in POSE | TWIST}
    | {"f_x", "f_y", "f_z", "m_x", "m_y", "m_z"}
    | {f"f_ext_{a}" for a in "xyz"} | {f"m_ext_{a}" for a in "xyz"}
    | {"f_d_x", "f_d_y", "f_d_z", "m_d_alpha", "m_d_beta", "m_d_gamma"}
    | {"F", "F_meas", "p1", "p2", "xs", "Q1", "Q2"}
)
#: per-limb variables, `name[k]`
LIMB_SIGNALS = {"L", "Ldot", "F", "F_hold", "F_meas", "F_des", "i", "xs", "L_d", "Ldot_d"}
MIN_LIST = 3
#: single names that must come from the vocabulary where a variable or a connection is named
SINGLE_NAMES = LIMB_SIGNALS | {"xs_cmd", "F_init", "top_mass"}
#: the calls that name variables and connections
NAME_BUILDERS = {"vector", "names", "limb", "limb_names", "Variable", "Connection", "column"}
#: the system's components as a column prefix (`platform.x`, `actuator3.p1`, `setpoint.profile=0`)
COLUMN = re.compile(r"^(platform|controller|setpoint|environment|force_command|actuator[1-6])\.[A-Za-z_*]")
#: columns of other systems that share a component name (bench/sweep.py's toy archive)
OTHER_SYSTEMS = {"platform.wn"}
LIMB_PATTERN = re.compile(r"^(\w+)\[\{i\}\]$")


def sources() -> list[Path]:
    out: list[Path] = []
    for name in SCANNED:
        path = ROOT / name
        out += [path] if path.is_file() else sorted(path.rglob("*.py"))
    return [p for p in out if p.relative_to(ROOT) not in ALLOWED]


def _signal(text: str) -> bool:
    return text.rsplit(".", 1)[-1] in SIGNALS if text.count(".") <= 1 else False


def _fstring_pattern(node: ast.JoinedStr) -> str | None:
    """The vocabulary pattern an f-string rebuilds, or None."""
    parts = node.values
    for j, part in enumerate(parts):
        if not isinstance(part, ast.Constant) or not isinstance(part.value, str):
            continue
        text = part.value
        nxt = parts[j + 1] if j + 1 < len(parts) else None
        prev = parts[j - 1] if j else None
        if isinstance(nxt, ast.FormattedValue):
            stem = text.rsplit(".", 1)[-1]
            if stem.endswith("[") and stem[:-1] in LIMB_SIGNALS:
                return f"{stem}{{k}}] (vocabulary.limb)"
            if stem.endswith("actuator"):
                return "actuator{k} (vocabulary.actuator)"
        if isinstance(prev, ast.FormattedValue) and text == "_d" and nxt is None:
            return "{a}_d (vocabulary.DESIRED)"
    return None


def _single_name(node: ast.AST) -> str | None:
    if not isinstance(node, ast.Constant) or not isinstance(node.value, str):
        return None
    match = LIMB_PATTERN.match(node.value)
    name = match.group(1) if match else node.value
    return node.value if name in SINGLE_NAMES else None


def single_name_violations(path: Path, tree: ast.AST) -> Iterator[str]:
    """Single names where variables or connections are named (every file, the vocabulary included:
    there its constants' definitions, `A, B = "a", "b"`, are the one place they are spelled)."""
    where = path.relative_to(ROOT)
    definitions = {id(n.value) for n in ast.walk(tree) if isinstance(n, ast.Assign)
                   and all(isinstance(t, ast.Tuple | ast.Name) for t in n.targets)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = getattr(node.func, "id", None) or getattr(node.func, "attr", None)
            if name in NAME_BUILDERS:
                args = node.args if name in ("Connection", "column") else node.args[:1]
                for arg in args:
                    if _single_name(arg):
                        yield f"{where}:{node.lineno}: the single name {arg.value!r} in {name}(...)"
            for kw in node.keywords:
                if kw.arg == "depends_on":
                    for arg in ast.walk(kw.value):
                        if _single_name(arg):
                            yield f"{where}:{node.lineno}: the single name {arg.value!r} in depends_on"
        elif (isinstance(node, ast.Tuple | ast.List | ast.Set) and len(node.elts) >= 2
              and all(_single_name(e) for e in node.elts)
              and not (where == Path("fmus/common/vocabulary.py") and id(node) in definitions)):
            yield f"{where}:{node.lineno}: a list of per-limb names {[e.value for e in node.elts]}"


def column_violations(path: Path, tree: ast.AST) -> Iterator[str]:
    """`component.variable` columns spelled in strings (outside the vocabulary)."""
    where = path.relative_to(ROOT)
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            text = node.value.strip('"\'')
            files = text.endswith((".csv", ".ssv", ".png"))
            if COLUMN.match(text) and text not in OTHER_SYSTEMS and not files:
                yield f"{where}:{node.lineno}: the column {node.value!r}"


def violations(path: Path) -> Iterator[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    where = path.relative_to(ROOT)
    yield from single_name_violations(path, tree)
    yield from column_violations(path, tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.Tuple | ast.List | ast.Set):
            texts = [e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)]
            if len(texts) >= MIN_LIST and len(texts) == len(node.elts) and all(map(_signal, texts)):
                yield f"{where}:{node.lineno}: a name list {texts[:4]}..."
        elif isinstance(node, ast.JoinedStr):
            pattern = _fstring_pattern(node)
            if pattern:
                yield f"{where}:{node.lineno}: the name pattern {pattern}"
        elif isinstance(node, ast.Call):
            name = getattr(node.func, "id", None) or getattr(node.func, "attr", None)
            literal = [a for a in node.args if isinstance(a, ast.Constant | ast.JoinedStr)]
            if name == "Connection" and len(literal) >= 2:
                yield f"{where}:{node.lineno}: a connection spelled with literals"


def test_the_scan_finds_what_it_refuses(tmp_path: Path) -> None:
    """The detector itself: each kind of spelling is found, the vocabulary's own calls are not."""
    bad = tmp_path / "bad.py"
    bad.write_text(
        'A = ("x", "y", "z")\n'
        'B = ["platform.vx", "platform.vy", "platform.wz"]\n'
        'C = [f"L[{k}]" for k in range(1, 7)]\n'
        'D = f"actuator{k}"\n'
        'E = [f"{a}_d" for a in POSE]\n'
        'F = Connection("platform", "L[1]", "actuator1", "L")\n'
        'G = vector("i", N_LIMBS, "output")\n'
        'H = Variable("xs_cmd", "input", 0.0, "m", "spool command")\n'
        'I = vector(LIMB_RATE, N_LIMBS, "input", depends_on=("L[{i}]",))\n'
        'J = [names(n, 6) for n in ("i", "L_d")]\n'
        'K = ["platform.top_mass=50.0"]\n'
        'M = f"controller.kp={kp}"\n'
        'OK = (limb(LIMB_LENGTH, k), column(PLATFORM, POSE[0]), ("x", "label"), f"{a}_dev", "L", "i")\n',
        encoding="utf-8",
    )
    global ROOT
    saved, ROOT = ROOT, tmp_path
    try:
        found = list(violations(bad))
    finally:
        ROOT = saved
    assert sorted({int(f.split(":")[1]) for f in found}) == list(range(1, 13)), found


def test_the_vocabulary_names_its_single_names_by_its_constants() -> None:
    """Inside the vocabulary a single name is spelled once, in its constant's definition."""
    path = ROOT / "fmus/common/vocabulary.py"
    found = list(single_name_violations(path, ast.parse(path.read_text(encoding="utf-8"))))
    assert not found, "use the vocabulary's constants:\n" + "\n".join(found)


@pytest.mark.parametrize("path", sources(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_name_list_or_connection_outside_the_vocabulary(path: Path) -> None:
    found = list(violations(path))
    assert not found, "spell these with fmus/common/vocabulary.py:\n" + "\n".join(found)
