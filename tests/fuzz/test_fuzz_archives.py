"""Seeded fuzzing of the archive extraction, and a fixed list of hostile archives built here.

Every archive is either extracted inside the destination folder or refused with one HarnessError
line; nothing is ever written outside the destination, no symbolic link is created, and the
extraction limits hold in total over several archives of one run.
"""

from __future__ import annotations

import io
import struct
import tempfile
import warnings
import zipfile
import zlib
from pathlib import Path

import pytest
from fuzz_support import FUZZ, outcome, tree_snapshot
from hypothesis import given
from hypothesis import strategies as st

from harness.errors import HarnessError
from harness.ssp import ExtractionBudget, read_scenario, safe_extract
from harness.validate import load_models


def _zip(entries: list[tuple[str | zipfile.ZipInfo, bytes]], method: int = zipfile.ZIP_DEFLATED) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", method) as zf:
        for name, data in entries:
            zf.writestr(name, data)
    return buf.getvalue()


def _patch_headers(data: bytes, offset_local: int, offset_central: int, fmt: str, value: int) -> bytes:
    """Set a field of every local (PK\\3\\4) and central (PK\\1\\2) header."""
    out = bytearray(data)
    for sig, off in ((b"PK\x03\x04", offset_local), (b"PK\x01\x02", offset_central)):
        pos = out.find(sig)
        while pos >= 0:
            struct.pack_into(fmt, out, pos + off, value)
            pos = out.find(sig, pos + 4)
    return bytes(out)


def _extract(data: bytes, budget: ExtractionBudget | None = None) -> object:
    """Extract `data` in a fresh folder; assert nothing escaped; the outcome."""
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "in.zip").write_bytes(data)
        (root / "outside.txt").write_text("x")
        before = tree_snapshot(root)
        result = outcome(safe_extract, root / "in.zip", root / "out", "in.zip", 1 << 20, 200, budget)
        after = {p for p in tree_snapshot(root) if not p.startswith("out/") and p != "out"}
        assert after == before, after ^ before
        assert (root / "outside.txt").read_text() == "x"
        for p in (root / "out").rglob("*") if (root / "out").exists() else ():
            assert not p.is_symlink() and p.resolve().is_relative_to((root / "out").resolve())
        return result


def _member(name: str, **attrs) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name)
    for k, v in attrs.items():
        setattr(info, k, v)
    return info


def _undecodable_name() -> bytes:
    data = _zip([("zz.txt", b"1")])
    data = _patch_headers(data, 6, 8, "<H", 0x800)  # "names are UTF-8"
    return data.replace(b"zz.txt", b"\xff\xfe.txt")


def _corrupt_deflate() -> bytes:
    data = bytearray(_zip([("a.txt", bytes(range(256)) * 40)]))
    start = data.find(b"a.txt") + len("a.txt")
    data[start + 20:start + 60] = b"\xff" * 40
    return bytes(data)


def _lying_size() -> bytes:
    """Headers declaring 10 bytes for an entry of 3 MiB."""
    data = _zip([("big.bin", b"\0" * (3 << 20))])
    return _patch_headers(data, 22, 24, "<I", 10)


