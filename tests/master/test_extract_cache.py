"""The extraction cache (harness/extract_cache.py): a verified folder is reused, anything that does
not match the archive is extracted anew, and an unusable cache falls back to the run's folder."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from harness import extract_cache
from harness.errors import HarnessError
from harness.ssp import ExtractionBudget

FILES = {
    "modelDescription.xml": b"<fmiModelDescription/>",
    "binaries/linux64/m.so": b"\x7fELF" + bytes(range(256)),
    "resources/m.py": b"X = 1\n",
}


def _archive(path: Path, files: dict[str, bytes] = FILES) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    return path


def _contents(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in folder.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
    }


@pytest.fixture()
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    root = tmp_path / "cache"
    monkeypatch.setenv(extract_cache.CACHE_ENV, str(root))
    return root


def _extract(archive: Path, tmp_path: Path, name: str = "run") -> Path:
    return extract_cache.extract_fmu(archive, tmp_path / name, "m.fmu", ExtractionBudget())


def test_a_second_extraction_reuses_the_verified_folder(cache: Path, tmp_path: Path) -> None:
    archive = _archive(tmp_path / "m.fmu")
    first = _extract(archive, tmp_path)
    assert first.parent == cache / "fmus" and _contents(first) == FILES
    assert list((first / "resources" / "__pycache__").glob("m.*.pyc"))  # bytecode compiled once
    (first / "resources" / "__pycache__" / "seen.cpython-311.pyc").write_bytes(b"")  # not removed if reused
    second = _extract(archive, tmp_path, "run2")
    assert second == first and (first / "resources" / "__pycache__" / "seen.cpython-311.pyc").exists()
    assert not (tmp_path / "run").exists() and not (tmp_path / "run2").exists()


@pytest.mark.parametrize(
    "spoil",
    [
        lambda f: (f / "resources" / "m.py").write_bytes(b"X = 2\n"),  # same size, other content
        lambda f: (f / "resources" / "m.py").write_bytes(b"X = 1\n# more\n"),
        lambda f: (f / "resources" / "extra.py").write_bytes(b""),  # a file the archive does not hold
        lambda f: (f / "binaries" / "linux64" / "m.so").unlink(),
    ],
    ids=["content", "size", "extra-file", "missing-file"],
)
def test_a_folder_unlike_the_archive_is_extracted_anew(cache: Path, tmp_path: Path, spoil) -> None:
    archive = _archive(tmp_path / "m.fmu")
    folder = _extract(archive, tmp_path)
    spoil(folder)
    again = _extract(archive, tmp_path, "run2")
    assert _contents(again) == FILES


def test_a_changed_archive_gets_its_own_folder(cache: Path, tmp_path: Path) -> None:
    first = _extract(_archive(tmp_path / "m.fmu"), tmp_path)
    changed = {**FILES, "resources/m.py": b"X = 3\n"}
    second = _extract(_archive(tmp_path / "m.fmu", changed), tmp_path, "run2")
    assert second != first and _contents(second) == changed and _contents(first) == FILES


def test_switched_off_or_unusable_cache_extracts_into_the_run_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    archive = _archive(tmp_path / "m.fmu")
    monkeypatch.setenv(extract_cache.CACHE_ENV, "off")
    assert _extract(archive, tmp_path, "off") == tmp_path / "off"
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(extract_cache.CACHE_ENV, str(blocker / "cache"))  # cannot be created (read-only alike)
    folder = _extract(archive, tmp_path, "fallback")
    assert folder == tmp_path / "fallback" and _contents(folder) == FILES


def test_the_budget_is_charged_on_a_hit_as_on_a_miss(cache: Path, tmp_path: Path) -> None:
    archive = _archive(tmp_path / "m.fmu")
    total = sum(len(d) for d in FILES.values())
    budgets = [ExtractionBudget(), ExtractionBudget()]
    for i, budget in enumerate(budgets):
        extract_cache.extract_fmu(archive, tmp_path / f"r{i}", "m.fmu", budget)
    assert [b.bytes_left for b in budgets] == [budgets[0].max_bytes - total] * 2
    assert budgets[0].entries_left == budgets[1].entries_left
    with pytest.raises(HarnessError, match="archive refused"):
        extract_cache.extract_fmu(archive, tmp_path / "small", "m.fmu", ExtractionBudget(max_bytes=total - 1))


def test_validation_is_remembered_per_content(cache: Path) -> None:
    assert not extract_cache.known_valid(b"<a/>")
    extract_cache.remember_valid(b"<a/>")
    assert extract_cache.known_valid(b"<a/>") and not extract_cache.known_valid(b"<a />")


@pytest.mark.parametrize("min_age, first_kept", [(0.0, False), (3600.0, True)])
def test_least_recently_used_entries_go_unless_used_lately(
    cache: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, min_age: float, first_kept: bool
) -> None:
    monkeypatch.setattr(extract_cache, "MAX_ENTRIES", 1)
    monkeypatch.setattr(extract_cache, "MIN_AGE_S", min_age)
    first = _extract(_archive(tmp_path / "a.fmu"), tmp_path, "a")
    second = _extract(_archive(tmp_path / "b.fmu", {**FILES, "resources/m.py": b"X = 4\n"}), tmp_path, "b")
    assert second.is_dir() and first.is_dir() == first_kept
