"""Hostile and faulty input through the CLI (issue classes: tracebacks, crashes, hangs, wrong
culprits, silent nonsense, destroyed results, signals, resource limits, options).

Every case ends in one bounded `harness: error:` line with the documented exit code, leaves no
temporary folder behind and never a partial file under the output's own name.
"""

from __future__ import annotations

import io
import os
import re
import signal
import struct
import subprocess
import sys
import time
import zipfile
from collections.abc import Callable
from pathlib import Path

import pytest
from e2e_support import assert_one_line_error, chain_system, make_folder

from harness.errors import MAX_LINE
from harness.recorder import read_csv

SSD = "SystemStructure.ssd"


def _cli(*args, tmp: Path, **kw) -> subprocess.CompletedProcess:
    """`harness ...` with TMPDIR = tmp (checked empty afterwards: no temporary folder left)."""
    tmp.mkdir(exist_ok=True)
    env = {**os.environ, "TMPDIR": str(tmp)}
    kw.setdefault("stdout", subprocess.PIPE)
    proc = subprocess.run([sys.executable, "-m", "harness.cli", *map(str, args)], stderr=subprocess.PIPE,
                          text=True, env=env, timeout=300, **kw)
    assert list(tmp.iterdir()) == [], list(tmp.iterdir())
    return proc


def _bounded(proc: subprocess.CompletedProcess) -> None:
    assert "Traceback" not in proc.stderr, proc.stderr
    for line in proc.stderr.splitlines():
        assert len(line) <= 2000


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, text[:300]
    path.write_text(text.replace(old, new))


def _rewrite_zip(path: Path, change: Callable[[str, bytes], bytes | None]) -> None:
    """Rewrite the zip `path`, entry by entry through `change(name, data)` (None drops the entry)."""
    with zipfile.ZipFile(path) as zf:
        entries = [(i.filename, zf.read(i)) for i in zf.infolist()]
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in entries:
            new = change(name, data)
            if new is not None:
                zf.writestr(name, new)


# ------------------------------------------------------------------------------ options
@pytest.mark.parametrize(
    "args",
    [("run",), ("run", "x.ssp", "--step", "abc"), ("frobnicate",), ("run", "x.ssp", "--algorithm", "euler"),
     ("validate",), ()],
)
def test_usage_errors_are_one_line_and_exit_1(args, tmp_path):
    proc = _cli(*args, tmp=tmp_path / "t")
    assert proc.returncode == 1, proc.stderr
    assert len(proc.stderr.splitlines()) == 1 and proc.stderr.startswith("harness: error: harness")


# ------------------------------------------------------------------------------ step arithmetic
@pytest.mark.parametrize(
    "args, fragment",
    [
        (("--step", "1e-320"), "more than the limit of 1e+09 steps"),
        (("--stop-time", "1e308"), "more than the limit of 1e+09 steps"),
        (("--step", "1.0", "--stop-time", "0.002"), "is longer than the run"),
        (("--step", "nan"), "the step must be positive"),
        (("--stop-time", "inf"), "is not after the start time"),
    ],
)
def test_step_arithmetic_is_checked_before_running(chain_ssp, tmp_path, args, fragment):
    out = tmp_path / "o.csv"
    proc = _cli("run", chain_ssp, *args, "--output", out, "--quiet", tmp=tmp_path / "t")
    assert proc.returncode == 1
    assert_one_line_error(proc, fragment)
    assert list(tmp_path.glob("o*.csv")) == []


@pytest.mark.parametrize(
    "old, new, fragment",
    [
        ('baseStepSize="0.01"', 'baseStepSize="1e-320"', "more than the limit"),
        ('baseStepSize="0.01"', 'baseStepSize="NaN"', "the step must be positive"),
        ('<osp:StepSizeHint value="0.02"/>', '<osp:StepSizeHint value="NaN"/>', "not a positive finite"),
        ('<osp:StepSizeHint value="0.02"/>', '<osp:StepSizeHint value="1e308"/>', "not a usable multiple"),
    ],
)
def test_bad_steps_in_the_archive_fail_validate_and_run_alike(chain_folder, tmp_path, old, new, fragment):
    folder = chain_folder(gain_step=0.02)
    _edit(folder / SSD, old, new)
    proc = _cli("validate", folder, tmp=tmp_path / "t")
    assert proc.returncode >= 1 and fragment in proc.stdout and "problem(s)" in proc.stdout
    assert_one_line_error(_cli("run", folder, "--quiet", tmp=tmp_path / "t"), fragment)