HOSTILE = {
    "file and folder collide": (_zip([("a", b"1"), ("a/b", b"2")]), "is a file and also the folder"),
    "folder entry and file": (_zip([("a/", b""), ("a", b"2")]), "is a file and also the folder"),
    "name given twice": (_zip([("x.txt", b"1"), ("./x.txt", b"2")]), "entry given twice"),
    "name part too long": (_zip([("a" * 300, b"1")]), "entry name too long"),
    "path too long": (_zip([("/".join(["abcdefgh"] * 30) + "/" + "c" * 900, b"1")]), "entry name too long"),
    "nested too deep": (_zip([("/".join(["d"] * 40) + "/f", b"1")]), "nested deeper than 32"),
    "encrypted entry": (_patch_headers(_zip([("s.txt", b"secret")]), 6, 8, "<H", 1), "encrypted entry"),
    "unknown compression": (_patch_headers(_zip([("c.txt", b"1")]), 8, 10, "<H", 99),
                            "unsupported compression method 99"),
    "undecodable name": (_undecodable_name(), "not a readable zip archive"),
    "corrupt deflate data": (_corrupt_deflate(), "corrupt or unusable entry"),
    "declared size lies": (_lying_size(), "in.zip"),
    "zip bomb": (_zip([("z.bin", b"\0" * (4 << 20))]), "bytes unpacked exceed"),
    "too many entries": (_zip([(f"f{i}", b"") for i in range(300)]), "entries exceed"),
    "symbolic link": (_zip([(_member("l", external_attr=0o120777 << 16), b"/etc/passwd")]), "symbolic link"),
    "absolute path": (_zip([("/tmp/harness_fuzz_abs", b"1")]), "unsafe entry path"),
    "parent folder": (_zip([("a/../../x", b"1")]), "unsafe entry path"),
    "backslash": (_zip([("a\\..\\x", b"1")]), "unsafe entry path"),
    "drive letter": (_zip([("C:/x", b"1")]), "unsafe entry path"),
    "control character": (_zip([("a\x07b", b"1")]), "control characters"),
    "not a zip": (b"hello, not a zip", "not a readable zip archive"),
    "empty file": (b"", "not a readable zip archive"),
    "truncated zip": (_zip([("a.txt", b"x" * 5000)], zipfile.ZIP_STORED)[:3000],
                      "not a readable zip archive"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_archive_is_refused_in_one_line(case):
    data, fragment = HOSTILE[case]
    result = _extract(data)
    assert isinstance(result, HarnessError), case
    assert fragment in str(result), (case, str(result))


def test_the_limit_holds_in_total_over_several_archives():
    budget = ExtractionBudget(max_bytes=5 << 20)
    one = _zip([("b.bin", b"\0" * (2 << 20))])
    results = [_extract(one, budget) for _ in range(3)]
    assert [isinstance(r, HarnessError) for r in results] == [False, False, True]
    assert "for the whole run" in str(results[2])


@pytest.mark.parametrize("cache", ["off", "on"])
def test_one_fmu_named_by_several_spellings_is_extracted_once(tmp_path, monkeypatch, cache):
    from fuzz_support import SSD, SSD_FIELDS, SSV, SSV_FIELDS

    from harness.extract_cache import CACHE_ENV

    monkeypatch.setenv(CACHE_ENV, "off" if cache == "off" else str(tmp_path / "cache"))

    root = tmp_path / "arch"
    (root / "resources").mkdir(parents=True)
    (root / "resources" / "A.fmu").write_bytes(_zip([("f.bin", b"\0" * (3 << 20))]))
    (root / "resources" / "B.fmu").write_bytes(_zip([("g.bin", b"1")]))
    (root / "a.ssv").write_text(SSV.format(**SSV_FIELDS))
    ssd = SSD.format(**SSD_FIELDS).replace('source="resources/B.fmu"', 'source="./resources//A.fmu"')
    (root / "SystemStructure.ssd").write_text(ssd)
    scenario = read_scenario(root, "arch")
    work = tmp_path / "work"
    budget = ExtractionBudget(max_bytes=4 << 20)  # room for one copy only
    _, problems = load_models(scenario, work, budget)
    extracted = work / "fmus" if cache == "off" else tmp_path / "cache" / "fmus"
    assert len([p for p in extracted.iterdir() if p.is_dir()]) == 1
    assert all("bytes unpacked" not in str(p) for p in problems), problems  # one copy, under the limit
    assert budget.bytes_left == (4 << 20) - (3 << 20)


NAMES = st.lists(st.sampled_from(list("ab./\\:~ \x00\x01é") + ["..", "/..", "CON"]), min_size=1,
                 max_size=12).map("".join)


@FUZZ
@given(
    st.lists(st.tuples(NAMES, st.binary(max_size=64), st.booleans()), min_size=1, max_size=6),
    st.lists(st.tuples(st.integers(0, 4096), st.binary(min_size=1, max_size=4)), max_size=4),
)
def test_random_archives_extract_inside_or_are_refused(entries, edits):
    buf = io.BytesIO()
    with warnings.catch_warnings(), zipfile.ZipFile(buf, "w") as zf:
        warnings.simplefilter("ignore", UserWarning)  # duplicate names are part of the corpus
        for name, data, is_link in entries:
            info = _member(name, compress_type=zipfile.ZIP_DEFLATED)
            if is_link:
                info.external_attr = 0o120777 << 16
            zf.writestr(info, data)
    data = bytearray(buf.getvalue())
    for pos, new in edits:
        pos %= len(data)
        data[pos:pos + len(new)] = new
    _extract(bytes(data))


@FUZZ
@given(st.binary(max_size=2048))
def test_random_bytes_after_a_zip_signature(tail):
    _extract(b"PK\x03\x04" + tail)
    _extract(zlib.compress(tail))
