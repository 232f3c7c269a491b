"""Seeded fuzzing of the SSD and SSV readers and the FMU-free checks of `harness run`.

Every example ends in a result or in HarnessError/ProblemsError whose every line is one bounded,
printable line; any other exception (a traceback for the user) fails the test.
"""

from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path

from fuzz_support import FUZZ, NASTY, SSD, SSD_FIELDS, SSV, SSV_FIELDS, assert_one_line, outcome, xml_attr
from hypothesis import given
from hypothesis import strategies as st

from harness.errors import HarnessError
from harness.master import VarInfo
from harness.run import _step_advice
from harness.ssp import binding_parameters, read_scenario
from harness.validate import check_experiment, check_names, coerce, decimations


def _pipeline(root: Path, step_option: float | None) -> object:
    scenario = read_scenario(root, "fuzz")
    problems = list(scenario.problems) + check_names(scenario)
    start = scenario.start_time if scenario.start_time is not None else 0.0
    step = step_option if step_option is not None else scenario.step_size
    problems += check_experiment("fuzz", start, scenario.stop_time, step)
    problems += _step_advice(step_option, scenario, problems)
    problems += decimations(scenario, step)[1]
    for comp in scenario.components.values():
        for name, p, _file in binding_parameters(scenario, comp):
            with contextlib.suppress(ValueError, OverflowError):  # check_parameters reports them
                coerce(p.value, VarInfo(name, 0, p.type, "parameter"))
    for p in problems:
        assert_one_line(str(p))
    return scenario


def _run(ssd: bytes, ssv: bytes, step_option: float | None = None) -> object:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "SystemStructure.ssd").write_bytes(ssd)
        (root / "a.ssv").write_bytes(ssv)
        return outcome(_pipeline, root, step_option)


def test_the_templates_are_valid():
    result = _run(SSD.format(**SSD_FIELDS).encode(), SSV.format(**SSV_FIELDS).encode())
    assert not isinstance(result, HarnessError) and not result.problems


@FUZZ
@given(st.dictionaries(st.sampled_from(sorted(SSD_FIELDS)), NASTY, min_size=1, max_size=4),
       st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True)))
def test_ssd_attribute_values(fields, step_option):
    text = SSD.format(**{**SSD_FIELDS, **{k: xml_attr(v) for k, v in fields.items()}})
    _run(text.encode("utf-8", "surrogatepass"), SSV.format(**SSV_FIELDS).encode(), step_option)


@FUZZ
@given(st.dictionaries(st.sampled_from(sorted(SSV_FIELDS)), NASTY, min_size=1, max_size=3))
def test_ssv_attribute_values(fields):
    text = SSV.format(**{**SSV_FIELDS, **{k: xml_attr(v) for k, v in fields.items()}})
    _run(SSD.format(**SSD_FIELDS).encode(), text.encode("utf-8", "surrogatepass"))


def _mutate(data: bytes, edits: list[tuple[int, int, bytes]]) -> bytes:
    out = bytearray(data)
    for pos, cut, insert in edits:
        pos %= max(len(out), 1)
        out[pos:pos + cut] = insert
    return bytes(out)


EDITS = st.lists(st.tuples(st.integers(0, 1 << 16), st.integers(0, 8), st.binary(max_size=8)), min_size=1,
                 max_size=6)


@FUZZ
@given(EDITS, st.booleans())
def test_byte_mutations_of_the_ssd_and_ssv(edits, in_ssd):
    ssd, ssv = SSD.format(**SSD_FIELDS).encode(), SSV.format(**SSV_FIELDS).encode()
    if in_ssd:
        ssd = _mutate(ssd, edits)
    else:
        ssv = _mutate(ssv, edits)
    _run(ssd, ssv)