def test_unparsable_inline_parameter_value(chain_folder, tmp_path):
    folder = chain_folder()
    inline = ('<ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet version="1.0" name="g">'
              '<ssv:Parameters><ssv:Parameter name="k"><ssv:Real value="abc"/></ssv:Parameter>'
              '</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>')
    _edit(folder / SSD, '<ssd:ParameterBinding source="gain.ssv"/>', inline)
    assert_one_line_error(_cli("run", folder, tmp=tmp_path / "t"), "'abc' is not a valid Real value",
                          "Parameter k")


def test_integer_beyond_32_bits_is_refused(chain_folder, tmp_path):
    from harness.master import VarInfo
    from harness.validate import coerce

    info = VarInfo("n", 0, "Integer", "parameter")
    assert coerce("2147483647", info) == 2**31 - 1
    with pytest.raises(ValueError, match="32-bit range"):
        coerce(4294967296, info)


# ------------------------------------------------------------------------------ hostile zips
def _hostile_zips() -> dict[str, tuple[bytes, str]]:
    def z(entries, method=zipfile.ZIP_DEFLATED) -> bytes:
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", method) as zf:
            for name, data in entries:
                zf.writestr(name, data)
        return buf.getvalue()

    encrypted = bytearray(z([("s", b"x")]))
    for sig, off in ((b"PK\x03\x04", 6), (b"PK\x01\x02", 8)):
        struct.pack_into("<H", encrypted, encrypted.find(sig) + off, 1)
    return {
        "collision": (z([("a", b"1"), ("a/b", b"2")]), "is a file and also the folder"),
        "deep": (z([("/".join(["d"] * 40) + "/f", b"1")]), "nested deeper"),
        "long": (z([("n" * 300, b"1")]), "entry name too long"),
        "encrypted": (bytes(encrypted), "encrypted entry"),
        "garbage": (b"PK\x03\x04" + b"\xff" * 200, "not a readable zip archive"),
    }


@pytest.mark.parametrize("case", sorted(_hostile_zips()))
def test_hostile_zip_as_the_archive_and_as_a_nested_fmu(case, chain_folder, tmp_path):
    data, fragment = _hostile_zips()[case]
    ssp = tmp_path / "h.ssp"
    ssp.write_bytes(data)
    assert_one_line_error(_cli("run", ssp, tmp=tmp_path / "t"), "h.ssp", fragment)
    folder = chain_folder()
    (folder / "resources" / "ToyGain.fmu").write_bytes(data)
    proc = _cli("run", folder, tmp=tmp_path / "t")
    assert proc.returncode == 1
    assert_one_line_error(proc, "resources/ToyGain.fmu", fragment)
    proc = _cli("validate", folder, tmp=tmp_path / "t")
    assert proc.returncode >= 1 and "ToyGain.fmu" in proc.stdout and fragment in proc.stdout


