"""Post-processing of a built .fmu archive, in place.

* `add_documentation`: `documentation/index.html` generated from the FMU's variable table and
  README (plus the images the README references), as modelling tools show it.
* `write_model_structure`: modelDescription.xml's `<InitialUnknowns>` with their `dependencies`
  (each output's declared direct feed-through at initialisation, `Variable.initial_dependencies`,
  from the same table as the `<Outputs>`' that the master's feed-through resolution reads) and
  `generationTool` naming our exporter.

Every other archive member is copied unchanged (same name, order, metadata and compression).
"""

from __future__ import annotations

import html
import os
import re
import tempfile
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree

from fmus.common.variables import Variable

IMAGE_SUFFIXES = (".png", ".svg", ".jpg", ".jpeg", ".gif")


# --------------------------------------------------------------------------------- archive I/O
def model_identifier(fmu_path: Path) -> str:
    """The CoSimulation modelIdentifier from the FMU's modelDescription.xml."""
    with zipfile.ZipFile(fmu_path) as zf:
        root = ElementTree.fromstring(zf.read("modelDescription.xml"))
    cs = root.find("CoSimulation")
    if cs is None:
        raise ValueError(f"{fmu_path}: no CoSimulation element in modelDescription.xml")
    return cs.get("modelIdentifier", "")


def replace_archive(fmu_path: Path, write: Callable[[zipfile.ZipFile], None]) -> None:
    """Write a new archive with `write(zout)` beside `fmu_path`, then move it over `fmu_path`
    (the old archive may still be read by `write`); on any failure nothing is replaced."""
    fmu_path = Path(fmu_path)
    fd, tmp_name = tempfile.mkstemp(prefix=fmu_path.name + ".", suffix=".tmp", dir=fmu_path.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp_name, "w") as zout:
            write(zout)
        os.replace(tmp_name, fmu_path)
    except BaseException:
        Path(tmp_name).unlink(missing_ok=True)
        raise


def _rewrite_zip(
    fmu_path: Path,
    replace: Mapping[str, Callable[[bytes], bytes]] = {},  # noqa: B006 - read-only
    add: Mapping[str, bytes] = {},  # noqa: B006 - read-only
) -> None:
    """Rewrite `fmu_path`: members in `replace` transformed, `add` appended (or replacing)."""
    fmu_path = Path(fmu_path)
    missing = set(replace) - set(zipfile.ZipFile(fmu_path).namelist())
    if missing:
        raise FileNotFoundError(f"{fmu_path}: no member(s) {sorted(missing)}")

    def write(zout: zipfile.ZipFile) -> None:
        with zipfile.ZipFile(fmu_path) as zin:
            for info in zin.infolist():
                if info.filename in add:
                    continue
                data = zin.read(info)
                if info.filename in replace:
                    data = replace[info.filename](data)
                zout.writestr(info, data)
        for name, data in add.items():
            zout.writestr(zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0)), data,
                          compress_type=zipfile.ZIP_DEFLATED)

    replace_archive(fmu_path, write)


# --------------------------------------------------------------------------------- model description
#: the exporter named in generationTool (buildtools.fmi_export and fmus/export, over pythonfmu's builder)
EXPORTER = "stewart-cosim fmi_export"


def exporter_version() -> str:
    """The project's version (its installed metadata; pyproject.toml when not installed)."""
    from importlib import metadata

    try:
        return metadata.version("stewart-cosim")
    except metadata.PackageNotFoundError:
        import tomllib

        pyproject = Path(__file__).resolve().parent.parent / "pyproject.toml"
        return str(tomllib.loads(pyproject.read_text())["project"]["version"])


def generation_tool() -> str:
    return f"{EXPORTER} {exporter_version()}"


