"""Bad input, faults and untrusted archives through the CLI: one-line errors, no tracebacks."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from e2e_support import (
    GAIN_CONNECTORS,
    assert_one_line_error,
    chain_system,
    make_folder,
    run_cli,
    write_parameters,
)

from buildtools.ssp_write import write_ssv
from harness.recorder import read_csv

SSD = "SystemStructure.ssd"


def _edit(folder: Path, old: str, new: str, name: str = SSD) -> None:
    path = folder / name
    text = path.read_text()
    assert old in text, text
    path.write_text(text.replace(old, new, 1))


def test_malformed_xml(chain_folder):
    folder = chain_folder()
    _edit(folder, "</ssd:Elements>", "</ssd:Element>")
    line = assert_one_line_error(run_cli("run", folder), "malformed XML", f"chain/{SSD}", "line ")
    assert "Traceback" not in line


def test_schema_violation_names_the_line(chain_folder):
    folder = chain_folder()
    _edit(folder, 'kind="output"', 'kind="sideways"')
    assert_one_line_error(run_cli("run", folder), "schema violation", SSD, "line 7", "sideways")


def test_schema_violation_in_an_ssv(chain_folder):
    folder = chain_folder()
    _edit(folder, "<ssv:Real", "<ssv:Float", name="gain.ssv")
    assert_one_line_error(run_cli("run", folder), "schema violation", "gain.ssv", "line")


def test_missing_fmu(chain_folder):
    folder = chain_folder()
    (folder / "resources" / "ToyGain.fmu").unlink()
    assert_one_line_error(run_cli("run", folder), "missing FMU resources/ToyGain.fmu", "Component gain", SSD)


def test_unknown_component_and_connector(tmp_path, toy_fmus):
    w = chain_system()
    w.connect("nope", "y", "lag", "w")
    assert_one_line_error(
        run_cli("run", make_folder(tmp_path / "a", toy_fmus, w)),
        "unknown component 'nope'",
        "Connection nope.y -> lag.w",
    )
    w = chain_system()
    w.connect("src", "zz", "lag", "w")
    assert_one_line_error(
        run_cli("run", make_folder(tmp_path / "b", toy_fmus, w)), "declares no connector 'zz'"
    )


def test_connector_missing_in_the_fmu(tmp_path, toy_fmus):
    w = chain_system()
    w.components[1].connectors.append(("v", "input", "Real", "m"))
    assert_one_line_error(
        run_cli("run", make_folder(tmp_path / "a", toy_fmus, w)),
        "FMU ToyGain has no variable 'v'",
        "Connector gain.v",
    )


def test_unknown_parameter(chain_folder):
    folder = chain_folder()
    write_ssv(folder / "gain.ssv", "gain", [("kk", 2.0, "1")])
    assert_one_line_error(run_cli("run", folder), "has no variable 'kk'", "gain.ssv", "Parameter kk")


def test_unknown_parameter_in_set(chain_ssp):
    assert_one_line_error(run_cli("run", chain_ssp, "--set", "gain.kk=1"), "--set", "has no variable 'kk'")
    assert_one_line_error(run_cli("run", chain_ssp, "--set", "gain.k=abc"), "not a valid Real")
    assert_one_line_error(run_cli("run", chain_ssp, "--set", "nobody.k=1"), "unknown component 'nobody'")


def test_type_mismatch(tmp_path, toy_fmus):
    w = chain_system()
    w.components[1].connectors[0] = ("u", "input", "Integer", None)
    assert_one_line_error(
        run_cli("run", make_folder(tmp_path / "a", toy_fmus, w)),
        "type Integer but the FMU variable is Real",
        "Connector gain.u",
    )


def test_unit_mismatch(tmp_path, toy_fmus):
    w = chain_system()
    w.connect("src", "y", "lag", "w")  # m -> N
    assert_one_line_error(
        run_cli("run", make_folder(tmp_path / "a", toy_fmus, w)),
        "unit mismatch: m -> N",
        "Connection src.y -> lag.w",
    )
    w = chain_system()
    w.components[1].connectors[0] = ("u", "input", "Real", "N")  # declared unit differs from the FMU's
    assert_one_line_error(
        run_cli("run", make_folder(tmp_path / "b", toy_fmus, w)), "unit N but the FMU variable has unit m"
    )


def test_input_fed_twice(tmp_path, toy_fmus):
    w = chain_system()
    w.connect("src", "y", "lag", "u")
    assert_one_line_error(
        run_cli("run", make_folder(tmp_path / "a", toy_fmus, w)),
        "input lag.u is fed twice",
        "Connection src.y -> lag.u",
    )


def test_output_to_output_refused(tmp_path, toy_fmus):
    w = chain_system()
    w.connect("src", "y", "gain", "y")
    assert_one_line_error(
        run_cli("run", make_folder(tmp_path / "a", toy_fmus, w)), "gain.y is output, expected an input"
    )


def test_algebraic_loop(tmp_path, toy_fmus):
    w = chain_system()
    w.component("gain2", "resources/ToyGain.fmu", GAIN_CONNECTORS)
    w.connect("gain2", "y", "gain2", "u")
    assert_one_line_error(
        run_cli("run", make_folder(tmp_path / "a", toy_fmus, w)),
        "algebraic loop among gain2",
        "gain2.y -> gain2.u",
    )


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("--step", "0"), "the step must be positive"),
        (("--step=-0.01",), "the step must be positive"),
        (("--stop-time=-1",), "is not after the start time 0"),
        (("--stop-time", "0"), "is not after the start time 0"),
        (("--interval", "0.015"), "multiple of the step"),
    ],
)
def test_bad_experiment_options(chain_ssp, args, fragment):
    assert_one_line_error(run_cli("run", chain_ssp, *args), fragment)


def test_bad_step_in_the_archive(chain_folder):
    folder = chain_folder()
    _edit(folder, 'baseStepSize="0.01"', 'baseStepSize="-0.01"')
    assert_one_line_error(run_cli("run", folder), "the step must be positive", SSD)


def test_step_failure_mid_run_keeps_the_results(chain_ssp, tmp_path):
    out = tmp_path / "f.csv"
    proc = run_cli("run", chain_ssp, "--set", "src.t_fail=0.5", "--output", out, "--quiet")
    assert proc.returncode == 2
    assert_one_line_error(
        proc, "component src", "t=0.5 s", "fmi2Discard", "toy failure requested at t_fail=0.5"
    )
    assert not out.exists()  # the output name is kept for complete runs
    cols = read_csv(tmp_path / "f.partial.csv")
    # the step from 0.5 failed: the rows up to 0.5 are kept
    assert cols["time"][-1] == pytest.approx(0.5) and len(cols["time"]) == 51
    assert sorted(p.name for p in tmp_path.iterdir() if p.suffix == ".csv") == ["f.partial.csv"]


def test_python_exception_in_an_fmu_is_an_error_of_that_call(chain_ssp, tmp_path):
    out = tmp_path / "c.csv"
    proc = run_cli("run", chain_ssp, "--set", "src.t_crash=0.2", "--output", out, "--quiet")
    assert_one_line_error(proc, "component src", "t=0.2 s", "fmi2Error", "RuntimeError: toy crash requested")
    assert read_csv(tmp_path / "c.partial.csv")["time"][-1] == pytest.approx(0.2)


def test_a_bug_in_a_model_is_a_logged_error_not_fatal(chain_ssp, tmp_path):
    out = tmp_path / "b.csv"
    proc = run_cli("run", chain_ssp, "--set", "src.t_bug=0.2", "--output", out, "--quiet")
    assert_one_line_error(proc, "component src", "t=0.2 s", "fmi2Error", "RuntimeError: toy bug requested",
                          "toy_source_fmu")  # the location of the bug
    assert read_csv(tmp_path / "b.partial.csv")["time"][-1] == pytest.approx(0.2)


def test_initialisation_failure_names_the_component(chain_ssp, tmp_path):
    proc = run_cli("run", chain_ssp, "--set", "lag.tau=-1", "--output", tmp_path / "i.csv", "--quiet")
    assert_one_line_error(proc, "component lag", "tau must be positive")


def _zip(path: Path, entries: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
    return path


@pytest.mark.parametrize(
    "entry",
    ["../evil.txt", "/tmp/harness_evil_abs.txt", "a/../../evil.txt", "C:/evil.txt", "a\\..\\evil.txt"],
)
def test_unsafe_archive_entries_are_refused(tmp_path, chain_folder, entry):
    folder = chain_folder()
    entries = {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    entries[entry] = b"owned"
    work = tmp_path / "w"
    work.mkdir()
    ssp = _zip(work / "bad.ssp", entries)
    assert_one_line_error(run_cli("run", ssp, cwd=work), "unsafe entry path", "bad.ssp")
    assert not (tmp_path / "evil.txt").exists() and not Path("/tmp/harness_evil_abs.txt").exists()
    assert sorted(p.name for p in work.iterdir()) == ["bad.ssp"]


def test_entity_declarations_are_refused(chain_folder):
    folder = chain_folder()
    path = folder / SSD
    text = path.read_text()
    head, body = text.split("\n", 1)
    bomb = '<!DOCTYPE x [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>'
    path.write_text(head + "\n" + bomb + "\n" + body.replace('name="chain"', 'name="&b;"', 1))
    assert_one_line_error(run_cli("run", folder), "DOCTYPE declarations are not allowed", SSD)


def test_not_an_archive_and_missing_path(tmp_path):
    bad = tmp_path / "x.ssp"
    bad.write_text("hello")
    assert_one_line_error(run_cli("run", bad), "not a readable zip archive", "x.ssp")
    assert_one_line_error(run_cli("run", tmp_path / "none.ssp"), "no such file", "none.ssp")
    assert_one_line_error(run_cli("info", tmp_path / "none.ssp"), "no such file")


def test_validate_exit_code_is_the_number_of_problems(tmp_path, toy_fmus):
    w = chain_system()
    w.connect("src", "y", "lag", "w")  # unit mismatch
    folder = make_folder(tmp_path / "a", toy_fmus, w)
    write_ssv(folder / "gain.ssv", "gain", [("kk", 2.0, "1")])  # unknown parameter
    proc = run_cli("validate", folder)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "unit mismatch" in proc.stdout and "has no variable 'kk'" in proc.stdout
    assert "2 problem(s)" in proc.stdout and "Traceback" not in proc.stderr


def test_pack_refuses_an_invalid_scenario(tmp_path, toy_fmus):
    from buildtools.ssp_pack import pack_scenario
    from harness.errors import HarnessError

    src = tmp_path / "src"
    w = chain_system()
    w.connect("src", "y", "lag", "w")
    w.write(src)
    write_parameters(src)
    with pytest.raises(HarnessError, match="unit mismatch"):
        pack_scenario(src, toy_fmus, tmp_path / "bad.ssp")
    assert not (tmp_path / "bad.ssp").exists()
    (toy_fmus / "missing").mkdir(exist_ok=True)
    with pytest.raises(HarnessError, match="missing FMU"):
        pack_scenario(src / SSD, toy_fmus / "missing", tmp_path / "bad.ssp")
