"""The rule of issue 12: no name list and no connection is spelled outside fmus/common/vocabulary.py.

The source tree is parsed (ast) and three kinds of spelling are refused:

* a tuple/list/set literal of three or more strings that are all signal names of the system (pose,
  twist, desired values, wrenches, actuator outputs), bare or as `component.variable` columns;
* an f-string that rebuilds a vocabulary name pattern: `f"L[{k}]"` (use `limb`/`limb_names`),
  `f"actuator{k}"` (use `actuator`/`ACTUATORS`), `f"{a}_d"` (use DESIRED...);
* a `Connection(...)` built from string literals (use the vocabulary's connection functions).

The signal names the scan knows are written here by hand, not imported, so a name the vocabulary
drops or renames is still found. To extend the rule to a folder, add it to
`SCANNED`; `ALLOWED` lists the files the rule does not apply to.
"""

from __future__ import annotations

import ast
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


def violations(path: Path) -> Iterator[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    where = path.relative_to(ROOT)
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
        'OK = (limb("L", k), column(PLATFORM, POSE[0]), ("x", "label"), f"{a}_dev")\n',
        encoding="utf-8",
    )
    global ROOT
    saved, ROOT = ROOT, tmp_path
    try:
        found = list(violations(bad))
    finally:
        ROOT = saved
    assert sorted(int(f.split(":")[1]) for f in found) == [1, 2, 3, 4, 5, 6], found


@pytest.mark.parametrize("path", sources(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_name_list_or_connection_outside_the_vocabulary(path: Path) -> None:
    found = list(violations(path))
    assert not found, "spell these with fmus/common/vocabulary.py:\n" + "\n".join(found)