def model_structure_xml(text: bytes, variables: Sequence[Variable] | None) -> bytes:
    """modelDescription.xml with `generationTool` ours and every `<InitialUnknowns>/<Unknown>` (the
    outputs) carrying `dependencies`: the indices of the inputs its value at initialisation depends
    on directly, "" for none (`variables` None: a slave without a table, generationTool only).
    Nothing else changes: the other elements and attributes are written back as they were."""
    root = ElementTree.fromstring(text)
    root.set("generationTool", generation_tool())
    if variables is None:
        return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
    names = [sv.get("name") for sv in root.iter("ScalarVariable")]
    if names != [v.name for v in variables]:
        raise ValueError("modelDescription.xml does not list the variables of the FMU's table, in order")
    index = {name: i + 1 for i, name in enumerate(names)}
    by_index = {index[v.name]: v for v in variables}
    initial = root.find("ModelStructure/InitialUnknowns")
    for unknown in [] if initial is None else initial.iter("Unknown"):
        var = by_index[int(unknown.get("index"))]
        if var.causality != "output":
            raise ValueError(f"InitialUnknowns lists {var.name}, which is no output")
        deps = sorted(index[d] for d in var.initial_dependencies)
        unknown.set("dependencies", " ".join(str(i) for i in deps))
    ElementTree.indent(root, space="\t")
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def write_model_structure(fmu_path: Path, variables: Sequence[Variable] | None) -> None:
    """Rewrite the archive's modelDescription.xml by `model_structure_xml`."""
    def rewrite(data: bytes) -> bytes:
        return model_structure_xml(data, variables)

    _rewrite_zip(fmu_path, replace={"modelDescription.xml": rewrite})


# --------------------------------------------------------------------------------- markdown
_IMAGE_RE = re.compile(r"!\[([^\]]*)\]\(([^)\s]+)(?:\s+\"([^\"]*)\")?\)")
_LINK_RE = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
_TABLE_SEP_RE = re.compile(r"^\s*\|?\s*:?-+:?\s*(\|\s*:?-+:?\s*)*\|?\s*$")
_LIST_RE = re.compile(r"^\s*([-*+]|\d+[.)])\s+(.*)$")


def readme_images(readme_markdown: str) -> list[str]:
    """Relative image paths referenced by `![alt](path)` in the markdown (no URLs), in order."""
    found: list[str] = []
    for match in _IMAGE_RE.finditer(readme_markdown):
        src = match.group(2)
        if re.match(r"^[a-z][a-z0-9+.-]*:", src, re.I) or src.startswith("/"):
            continue
        if src not in found:
            found.append(src)
    return found


def _attr(escaped: str) -> str:
    """An attribute value from already HTML-escaped text (only quotes still to escape)."""
    return escaped.replace('"', "&quot;")


def _inline(text: str) -> str:
    """Inline markdown: code spans, images, links, bold, italic (HTML-escaped)."""
    parts = re.split(r"(`[^`]+`)", text)
    out = []
    for part in parts:
        if len(part) > 1 and part.startswith("`") and part.endswith("`"):
            out.append(f"<code>{html.escape(part[1:-1])}</code>")
            continue
        s = html.escape(part, quote=False)
        s = _IMAGE_RE.sub(
            lambda m: f'<img src="{_attr(m.group(2))}" alt="{_attr(m.group(1))}">', s
        )
        s = _LINK_RE.sub(lambda m: f'<a href="{_attr(m.group(2))}">{m.group(1)}</a>', s)
        s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
        s = re.sub(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])", r"<em>\1</em>", s)
        out.append(s)
    return "".join(out)


def _table_cells(line: str) -> list[str]:
    """The cells of a pipe-table row; `|` inside code spans or escaped as `\\|` does not split."""
    line = line.strip()
    if line.startswith("|"):
        line = line[1:]
    if line.endswith("|") and not line.endswith("\\|"):
        line = line[:-1]
    cells, cell, in_code, i = [], "", False, 0
    while i < len(line):
        ch = line[i]
        if ch == "\\" and line[i + 1 : i + 2] == "|":
            cell += "|"
            i += 2
            continue
        if ch == "`":
            in_code = not in_code
        if ch == "|" and not in_code:
            cells.append(cell.strip())
            cell = ""
        else:
            cell += ch
        i += 1
    cells.append(cell.strip())
    return cells


