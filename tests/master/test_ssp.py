"""Archive safety, hardened XML, schema validation and the SSD/SSV writer (no FMU needed)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from buildtools.ssp_write import SystemWriter, write_ssv
from harness.errors import HarnessError, ProblemsError
from harness.ssp import parse_xml, read_scenario, safe_extract, schema_problems


def _zip(path: Path, entries: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
    return path


def test_safe_extract_writes_inside_the_folder(tmp_path):
    z = _zip(tmp_path / "a.zip", {"a/b.txt": b"1", "c.txt": b"22"})
    out = safe_extract(z, tmp_path / "out")
    assert (out / "a" / "b.txt").read_bytes() == b"1" and (out / "c.txt").read_bytes() == b"22"


@pytest.mark.parametrize("name", ["../x", "/abs/x", "a/../../x", "C:/x", "a\\x"])
def test_safe_extract_refuses_unsafe_names_before_writing(tmp_path, name):
    z = _zip(tmp_path / "a.zip", {"ok.txt": b"1", name: b"2"})
    with pytest.raises(HarnessError, match="unsafe entry path"):
        safe_extract(z, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_safe_extract_refuses_oversized_archives(tmp_path):
    z = _zip(tmp_path / "a.zip", {"big.bin": b"\0" * 100_000})
    with pytest.raises(HarnessError, match="100000 bytes unpacked exceed .* limit of 1000 bytes"):
        safe_extract(z, tmp_path / "out", max_bytes=1000)
    z = _zip(tmp_path / "b.zip", {f"f{i}": b"" for i in range(20)})
    with pytest.raises(HarnessError, match="20 entries exceed .* limit of 10 entries"):
        safe_extract(z, tmp_path / "out2", max_entries=10)


def test_safe_extract_refuses_symlinks(tmp_path):
    info = zipfile.ZipInfo("link")
    info.external_attr = 0o120777 << 16
    with zipfile.ZipFile(tmp_path / "l.zip", "w") as zf:
        zf.writestr(info, "/etc/passwd")
    with pytest.raises(HarnessError, match="symbolic link"):
        safe_extract(tmp_path / "l.zip", tmp_path / "out")


def test_parser_expands_no_entities_and_reads_no_external_files(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOPSECRET")
    doc = tmp_path / "x.xml"
    doc.write_text(f'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY s SYSTEM "file://{secret}">]><r>&s;</r>')
    with pytest.raises(HarnessError, match="DOCTYPE"):
        parse_xml(doc, "x.xml")
    doc.write_text("<r><a></r>")
    with pytest.raises(HarnessError) as err:
        parse_xml(doc, "x.xml")
    assert "malformed XML" in str(err.value) and "line 1" in str(err.value)


def _system() -> SystemWriter:
    w = SystemWriter("s", start=0.5, stop=2.0, step=1e-3)
    w.component("a", "resources/A.fmu", [("y", "output", "Real", "m")], parameters="p.ssv", step=4e-3)
    w.component("b", "resources/B.fmu", [("u", "input", "Real", "m"), ("n", "input", "Integer", None)])
    w.connect("a", "y", "b", "u")
    return w


def test_writer_output_validates_and_reads_back(tmp_path):
    ssd = _system().write(tmp_path)
    write_ssv(
        tmp_path / "p.ssv", "p", [("k", 2.5, "N/m"), ("n", 3, None), ("on", True, None), ("s", "x", None)]
    )
    assert schema_problems(parse_xml(ssd, "ssd"), "SystemStructureDescription.xsd", "ssd") == []
    ssv_tree = parse_xml(tmp_path / "p.ssv", "ssv")
    assert schema_problems(ssv_tree, "SystemStructureParameterValues.xsd", "ssv") == []
    sc = read_scenario(tmp_path, "s")
    assert sc.problems == []
    assert (sc.start_time, sc.stop_time, sc.step_size) == (0.5, 2.0, 1e-3)
    assert list(sc.components) == ["a", "b"]
    assert sc.components["a"].step_size_hint == 4e-3
    assert sc.components["b"].connectors["n"].type == "Integer"
    assert sc.units["m"] == {"m": 1.0}
    assert str(sc.connections[0]) == "a.y -> b.u"
    params = {p.name: p.value for p in sc.parameter_sets["p.ssv"].parameters}
    assert params == {"k": 2.5, "n": 3, "on": True, "s": "x"}


def test_schema_violations_carry_the_line(tmp_path):
    ssd = _system().write(tmp_path)
    ssd.write_text(ssd.read_text().replace('kind="input"', 'kind="bogus"'))
    with pytest.raises(ProblemsError) as err:
        read_scenario(tmp_path, "s")
    assert all(p.element.startswith("line ") for p in err.value.problems)
    assert "bogus" in str(err.value)


def test_binding_source_outside_the_archive_is_a_problem(tmp_path):
    w = _system()
    w.components[0].parameters = "../p.ssv"
    w.write(tmp_path)
    sc = read_scenario(tmp_path, "s")
    assert any("points outside the archive" in p.message for p in sc.problems)


def test_the_archive_reads_with_libcosim_conventions(tmp_path):
    """The OSP annotation layout libcosim's ssp_parser expects (osp:Algorithm/osp:FixedStepAlgorithm)."""
    from lxml import etree

    tree = etree.parse(str(_system().write(tmp_path)))
    ns = {
        "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
        "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
        "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    }
    alg = tree.find(
        "ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation/osp:Algorithm/osp:FixedStepAlgorithm", ns
    )
    assert alg is not None and float(alg.get("baseStepSize")) == 1e-3
    hint = tree.find(
        "ssd:System/ssd:Elements/ssd:Component/ssd:Annotations/ssc:Annotation/osp:StepSizeHint", ns
    )
    assert hint is not None and float(hint.get("value")) == 4e-3


def test_schema_check_is_skipped_only_for_content_that_passed_before(tmp_path, monkeypatch):
    """The memo (harness.extract_cache's valid markers) keys on the document's content: a valid SSD
    is not validated again (the schema loader is made to fail), a changed one is, and an invalid one
    is reported however often it is read."""
    import harness.ssp.safe_xml as safe_xml

    monkeypatch.setenv("STEWART_COSIM_CACHE", str(tmp_path / "cache"))
    ssd = _system().write(tmp_path / "a")
    assert schema_problems(parse_xml(ssd, "ssd"), "SystemStructureDescription.xsd", "ssd") == []
    load_schema = safe_xml._schema

    def no_schema(name):
        raise AssertionError(f"schema {name} loaded for content that passed before")

    monkeypatch.setattr(safe_xml, "_schema", no_schema)
    assert schema_problems(parse_xml(ssd, "ssd"), "SystemStructureDescription.xsd", "ssd") == []
    bad = tmp_path / "a" / "bad.ssd"
    bad.write_text(ssd.read_text().replace('kind="input"', 'kind="bogus"'))
    with pytest.raises(AssertionError, match="schema SystemStructureDescription.xsd loaded"):
        schema_problems(parse_xml(bad, "bad"), "SystemStructureDescription.xsd", "bad")
    monkeypatch.setattr(safe_xml, "_schema", load_schema)
    for _ in range(2):
        found = schema_problems(parse_xml(bad, "bad"), "SystemStructureDescription.xsd", "bad")
        assert found and "bogus" in str(found[0])
