"""Seeded fuzzing of an FMU's modelDescription.xml and binary checks (a built FMU mutated here)."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import pytest
from fuzz_support import FUZZ, NASTY, outcome, xml_attr
from hypothesis import given
from hypothesis import strategies as st

from harness.binary_check import check_binary
from harness.fmu import read_model

FMU = Path(__file__).resolve().parents[2] / "build" / "fmus" / "Setpoint.fmu"
pytestmark = pytest.mark.skipif(not FMU.is_file(), reason="needs build/fmus/Setpoint.fmu (make build)")
ATTRS = ("valueReference", "start", "causality", "variability", "modelIdentifier", "fmiVersion", "name",
         "guid", "unit", "dependencies", "index", "initial")


@pytest.fixture(scope="module")
def unpacked(tmp_path_factory) -> Path:
    """The FMU unpacked once; the tests rewrite its modelDescription.xml (the original is kept)."""
    root = tmp_path_factory.mktemp("setpoint")
    with zipfile.ZipFile(FMU) as zf:
        zf.extractall(root)
    (root / "original.xml").write_bytes((root / "modelDescription.xml").read_bytes())
    return root


def _check(root: Path, text: bytes) -> None:
    (root / "modelDescription.xml").write_bytes(text)

    def both() -> None:
        model = read_model(root, "Setpoint.fmu")
        check_binary(root, model.model_identifier, "Setpoint.fmu")

    outcome(both)


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(ATTRS), st.integers(0, 400), NASTY), min_size=1, max_size=3))
def test_model_description_attributes(unpacked, edits):
    text = (unpacked / "original.xml").read_text()
    for attr, nth, value in edits:
        hits = list(re.finditer(rf'{attr}="[^"]*"', text))
        if hits:
            m = hits[nth % len(hits)]
            text = text[:m.start()] + f'{attr}="{xml_attr(value)}"' + text[m.end():]
    _check(unpacked, text.encode("utf-8", "surrogatepass"))


@FUZZ
@given(st.lists(st.tuples(st.integers(0, 1 << 20), st.binary(min_size=1, max_size=6)), min_size=1,
                max_size=4))
def test_model_description_bytes(unpacked, edits):
    data = bytearray((unpacked / "original.xml").read_bytes())
    for pos, new in edits:
        pos %= len(data)
        data[pos:pos + len(new)] = new
    _check(unpacked, bytes(data))
