"""Fuzzing the C interface: seeded random sequences of FMI 2.0 calls and arguments against every FMU.

`fmi2_hostile.c` (fuzz mode) runs each sequence in a child process under a time limit: random legal
and illegal orders, random value references and sizes, NaN/inf/huge values, NULL arrays, states got,
set, freed, serialized, random or damaged state bytes and a hostile pickle deserialized. Every
sequence must end clean: no signal, no hang, every fmi2Error with a log line. The suite runs
`SEQUENCES` sequences of `CALLS` calls per FMU (seeds 1..SEQUENCES); `bench/fmi_fuzz.py` runs the
long corpus.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from host_support import REAL_FMUS, BuiltFmu, genuine_valgrind_reports, hostile_state, real_fmu

SEQUENCES = 4
CALLS = 150
SECONDS_PER_SEQUENCE = 60
EMPTY_ENV = {"PATH": "/usr/bin:/bin"}
SUMMARY = re.compile(
    r"fuzz: (\d+) sequences, (\d+) clean, (\d+) signals, (\d+) hangs, (\d+) unlogged refusals")


def n_vars(fmu: BuiltFmu) -> int:
    from fmpy import read_model_description

    return len(read_model_description(str(fmu.fmu)).modelVariables)


def fuzz(exe: Path, fmu: BuiltFmu, seed: int, sequences: int, calls: int, canary_state: Path,
         wrapper: tuple[str, ...] = (), env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    cmd = [*wrapper, str(exe), str(fmu.unzipped), fmu.identifier, fmu.guid, "fuzz", str(n_vars(fmu)),
           str(seed), str(sequences), str(calls), str(SECONDS_PER_SEQUENCE), str(canary_state)]
    return subprocess.run(cmd, env=env or EMPTY_ENV, capture_output=True, text=True,
                          timeout=60 + sequences * SECONDS_PER_SEQUENCE * 4)


@pytest.mark.parametrize("name", REAL_FMUS)
def test_random_call_sequences_end_clean(hostile_exe: Path, name: str, tmp_path: Path,
                                         tmp_path_factory: pytest.TempPathFactory) -> None:
    fmu = real_fmu(name, tmp_path_factory)
    state, canary = hostile_state(tmp_path)
    result = fuzz(hostile_exe, fmu, 1, SEQUENCES, CALLS, state)
    summary = SUMMARY.search(result.stdout)
    assert summary, f"exit {result.returncode}\n{result.stdout[-2000:]}\n{result.stderr[-2000:]}"
    assert summary.groups() == (str(SEQUENCES), str(SEQUENCES), "0", "0", "0"), result.stdout
    assert result.returncode == 0
    assert not canary.exists()


@pytest.mark.slow
def test_random_call_sequences_under_valgrind_access_no_invalid_memory(
    hostile_exe: Path, tmp_path: Path, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """Two short sequences against the Setpoint FMU under memcheck: no invalid read or write, no
    access to freed memory, no invalid free (numba off to keep the run short)."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    fmu = real_fmu("Setpoint", tmp_path_factory)
    state, canary = hostile_state(tmp_path)
    log = tmp_path / "valgrind.%p.log"
    env = {**EMPTY_ENV, "STEWART_NO_NUMBA": "1"}
    result = fuzz(hostile_exe, fmu, 11, 2, 60, state, wrapper=(valgrind, "-q", f"--log-file={log}"), env=env)
    assert SUMMARY.search(result.stdout), result.stdout[-2000:] + result.stderr[-2000:]
    reports = "".join(p.read_text() for p in tmp_path.glob("valgrind.*.log"))
    for kind in ("Invalid read", "Invalid write", "free'd", "Invalid free", "Jump to the invalid address"):
        assert kind not in genuine_valgrind_reports(reports), reports[-4000:]
    assert not canary.exists()
    assert os.path.exists(fmu.unzipped)


def test_docs_name_the_corpus_the_suite_runs() -> None:
    text = " ".join((Path(__file__).resolve().parents[2] / "docs" / "HOSTS.md").read_text().split())
    assert f"{SEQUENCES} sequences of {CALLS} calls per FMU" in text