def markdown_to_html(markdown: str) -> str:
    """A small markdown subset to HTML: ATX headings, paragraphs, fenced code and `$$` math
    blocks, pipe tables, bullet/numbered lists, images, links, code spans, bold, italic."""
    lines = markdown.replace("\r\n", "\n").split("\n")
    out: list[str] = []
    para: list[str] = []
    i = 0

    def flush() -> None:
        if para:
            out.append(f"<p>{_inline(' '.join(s.strip() for s in para))}</p>")
            para.clear()

    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if stripped.startswith("```") or stripped == "$$":
            flush()
            fence = "```" if stripped.startswith("```") else "$$"
            lang = stripped[3:].strip() if fence == "```" else "math"
            body = []
            i += 1
            while i < len(lines) and not lines[i].strip().startswith(fence):
                body.append(lines[i])
                i += 1
            cls = f' class="language-{html.escape(lang)}"' if lang else ""
            out.append(f"<pre><code{cls}>{html.escape(chr(10).join(body))}</code></pre>")
            i += 1
            continue
        heading = re.match(r"^(#{1,6})\s+(.*?)\s*#*\s*$", line)
        if heading:
            flush()
            level = len(heading.group(1))
            out.append(f"<h{level}>{_inline(heading.group(2))}</h{level}>")
            i += 1
            continue
        if "|" in line and i + 1 < len(lines) and _TABLE_SEP_RE.match(lines[i + 1]):
            flush()
            header = _table_cells(line)
            rows = []
            i += 2
            while i < len(lines) and "|" in lines[i] and lines[i].strip():
                rows.append(_table_cells(lines[i]))
                i += 1
            out.append("<table>")
            out.append("<thead><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in header) + "</tr></thead>")
            out.append("<tbody>")
            for row in rows:
                out.append("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in row) + "</tr>")
            out.append("</tbody></table>")
            continue
        if _LIST_RE.match(line):
            flush()
            ordered = _LIST_RE.match(line).group(1)[0].isdigit()
            tag = "ol" if ordered else "ul"
            items: list[str] = []
            while i < len(lines) and lines[i].strip():
                m = _LIST_RE.match(lines[i])
                if m:
                    items.append(m.group(2))
                elif items:  # continuation line of the previous item
                    items[-1] += " " + lines[i].strip()
                i += 1
            out.append(f"<{tag}>" + "".join(f"<li>{_inline(it)}</li>" for it in items) + f"</{tag}>")
            continue
        if not stripped:
            flush()
        else:
            para.append(line)
        i += 1
    flush()
    return "\n".join(out)


# --------------------------------------------------------------------------------- documentation
_STYLE = """
body { font-family: sans-serif; max-width: 60em; margin: 2em auto; padding: 0 1em; line-height: 1.4; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: left; vertical-align: top; }
th { background: #eee; }
pre { background: #f5f5f5; padding: 0.6em; overflow-x: auto; }
img { max-width: 100%; }
figure { margin: 1em 0; }
""".strip()


def _start_text(v: Variable) -> str:
    if v.causality == "output":
        return ""
    if isinstance(v.start, bool):
        return "true" if v.start else "false"
    if isinstance(v.start, float):
        return f"{v.start:.6g}"
    return str(v.start)


def variables_html(variables: Sequence[Variable]) -> str:
    """An HTML table of the FMU's variables (value reference = position in the table)."""
    rows = [
        "<table>",
        "<thead><tr><th>vr</th><th>name</th><th>causality</th><th>variability</th><th>type</th>"
        "<th>unit</th><th>start</th><th>description</th></tr></thead>",
        "<tbody>",
    ]
    for vr, v in enumerate(variables):
        cells = (str(vr), f"<code>{html.escape(v.name)}</code>", v.causality, v.fmi_variability, v.type,
                 html.escape(v.unit or "-"), html.escape(_start_text(v)), html.escape(v.description))
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    rows.append("</tbody></table>")
    return "\n".join(rows)


def documentation_html(
    model_name: str, variables: Sequence[Variable], readme_markdown: str, images: Iterable[str]
) -> str:
    """The self-contained `documentation/index.html` of an FMU.

    `readme_markdown` (equations, description) is converted to HTML; the variable table is
    generated from `variables`; `images` are paths relative to `documentation/`: the ones the
    README references appear in place, the others in a final "Figures" section.
    """
    body = markdown_to_html(readme_markdown)
    referenced = set(readme_images(readme_markdown))
    extra = [img for img in images if img not in referenced]
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        f"<title>{html.escape(model_name)}</title>",
        f"<style>\n{_STYLE}\n</style>",
        "</head>",
        "<body>",
        f'<p class="model">FMU <strong>{html.escape(model_name)}</strong> (FMI 2.0 co-simulation)</p>',
        body,
        "<h2>Variables</h2>",
        variables_html(variables),
    ]
    if extra:
        parts.append("<h2>Figures</h2>")
        for img in extra:
            name = html.escape(img)
            parts.append(f'<figure><img src="{name}" alt="{name}"><figcaption>{name}</figcaption></figure>')
    parts += ["</body>", "</html>", ""]
    return "\n".join(parts)


def _safe_member(rel: str) -> str:
    """`documentation/<rel>` for a relative image path that stays inside documentation/."""
    path = PurePosixPath(rel)
    if path.is_absolute() or ".." in path.parts:
        raise ValueError(f"image path {rel!r} leaves the documentation folder")
    return f"documentation/{path}"


def add_documentation(fmu_path: Path, readme_path: Path, variables: Sequence[Variable]) -> None:
    """Write `documentation/index.html` and the images its README references into the FMU.

    Images are looked up relative to the README; a missing one raises FileNotFoundError (a
    build must not ship a broken page). The model name is the FMU's modelName.
    """
    fmu_path, readme_path = Path(fmu_path), Path(readme_path)
    readme = readme_path.read_text(encoding="utf-8")
    with zipfile.ZipFile(fmu_path) as zf:
        model_name = ElementTree.fromstring(zf.read("modelDescription.xml")).get("modelName", "")
    add: dict[str, bytes] = {}
    images = [img for img in readme_images(readme) if img.lower().endswith(IMAGE_SUFFIXES)]
    for img in images:
        source = readme_path.parent / img
        if not source.is_file():
            raise FileNotFoundError(f"{readme_path}: referenced image {img} does not exist ({source})")
        add[_safe_member(img)] = source.read_bytes()
    add["documentation/index.html"] = documentation_html(model_name, variables, readme, images).encode()
    _rewrite_zip(fmu_path, add=add)


def adapter_variables(script: Path, required: bool = True) -> Sequence[Variable] | None:
    """The `VARIABLES` table of the FMU class defined in an adapter script (None, when not
    `required`, for a script whose slave is no TableSlave, e.g. a bare pythonfmu benchmark slave).

    A script inside the `fmus` package is imported by its dotted name (as the FMU imports it);
    any other script (e.g. a test FMU) by file location under its stem name.
    """
    import importlib
    import importlib.util
    import inspect

    from fmus.common.slave import TableSlave

    script = Path(script).resolve()
    package_root = Path(__file__).resolve().parent.parent
    try:
        dotted = ".".join(script.relative_to(package_root).with_suffix("").parts)
        module = importlib.import_module(dotted) if dotted.startswith("fmus.") else None
    except ValueError:
        module = None
    if module is None:
        spec = importlib.util.spec_from_file_location(script.stem, script)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    classes = [
        c for _, c in inspect.getmembers(module, inspect.isclass)
        if issubclass(c, TableSlave) and c is not TableSlave and c.__module__ == module.__name__
    ]
    if not classes and not required:
        return None
    if len(classes) != 1:
        raise ValueError(f"{script}: expected one TableSlave subclass, found {[c.__name__ for c in classes]}")
    return tuple(classes[0].VARIABLES)
