"""Safe archive I/O: extracting untrusted zip archives (an .ssp and the FMUs in it) and paths in them.

An archive is untrusted input: entries with absolute paths, drive letters, backslashes or `..` are
refused before anything is written, and so are symbolic links, encrypted entries, compression
methods other than stored/deflate/bzip2/lzma, names longer than `MAX_NAME_BYTES` per part or
`MAX_PATH_CHARS` in all, deeper than `MAX_DEPTH`, given twice or used both as a file and as a
folder. The unpacked size and the number of entries are limited, in total over the `.ssp` and every
FMU extracted from it (`ExtractionBudget`; checked against the headers and again while writing).
Any failure of the zip reader (corrupt data, bad headers) is one HarnessError naming the archive
and the entry.
"""

from __future__ import annotations

import shutil
import stat
import struct
import zipfile
import zlib
from pathlib import Path, PurePosixPath

from harness.errors import HarnessError

#: Limits for untrusted archives (an .ssp and the FMUs inside it).
MAX_UNPACKED_BYTES = 512 * 1024 * 1024
MAX_ENTRIES = 20_000
MAX_NAME_BYTES = 255  # one path part (the usual file-system limit)
MAX_PATH_CHARS = 1024
MAX_DEPTH = 32
_CHUNK = 1 << 20
_METHODS = (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2, zipfile.ZIP_LZMA)
#: What Python's zip reader raises on hostile or corrupt input.
_ZIP_ERRORS = (
    zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError, RuntimeError,
    NotImplementedError, UnicodeError, zlib.error, struct.error, KeyError, IndexError, OverflowError,
)
try:
    import lzma

    _ZIP_ERRORS += (lzma.LZMAError,)
except ImportError:  # pragma: no cover
    pass


class ExtractionBudget:
    """Bytes and entries left for everything one run extracts (the .ssp and its FMUs together)."""

    def __init__(self, max_bytes: int = MAX_UNPACKED_BYTES, max_entries: int = MAX_ENTRIES) -> None:
        self.max_bytes = max_bytes
        self.max_entries = max_entries
        self.bytes_left = max_bytes
        self.entries_left = max_entries

    def take_entries(self, n: int, label: str) -> None:
        if n > self.entries_left:
            raise HarnessError(
                f"archive refused: {n} entries exceed what is left of the limit of {self.max_entries} "
                "entries for the whole run", label,
            )
        self.entries_left -= n

    def check_declared(self, n_bytes: int, label: str) -> None:
        if n_bytes > self.bytes_left:
            raise HarnessError(
                f"archive refused: {n_bytes} bytes unpacked exceed what is left ({self.bytes_left}) of the "
                f"limit of {self.max_bytes} bytes for the whole run", label,
            )

    def take_bytes(self, n_bytes: int, label: str) -> None:
        if n_bytes > self.bytes_left:
            raise HarnessError(
                f"archive refused: more than {self.max_bytes} bytes unpacked in total", label
            )
        self.bytes_left -= n_bytes


def _check_member(info: zipfile.ZipInfo, label: str) -> tuple[str, ...]:
    """The normalised path parts of a safe entry; HarnessError for anything else."""
    name = info.filename
    parts = PurePosixPath(name).parts
    if (
        not name
        or "\\" in name
        or name.startswith("/")
        or (parts and ":" in parts[0])
        or any(p == ".." for p in parts)
        or not parts
    ):
        raise HarnessError(f"unsafe entry path {name!r} refused", label, name)
    if any(not ch.isprintable() for ch in name):
        raise HarnessError("entry name with control characters refused", label, name)
    longest = max(len(p.encode("utf-8", "surrogatepass")) for p in parts)
    if len(name) > MAX_PATH_CHARS or longest > MAX_NAME_BYTES:
        raise HarnessError(
            f"entry name too long (more than {MAX_NAME_BYTES} bytes per part or {MAX_PATH_CHARS} in all)",
            label, name,
        )
    if len(parts) > MAX_DEPTH:
        raise HarnessError(f"entry nested deeper than {MAX_DEPTH} folders refused", label, name)
    if stat.S_ISLNK(info.external_attr >> 16):
        raise HarnessError(f"symbolic link entry {name!r} refused", label, name)
    if info.flag_bits & 0x1:
        raise HarnessError("encrypted entry refused", label, name)
    if info.compress_type not in _METHODS:
        raise HarnessError(f"unsupported compression method {info.compress_type}", label, name)
    return parts


