"""The CLI's start-up structure (harness/cli.py): what `import harness.cli` loads, the collector paused
for the start-up and running again for the steps, the sweep parser only for `sweep`, one BLAS thread.
Speed itself is measured in bench/startup.py, never here."""

from __future__ import annotations

import gc
import subprocess
import sys
from pathlib import Path

import pytest
from e2e_support import run_cli

from harness import cli
from harness.master import execution


def _python(code: str) -> str:
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def test_importing_the_cli_loads_neither_numpy_nor_the_sweep():
    # the console script imports harness.cli before entry() pauses the collector and sets the BLAS
    # threads: numpy (which loads OpenBLAS) must come later, and `run` never needs harness.sweep
    out = _python(
        "import sys, harness.cli as c; c.build_parser('run'); "
        "print(sorted(m for m in ('harness.sweep', 'harness.sweep.cli') if m in sys.modules))"
    )
    assert out == "[]"
    assert _python("import sys, harness.cli; print('numpy' in sys.modules)") == "False"


def _subcommands(parser) -> set[str]:
    return set(parser._subparsers._group_actions[0].choices)


def test_the_sweep_subcommand_is_there_when_it_is_asked_for(chain_ssp: Path):
    assert "sweep" in _subcommands(cli.build_parser())
    assert "sweep" in _subcommands(cli.build_parser("sweep"))
    assert "sweep" not in _subcommands(cli.build_parser("run"))
    assert cli._command_of(["run", "x.ssp"]) == "run"
    assert cli._command_of(["--help"]) is None
    proc = run_cli("--help")
    assert proc.returncode == 0 and "sweep" in proc.stdout, proc.stderr
    proc = run_cli("sweep", "--help")
    assert proc.returncode == 0 and "usage: harness sweep" in proc.stdout, proc.stderr
    proc = run_cli("swep", chain_ssp)  # a misspelt command still gets argparse's list of choices
    assert proc.returncode == 1 and "sweep" in proc.stderr and "Traceback" not in proc.stderr


@pytest.fixture
def gc_restored():
    was = gc.isenabled()
    yield
    cli._GC_PAUSED = False
    gc.unfreeze()
    gc.set_threshold(700, 10, 10)
    if was:
        gc.enable()


def test_the_collector_is_paused_for_the_start_up_and_runs_during_the_steps(
    chain_ssp: Path, tmp_path: Path, monkeypatch, gc_restored
):
    seen: dict[str, object] = {}
    run, initialize = execution.Execution.run, execution.Execution.initialize

    def spy_initialize(self, *args, **kwargs):
        seen["during initialisation"] = gc.isenabled()
        return initialize(self, *args, **kwargs)

    def spy_run(self, *args, **kwargs):
        seen["during the steps"] = gc.isenabled()
        seen["frozen"] = gc.get_freeze_count()
        return run(self, *args, **kwargs)

    monkeypatch.setattr(execution.Execution, "initialize", spy_initialize)
    monkeypatch.setattr(execution.Execution, "run", spy_run)
    gc.enable()
    cli._pause_gc_for_start_up()
    assert not gc.isenabled()
    assert cli.main(["run", str(chain_ssp), "--quiet", "--output", str(tmp_path / "o.csv")]) == 0
    assert seen["during initialisation"] is False
    assert seen["during the steps"] is True
    assert seen["frozen"] > 10_000  # the start-up's objects (modules, numba's types) set aside
    assert gc.get_threshold()[0] == 20_000


def test_other_commands_switch_the_collector_on_once_parsed(chain_ssp: Path, gc_restored, capsys):
    gc.enable()
    cli._pause_gc_for_start_up()
    assert cli.main(["info", str(chain_ssp)]) == 0
    assert gc.isenabled()
    assert "components" in capsys.readouterr().out


def test_a_collector_switched_off_by_the_caller_stays_off(chain_ssp: Path, tmp_path: Path, gc_restored):
    gc.disable()  # not paused by the CLI: main must not switch it on
    cli._pause_gc_for_start_up()
    assert cli.main(["run", str(chain_ssp), "--quiet", "--output", str(tmp_path / "o.csv")]) == 0
    assert not gc.isenabled()


def test_one_blas_thread_unless_the_environment_says_otherwise():
    code = ("import os, harness.cli as c; c._single_threaded_blas(); "
            "print(os.environ.get('OPENBLAS_NUM_THREADS'))")
    env_code = f"import os; os.environ.pop('OPENBLAS_NUM_THREADS', None); exec({code!r})"
    assert _python(env_code) == "1"
    assert _python(f"import os; os.environ['OPENBLAS_NUM_THREADS'] = '3'; exec({code!r})") == "3"