# ------------------------------------------------------------------------------ broken binaries
def _truncate(name: str, data: bytes) -> bytes:
    return data[: len(data) // 2] if name.endswith(".so") else data


BINARIES = {
    "missing": (lambda n, d: None if n.endswith(".so") else d, "binaries/linux64/ToyGain.so is missing"),
    "empty": (lambda n, d: b"" if n.endswith(".so") else d, "is empty"),
    "not ELF": (lambda n, d: b"#!/bin/sh\n" * 50 if n.endswith(".so") else d, "is not an ELF file"),
    "truncated (SIGBUS)": (_truncate, "is truncated"),
    "slave module missing (SIGSEGV)": (
        lambda n, d: b"no_such_module" if n == "resources/slavemodule.txt" else d, "'no_such_module'"),
    "modelIdentifier names nothing": (
        lambda n, d: d.replace(b'modelIdentifier="ToyGain"', b'modelIdentifier="Nothing"')
        if n == "modelDescription.xml" else d, "binaries/linux64/Nothing.so is missing"),
}


@pytest.mark.parametrize("case", sorted(BINARIES))
def test_broken_binaries_are_refused_before_loading(case, chain_folder, tmp_path):
    change, fragment = BINARIES[case]
    folder = chain_folder()
    _rewrite_zip(folder / "resources" / "ToyGain.fmu", change)
    out = tmp_path / "o.csv"
    proc = _cli("run", folder, "--output", out, "--quiet", tmp=tmp_path / "t")
    assert proc.returncode == 1, (proc.returncode, proc.stderr)  # not -7 (SIGBUS) or -11 (SIGSEGV)
    assert_one_line_error(proc, "resources/ToyGain.fmu", fragment)
    proc = _cli("validate", folder, tmp=tmp_path / "t")
    assert proc.returncode == 1 and fragment in proc.stdout and "1 problem(s)" in proc.stdout
    info = _cli("info", folder, tmp=tmp_path / "t")
    assert "Traceback" not in info.stderr and "problem(s)" in info.stdout + info.stderr
    assert list(tmp_path.glob("o*.csv")) == []


def test_validate_loads_every_binary_in_a_child_process(chain_folder, tmp_path):
    """A slave module that kills its process on import passes every static check; validate's child
    process dies, validate names the FMU and exits with the number of problems."""
    folder = chain_folder()
    future = b"from __future__ import annotations\n"
    crash = future + b"import os, signal\nos.kill(os.getpid(), signal.SIGSEGV)\n"
    edited = []

    def edit(name: str, data: bytes) -> bytes:
        # the slave module (an exporter may rename it toy_gain_fmu_<digest>.py)
        if name.startswith("resources/toy_gain_fmu") and name.endswith(".py"):
            edited.append(name)
            return data.replace(future, crash)
        return data

    _rewrite_zip(folder / "resources" / "ToyGain.fmu", edit)
    assert edited
    proc = _cli("validate", folder, tmp=tmp_path / "t")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert re.search(r"ToyGain.fmu: loading the binary: .*crashed the process \(SIGSEGV\)", proc.stdout)
    assert "1 problem(s)" in proc.stdout


def test_swapped_value_references_are_detected(chain_folder, tmp_path):
    folder = chain_folder()

    def swap(name: str, data: bytes) -> bytes:
        if name != "modelDescription.xml":
            return data
        text = data.decode()
        vr = dict(re.findall(r'name="(y0|amplitude)" valueReference="(\d+)"', text))
        text = text.replace(f'name="y0" valueReference="{vr["y0"]}"', 'name="y0" valueReference="X"')
        text = text.replace(f'name="amplitude" valueReference="{vr["amplitude"]}"',
                            f'name="amplitude" valueReference="{vr["y0"]}"')
        swapped = f'name="y0" valueReference="{vr["amplitude"]}"'
        return text.replace('name="y0" valueReference="X"', swapped).encode()

    _rewrite_zip(folder / "resources" / "ToySource.fmu", swap)
    assert_one_line_error(_cli("run", folder, "--quiet", tmp=tmp_path / "t"),
                          "does not match the binary", "FMU ToySource")


# ------------------------------------------------------------------------------ names and values
@pytest.mark.parametrize("bad", ["ga,in", "ga\nin", 'ga"in', "ga.in"])
def test_component_names_that_break_the_csv_are_refused(tmp_path, toy_fmus, bad):
    w = chain_system()
    w.components[1].name = bad
    w.connections = [(s if s != "gain" else bad, sc, e if e != "gain" else bad, ec)
                     for s, sc, e, ec in w.connections]
    folder = make_folder(tmp_path / "a", toy_fmus, w)
    line = assert_one_line_error(_cli("run", folder, "--quiet", tmp=tmp_path / "t"), "component name")
    assert "\n" not in line


def test_huge_and_multiline_values_stay_one_bounded_line(chain_ssp, tmp_path):
    proc = _cli("run", chain_ssp, "--set", "src.amplitude=" + "x" * 64000, tmp=tmp_path / "t")
    line = assert_one_line_error(proc, "is not a valid Real value")
    assert len(line) <= MAX_LINE + 20 and " ... " in line
    proc = _cli("run", chain_ssp, "--set", "gain.k=1\n2\x1b[31m", tmp=tmp_path / "t")
    line = assert_one_line_error(proc, "\\n2\\x1b[31m")
    assert "\x1b" not in proc.stderr


# ------------------------------------------------------------------------------ culprit
def test_nonfinite_outputs_name_the_source_not_the_component_downstream(chain_ssp, tmp_path):
    out = tmp_path / "n.csv"
    proc = _cli("run", chain_ssp, "--set", "src.y0=nan", "--output", out, "--quiet", tmp=tmp_path / "t")
    assert proc.returncode == 2
    assert_one_line_error(proc, "component src", "t=0 s", "outputs not finite: y", "no rows written")
    assert not out.exists() and not (tmp_path / "n.partial.csv").exists()


# ------------------------------------------------------------------------------ outputs
def test_output_that_is_an_input_is_refused(chain_ssp, chain_folder, tmp_path):
    before = chain_ssp.read_bytes()
    assert_one_line_error(_cli("run", chain_ssp, "--output", chain_ssp, tmp=tmp_path / "t"),
                          "--output", "is the archive itself, an input of the run")
    assert chain_ssp.read_bytes() == before
    folder = chain_folder()
    ssd = (folder / SSD).read_bytes()
    for target in (folder / SSD, folder / "new.csv", folder):
        assert_one_line_error(_cli("run", folder, "--output", target, tmp=tmp_path / "t"), "--output",
                              "is inside the archive folder" if target != folder else "is the archive")
    assert (folder / SSD).read_bytes() == ssd and not (folder / "new.csv").exists()


@pytest.mark.parametrize("plot, fragment", [("p.xyz", "unknown figure format '.xyz'"),
                                            ("/proc/nope/p.png", "cannot create the folder /proc/nope")])
def test_bad_plot_path_is_refused_before_running(chain_ssp, tmp_path, plot, fragment):
    out = tmp_path / "o.csv"
    plot_path = plot if plot.startswith("/") else tmp_path / plot
    proc = _cli("run", chain_ssp, "--plot", plot_path, "--output", out, "--quiet", tmp=tmp_path / "t")
    assert_one_line_error(proc, "--plot", fragment)
    assert not out.exists()


def test_concurrent_runs_on_one_output_leave_one_complete_run(chain_ssp, tmp_path):
    out = tmp_path / "same.csv"
    refs = []
    for k, amplitude in enumerate(("0.5", "0.7")):
        ref = tmp_path / f"ref{k}.csv"
        _cli("run", chain_ssp, "--set", f"src.amplitude={amplitude}", "--output", ref, "--quiet",
             "--stop-time", "20", tmp=tmp_path / "t")
        refs.append(ref.read_bytes())
    env = {**os.environ, "TMPDIR": str(tmp_path / "t")}
    cmd = [sys.executable, "-m", "harness.cli", "run", str(chain_ssp), "--output", str(out), "--quiet",
           "--stop-time", "20", "--set"]
    procs = [subprocess.Popen([*cmd, f"src.amplitude={a}"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE) for a in ("0.5", "0.7")]
    assert [p.wait(timeout=300) for p in procs] == [0, 0]
    assert out.read_bytes() in refs
    assert sorted(p.name for p in tmp_path.glob("same*")) == ["same.csv"]


def test_full_or_closed_stdout(chain_ssp, tmp_path):
    out = tmp_path / "o.csv"
    with open("/dev/full", "w") as full:
        proc = _cli("run", chain_ssp, "--output", out, "--quiet", tmp=tmp_path / "t", stdout=full)
    assert proc.returncode == 1
    assert_one_line_error(proc, "cannot write to standard output")
    assert out.exists()  # the results were complete before the summary failed
    out.unlink()
    proc = subprocess.run(f'"{sys.executable}" -m harness.cli run "{chain_ssp}" --output "{out}" --quiet >&-',
                          shell=True, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    cols = read_csv(out)
    assert len(cols["time"]) == 101 and list(cols) == ["time", "src.y", "gain.y", "lag.y"]


# ------------------------------------------------------------------------------ signals
@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_signals_stop_between_steps_flush_and_clean_up(chain_ssp, tmp_path, sig, code):
    out = tmp_path / "s.csv"
    tmp = tmp_path / "t"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "harness.cli", "run", str(chain_ssp), "--output", str(out), "--quiet",
         "--stop-time", "100000"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # wait until rows are being written
        tmps = list(tmp_path.glob("s.partial.*.csv"))
        if tmps and tmps[0].stat().st_size > 20_000:
            break
        time.sleep(0.05)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"harness: interrupted ({signal.Signals(sig).name})")
    assert "KeyboardInterrupt" not in stderr and "fmi2Fatal" not in stderr
    assert not out.exists() and list(tmp.iterdir()) == []
    partial = tmp_path / "s.partial.csv"
    assert str(partial) in lines[0]
    rows = partial.read_text().splitlines()
    assert all(len(r.split(",")) == 4 for r in rows) and len(rows) > 100
    times = [float(r.split(",")[0]) for r in rows[1:]]
    assert times == [pytest.approx(0.01 * k) for k in range(len(times))]
    assert list(tmp_path.glob("s.partial.*.csv")) == []


# ------------------------------------------------------------------------------ the real FMUs
BUILD = Path(__file__).resolve().parents[2] / "build" / "ssp" / "step_force.ssp"
needs_build = pytest.mark.skipif(not BUILD.is_file(), reason="needs build/ssp/step_force.ssp (make build)")


@needs_build
@pytest.mark.fmu
@pytest.mark.parametrize(
    "args, code, fragments",
    [
        (("--set", "platform.top_mass=0"), 2, ("component platform", "top_mass must be positive")),
        (("--set", "actuator2.h_sub=1e-300"), 2, ("component actuator2", "h_sub", "internal sub-steps")),
        (("--step", "0.1", "--stop-time", "0.4"), 1, ("--step", "200 x the archive's base step")),
        (("--step", "1.0", "--stop-time", "0.002"), 1, ("step 1 s is longer than the run",)),
        (("--set", "actuator1.force_sensor=4294967296"), 1, ("--set", "32-bit range")),
    ],
)
def test_step_force_faults(tmp_path, args, code, fragments):
    if "--stop-time" not in args:
        args = (*args, "--stop-time", "0.002")
    proc = _cli("run", BUILD, *args, "--output", tmp_path / "f.csv", "--quiet", tmp=tmp_path / "t")
    assert proc.returncode == code, proc.stderr
    assert_one_line_error(proc, *fragments)


@needs_build
@pytest.mark.fmu
def test_a_bad_actuator_parameter_in_an_ssv_names_the_actuator(tmp_path):
    folder = tmp_path / "sf"
    with zipfile.ZipFile(BUILD) as zf:
        zf.extractall(folder)
    ssv = next(p for p in folder.glob("*.ssv") if 'name="A1"' in p.read_text())
    text = ssv.read_text()
    ssv.write_text(re.sub(r'(name="A1">\s*<ssv:Real value=")[^"]+', r"\g<1>0", text))
    proc = _cli("run", folder, "--stop-time", "0.002", "--output", tmp_path / "f.csv", "--quiet",
                tmp=tmp_path / "t")
    assert proc.returncode == 2
    assert_one_line_error(proc, "component actuator1", "A1 must be > 0")


@needs_build
@pytest.mark.fmu
def test_a_controller_geometry_that_differs_from_the_platform_is_warned_about(tmp_path):
    proc = _cli("validate", BUILD, "--algorithm", "jacobi", tmp=tmp_path / "t")
    assert proc.returncode == 0 and "warning" not in proc.stdout
    proc = _cli("run", BUILD, "--set", "controller.top_radius=0.45", "--stop-time", "0.0005", "--output",
                tmp_path / "g.csv", "--quiet", tmp=tmp_path / "t")
    assert proc.returncode == 0
    warnings = [ln for ln in proc.stderr.splitlines() if ln.startswith("harness: warning:")]
    assert len(warnings) == 1, proc.stderr
    assert "Component platform" in warnings[0] and "top_radius 0.5 vs 0.45" in warnings[0]
