"""Pack a scenario (an SSD, its .ssv files, its FMUs) into a validated .ssp archive."""

from __future__ import annotations

import os
import shutil
import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from harness.errors import HarnessError, ProblemsError
from harness.ssp import NS, SSD_NAME, parse_xml, resolve_source, schema_problems

FMU_PREFIX = "resources/"


def _ssd_file(ssd_dir_or_file: Path) -> Path:
    path = Path(ssd_dir_or_file)
    if path.is_dir():
        path = path / SSD_NAME
    if not path.is_file():
        raise HarnessError("no such SSD file", str(path))
    return path


def pack_scenario(ssd_dir_or_file: Path | str, fmu_dir: Path | str, out_path: Path | str) -> Path:
    """Validate and zip an SSD (packed as SystemStructure.ssd), the .ssv files it binds
    (paths relative to the SSD) and `resources/<Model>.fmu` taken from `fmu_dir/<Model>.fmu`.

    The staged archive gets every check of `harness validate` (schemas, composition against the
    FMUs, loops); any problem raises (ProblemsError / HarnessError) and nothing is written.
    Returns `out_path`.
    """
    from harness.run import RunOptions, prepare

    ssd = _ssd_file(Path(ssd_dir_or_file))
    fmu_dir = Path(fmu_dir)
    out_path = Path(out_path)
    label = str(ssd)
    tree = parse_xml(ssd, label)
    problems = schema_problems(tree, "SystemStructureDescription.xsd", label)
    if problems:
        raise ProblemsError(problems)
    files: dict[str, Path] = {SSD_NAME: ssd}
    for comp in tree.getroot().iter(f"{{{NS['ssd']}}}Component"):
        source = comp.get("source", "")
        where = f"Component {comp.get('name')} (line {comp.sourceline})"
        rel = PurePosixPath(source)
        if not source.startswith(FMU_PREFIX) or len(rel.parts) != 2 or rel.suffix != ".fmu":
            raise HarnessError(f"source {source!r} must be resources/<Model>.fmu", label, where)
        fmu = fmu_dir / rel.name
        if not fmu.is_file():
            raise HarnessError(f"missing FMU {fmu} (run harness build)", label, where)
        files[source] = fmu
    for binding in tree.getroot().iter(f"{{{NS['ssd']}}}ParameterBinding"):
        source = binding.get("source")
        if source is None:
            continue
        where = f"ParameterBinding (line {binding.sourceline})"
        target = resolve_source(ssd.parent, source)
        if target is None:
            raise HarnessError(
                f"source {source!r} must be a relative path below the SSD's folder", label, where
            )
        if not target.is_file():
            raise HarnessError(f"missing parameter file {target}", label, where)
        files[source] = target
    with tempfile.TemporaryDirectory(prefix="ssp_pack_") as tmp:
        stage = Path(tmp) / "stage" / out_path.name  # messages name the archive being packed
        for rel, src in files.items():
            dst = stage / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
        prep = prepare(stage, Path(tmp) / "work", RunOptions())
        if prep.problems:
            raise ProblemsError(prep.problems)
        out_path.parent.mkdir(parents=True, exist_ok=True)
        partial = out_path.with_name(out_path.name + ".partial")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for rel in sorted(files):
                zf.write(stage / rel, rel)
        os.replace(partial, out_path)
    return out_path
