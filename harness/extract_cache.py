"""Extracted FMUs kept between runs: a second `harness run` of the same archive extracts nothing.

An FMU is extracted once into `<cache>/fmus/<sha256 of the .fmu file>/` (with `safe_extract`, every
check and the run's extraction budget as without the cache), beside `<digest>.json`, the manifest:
every file's path, size and CRC-32 as the archive declares them. A later run computes the archive's
digest again and uses the folder only if it matches the manifest file by file (sizes and CRC-32 of
the contents) and holds nothing else but bytecode (`__pycache__/*.pyc*`: compiled once when the
entry is made, so the FMU's imports are fast the second time, PYTHONDONTWRITEBYTECODE or not);
anything else, or a folder without its manifest, is extracted anew. A changed archive has another
digest, so a stale folder is never used.

`known_valid`/`remember_valid`: fmpy's validation of a modelDescription.xml (schema and model
checks, the larger part of reading an FMU) is done once per content and fmpy version, marked in
`<cache>/valid/`.

The folder appears complete or not at all (extracted under a temporary name, then renamed); two
runs extracting at once each finish, and one folder wins. At most `MAX_ENTRIES` FMUs are kept (the
least recently used go first).

Where: `$STEWART_COSIM_CACHE` if set (`off`, `0` or empty: no cache), else
`$XDG_CACHE_HOME/stewart-cosim`, else `~/.cache/stewart-cosim`. If that folder cannot be written (a
read-only home), the FMU is extracted into the run's temporary folder as without the cache.
"""

from __future__ import annotations

import compileall
import contextlib
import functools
import hashlib
import json
import os
import shutil
import tempfile
import time
import zipfile
import zlib
from pathlib import Path

from harness.ssp.archive import ExtractionBudget, safe_extract

CACHE_ENV = "STEWART_COSIM_CACHE"
_OFF = ("", "0", "off", "no", "none", "false")
_FORMAT = 1  # manifest format; a manifest of another format is a miss
_CHUNK = 1 << 20
#: Entries kept; the least recently used beyond are removed when a new one is added.
MAX_ENTRIES = 48
MIN_AGE_S = 3600.0