def _check_layout(infos: list[zipfile.ZipInfo], label: str) -> list[tuple[zipfile.ZipInfo, tuple[str, ...]]]:
    """Every entry checked; no path given twice, no file that is also a folder of another entry."""
    entries = [(info, _check_member(info, label)) for info in infos]
    files: dict[tuple[str, ...], str] = {}
    folders: dict[tuple[str, ...], str] = {}
    for info, parts in entries:
        for i in range(1, len(parts)):
            folders.setdefault(parts[:i], info.filename)
        if info.is_dir():
            folders.setdefault(parts, info.filename)
        elif parts in files:
            raise HarnessError(f"entry given twice (also as {files[parts]!r})", label, info.filename)
        else:
            files[parts] = info.filename
    for parts, name in files.items():
        if parts in folders:
            raise HarnessError(f"entry is a file and also the folder of {folders[parts]!r}", label, name)
    return entries


def safe_extract(
    archive: Path,
    dest: Path,
    label: str | None = None,
    max_bytes: int = MAX_UNPACKED_BYTES,
    max_entries: int = MAX_ENTRIES,
    budget: ExtractionBudget | None = None,
) -> Path:
    """Extract the zip `archive` into `dest`, refusing unsafe or oversized archives before writing.

    `budget` (shared by everything a run extracts) overrides `max_bytes`/`max_entries`.
    """
    label = label or archive.name
    budget = budget or ExtractionBudget(max_bytes, max_entries)
    try:
        zf = zipfile.ZipFile(archive)
    except _ZIP_ERRORS as err:
        raise HarnessError(f"not a readable zip archive: {_reason(err)}", label) from None
    with zf:
        try:
            infos = zf.infolist()
            budget.take_entries(len(infos), label)
            budget.check_declared(sum(i.file_size for i in infos), label)
            entries = _check_layout(infos, label)
        except _ZIP_ERRORS as err:
            raise HarnessError(f"not a readable zip archive: {_reason(err)}", label) from None
        try:
            dest.mkdir(parents=True, exist_ok=True)
            root = dest.resolve()
        except OSError as err:
            raise HarnessError(f"cannot create the extraction folder: {_reason(err)}", label) from None
        for info, parts in entries:
            target = root.joinpath(*parts)
            try:
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                with zf.open(info) as src, open(target, "xb") as out:
                    while chunk := src.read(_CHUNK):
                        budget.take_bytes(len(chunk), label)
                        out.write(chunk)
            except _ZIP_ERRORS as err:
                reason = _reason(err)
                raise HarnessError(f"corrupt or unusable entry: {reason}", label, info.filename) from None
    return dest


def _reason(err: BaseException) -> str:
    """An exception as a short reason (OSErrors without the file name, which the caller gives)."""
    if isinstance(err, OSError) and err.strerror:
        return err.strerror
    text = str(err) or type(err).__name__
    return text if isinstance(err, zipfile.BadZipFile | HarnessError) else f"{type(err).__name__}: {text}"


def open_archive(
    path: Path, workdir: Path, max_bytes: int = MAX_UNPACKED_BYTES, budget: ExtractionBudget | None = None
) -> Path:
    """The folder holding the archive's files: `path` itself, or `path` (an .ssp) extracted in `workdir`."""
    if path.is_dir():
        return path
    if not path.exists():
        raise HarnessError("no such file or directory", str(path))
    if not path.is_file():
        raise HarnessError("not a file or a folder", str(path))
    target = workdir / "ssp"
    if target.exists():
        shutil.rmtree(target)
    return safe_extract(path, target, path.name, max_bytes=max_bytes, budget=budget)


def is_file(path: Path) -> bool:
    """`path.is_file()`, False when the path cannot even be examined (too long, a loop, ...)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def resolve_source(root: Path, source: str) -> Path | None:
    """The file a relative URI inside the archive names, or None if it points outside."""
    if "://" in source or source.startswith("/") or "\\" in source or "\0" in source:
        return None
    parts = PurePosixPath(source).parts
    if any(p == ".." for p in parts) or (parts and ":" in parts[0]):
        return None
    return root / source