def cache_root() -> Path | None:
    """The cache folder (see the module docstring); None when the cache is switched off."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return None if value.strip().lower() in _OFF else Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "stewart-cosim"


def extract_fmu(archive: Path, fallback: Path, label: str, budget: ExtractionBudget) -> Path:
    """The folder holding `archive` extracted: the verified cached one, a new cache entry, or
    (no usable cache) `fallback`, extracted as `safe_extract` does. Charges `budget` the same in
    every case, so an archive refused without the cache is refused with it."""
    root = cache_root()
    digest = _digest(archive) if root is not None else None
    if root is None or digest is None:
        return safe_extract(archive, fallback, label, budget=budget)
    folder, manifest = root / "fmus" / digest, root / "fmus" / f"{digest}.json"
    record = _verified(folder, manifest, digest)
    if record is not None:
        total = sum(size for _, size, _ in record["files"])
        budget.take_entries(record["n_entries"], label)
        budget.check_declared(total, label)
        budget.take_bytes(total, label)
        with contextlib.suppress(OSError):
            os.utime(manifest)  # recently used
        return folder
    try:
        (root / "fmus").mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{digest[:16]}-", dir=root / "fmus"))
    except OSError:  # a read-only or unusable cache folder: as without the cache
        return safe_extract(archive, fallback, label, budget=budget)
    try:
        extracted = safe_extract(archive, staging / "x", label, budget=budget)  # every check, budget charged
        _compile_bytecode(extracted)
        try:
            _publish(archive, extracted, folder, manifest, digest)
        except OSError:  # the cache became unusable meanwhile: run from the run's own folder
            shutil.move(str(extracted), str(fallback))
            return fallback
        _prune(root / "fmus", keep=manifest)
        return folder
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _digest(archive: Path) -> str | None:
    try:
        h = hashlib.sha256()
        with open(archive, "rb") as f:
            while chunk := f.read(_CHUNK):
                h.update(chunk)
        return h.hexdigest()
    except OSError:  # safe_extract reports it
        return None


def _publish(archive: Path, extracted: Path, folder: Path, manifest: Path, digest: str) -> None:
    """Write the manifest, then move the extracted folder to its place (if no other run did)."""
    with zipfile.ZipFile(archive) as zf:
        infos = zf.infolist()
    files = [[info.filename.rstrip("/"), info.file_size, info.CRC] for info in infos if not info.is_dir()]
    record = {"format": _FORMAT, "archive_sha256": digest, "n_entries": len(infos), "files": files}
    tmp = manifest.with_name(f".{manifest.name}.{os.getpid()}")
    tmp.write_text(json.dumps(record), encoding="utf-8")
    os.replace(tmp, manifest)
    if folder.exists():
        if _verified(folder, manifest, digest) is not None:
            return  # another run published the same archive meanwhile
        _discard(folder)
    try:
        os.rename(extracted, folder)
    except OSError:
        if _verified(folder, manifest, digest) is None:
            raise


def _compile_bytecode(folder: Path) -> None:
    """Bytecode of the FMU's Python code, written once with the entry (read by every later import,
    also where PYTHONDONTWRITEBYTECODE keeps Python from writing it); a failure costs only speed."""
    resources = folder / "resources"
    if resources.is_dir():
        with contextlib.suppress(Exception):
            compileall.compile_dir(str(resources), quiet=2, workers=1)


def _prune(fmus: Path, keep: Path) -> None:
    """Remove the least recently used entries beyond MAX_ENTRIES (manifest first: then a miss);
    none used within the last hour (a run may still import from it)."""
    try:
        manifests = sorted(fmus.glob("*.json"), key=lambda p: p.stat().st_mtime)
        now = time.time()
        for old in manifests[: max(0, len(manifests) - MAX_ENTRIES)]:
            if old == keep or now - old.stat().st_mtime < MIN_AGE_S:
                continue
            with contextlib.suppress(OSError):
                old.unlink()
            _discard(old.with_suffix(""))
    except OSError:
        return


def _discard(folder: Path) -> None:
    """Remove a spoiled folder: renamed away first, so no other run sees it half removed."""
    aside = folder.with_name(f".trash-{folder.name}-{os.getpid()}")
    try:
        os.rename(folder, aside)
    except OSError:
        return
    shutil.rmtree(aside, ignore_errors=True)


def _verified(folder: Path, manifest: Path, digest: str) -> dict | None:
    """The manifest (`n_entries`, `files`: path, size, CRC-32) if `folder` holds exactly its files
    (sizes and CRC-32 of the contents) plus bytecode; else None."""
    try:
        record = json.loads(manifest.read_text(encoding="utf-8"))
        if record.get("format") != _FORMAT or record.get("archive_sha256") != digest:
            return None
        files = [(str(name), int(size), int(crc)) for name, size, crc in record["files"]]
        n_entries = int(record["n_entries"])
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    if not folder.is_dir():
        return None
    expected = {name: (size, crc) for name, size, crc in files}
    seen = 0
    try:
        for dirpath, _dirs, names in os.walk(folder):
            rel_dir = os.path.relpath(dirpath, folder)
            for name in names:
                rel = name if rel_dir == "." else f"{rel_dir}/{name}"
                want = expected.get(rel)
                if want is None:
                    if os.path.basename(dirpath) == "__pycache__" and ".pyc" in name:
                        continue  # bytecode written by the Python that imported the FMU's code
                    return None
                path = os.path.join(dirpath, name)
                if os.path.islink(path) or os.path.getsize(path) != want[0] or _crc32(path) != want[1]:
                    return None
                seen += 1
    except OSError:
        return None
    return {"n_entries": n_entries, "files": files} if seen == len(expected) else None


def _crc32(path: str) -> int:
    crc = 0
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            crc = zlib.crc32(chunk, crc)
    return crc


# ---------------------------------------------------------------- schema validation, once per content
@functools.cache
def _fmpy_version() -> str | None:
    """fmpy's version: its `__version__` (fmpy is imported by every run anyway; the installed
    package's metadata, found by a slower scan of sys.path, when fmpy has no such attribute)."""
    try:
        import fmpy

        found = getattr(fmpy, "__version__", None)
        if isinstance(found, str) and found:
            return found
        from importlib.metadata import version

        return version("fmpy")
    except Exception:  # noqa: BLE001 - no version known
        return None


def _valid_marker(model_description: bytes) -> Path | None:
    root = cache_root()
    if root is None:
        return None
    fmpy_version = _fmpy_version()
    if fmpy_version is None:  # no version known: no memo
        return None
    key = hashlib.sha256(f"fmpy {fmpy_version}\n".encode() + model_description).hexdigest()
    return root / "valid" / key


def known_valid(model_description: bytes) -> bool:
    """True if a modelDescription.xml of exactly these bytes passed fmpy's validation (schema and
    model checks, this fmpy version) before: fmpy's validation depends on nothing else."""
    marker = _valid_marker(model_description)
    return marker is not None and marker.is_file()


def remember_valid(model_description: bytes) -> None:
    """Record that these bytes passed fmpy's validation (nothing happens if the cache is unusable)."""
    marker = _valid_marker(model_description)
    if marker is not None:
        with contextlib.suppress(OSError):
            marker.parent.mkdir(parents=True, exist_ok=True)
            marker.touch()
