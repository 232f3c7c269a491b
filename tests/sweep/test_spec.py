"""SPEC parsing and bad input: one-line errors before any task starts (no cluster needed)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
from sweep_support import write_spec

from harness.errors import HarnessError
from harness.sweep import run_sweep
from harness.sweep.cli import add_sweep_parser
from harness.sweep.spec import canonical, load_spec, variant_key


def test_grid_product_and_bundle_axis(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path, """
[set]
"setpoint.t_step" = 0.02
[grid]
"platform.wn" = [1.0, 2.0, 3.0]
[[grid.pose]]
label = "low"
"setpoint.y_final" = 0.5
"platform.y0" = 0.1
[[grid.pose]]
label = "high"
"setpoint.y_final" = 2.0
"platform.y0" = 0.2
"""))
    variants = spec.expand()
    assert len(variants) == 6
    assert spec.swept() == ["platform.wn", "pose"]
    labels, values = variants[-1]
    assert labels == {"platform.wn": "3", "pose": "high"}
    assert values == {"setpoint.t_step": 0.02, "platform.wn": 3.0, "setpoint.y_final": 2.0,
                      "platform.y0": 0.2}


MASTER = {"algorithm": "gauss-seidel", "coupling": "auto", "feedthrough": "resolve"}


def test_variant_key_is_stable_and_order_free() -> None:
    a = variant_key(canonical("s", {"a.x": 1.0, "b.y": 2}, 1.0, 1e-3, MASTER))
    b = variant_key(canonical("s", {"b.y": 2, "a.x": 1.0}, 1, 0.001, dict(reversed(MASTER.items()))))
    assert a == b and len(a) == 16
    assert a != variant_key(canonical("s", {"a.x": 1.0, "b.y": 3}, 1.0, 1e-3, MASTER))
    assert a != variant_key(canonical("t", {"a.x": 1.0, "b.y": 2}, 1.0, 1e-3, MASTER))


@pytest.mark.parametrize(("option", "value"), [("algorithm", "jacobi"), ("coupling", "zoh"),
                                               ("feedthrough", "off")])
def test_variant_key_names_the_master_options(option: str, value: str) -> None:
    a = variant_key(canonical("s", {"a.x": 1.0}, 1.0, 1e-3, MASTER))
    assert a != variant_key(canonical("s", {"a.x": 1.0}, 1.0, 1e-3, {**MASTER, option: value}))


@pytest.mark.parametrize(("text", "message"), [
    ('[grid]\n"platform.wn" = []\n', "empty grid axis"),
    ("[grid]\n", "empty grid"),
    ('[grid]\n"platform.wn" = [1.0]\n[random]\nsamples = 2\n"a.b" = [0, 1]\n', "exactly one of"),
    ('[grid\n"platform.wn" = [1.0]\n', "not valid TOML"),
    ('[grid]\nwn = [1.0]\n', "not component.parameter"),
    ('[random]\nsamples = 0\n"platform.wn" = [1, 2]\n', "positive integer"),
    ('[random]\nsamples = 2\n"platform.wn" = [2.0, 1.0]\n', "must be below high"),
    ('[sweep]\nstoptime = 1\n[grid]\n"platform.wn" = [1.0]\n', "unknown key"),
])
def test_bad_spec_files(tmp_path: Path, text: str, message: str) -> None:
    with pytest.raises(HarnessError) as info:
        load_spec(write_spec(tmp_path, text))
    assert message in str(info.value) and "\n" not in str(info.value)
    assert str(tmp_path / "spec.toml") in str(info.value)


@pytest.mark.parametrize(("text", "message"), [
    ('[grid]\n"platform.nope" = [1.0]\n', "unknown parameter 'platform.nope'"),
    ('[grid]\n"plant.wn" = [1.0]\n', "unknown component 'plant'"),
    ('[grid]\n"platform.y" = [1.0]\n', "not a settable parameter"),
    ('[grid]\n"platform.wn" = ["fast"]\n', "platform.wn is a Real, got 'fast'"),
    ('[grid]\n"platform.substeps" = [1.5]\n', "platform.substeps is an Integer, got 1.5"),
    ('[grid]\n"platform.wn" = [true]\n', "is a Real, got True"),
    ('[grid]\nstop_time = [-1.0]\n', "stop_time must be a positive number"),
])
def test_bad_parameters_fail_before_any_task(tmp_path: Path, toy_ssp: Path, text: str, message: str) -> None:
    out = tmp_path / "out"
    with pytest.raises(HarnessError) as info:
        run_sweep(toy_ssp, write_spec(tmp_path, text), out, workers=0, progress=False)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert not out.exists(), "nothing is written before the checks pass"


def test_unknown_metric_and_unreachable_scheduler(tmp_path: Path, toy_ssp: Path) -> None:
    spec = write_spec(tmp_path, '[grid]\n"platform.wn" = [10.0]\n')
    with pytest.raises(HarnessError, match="unknown metric"):
        run_sweep(toy_ssp, spec, tmp_path / "out", metric="speed", workers=0, progress=False)
    with pytest.raises(HarnessError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9") as info:
        run_sweep(toy_ssp, spec, tmp_path / "out", scheduler="127.0.0.1:9", connect_timeout=1.0,
                  progress=False)
    assert "\n" not in str(info.value)
    assert not (tmp_path / "out").exists()


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="harness")
    add_sweep_parser(p.add_subparsers(dest="command", required=True))
    return p


def test_cli_bad_input_is_one_line_and_nonzero(tmp_path: Path, toy_ssp: Path,
                                               capsys: pytest.CaptureFixture) -> None:
    spec = write_spec(tmp_path, '[grid]\n"platform.nope" = [1.0]\n')
    argv = ["sweep", str(toy_ssp), str(spec), "--out", str(tmp_path / "out"), "--workers", "0", "--quiet"]
    from harness import cli

    if "sweep" in cli.build_parser()._subparsers._group_actions[0].choices:  # hooked into harness/cli.py
        assert cli.main(argv) != 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "unknown parameter 'platform.nope'" in err[0]
    args = _parser().parse_args(argv)
    with pytest.raises(HarnessError, match="unknown parameter"):
        args.func(args)
    with pytest.raises(SystemExit):
        _parser().parse_args(["sweep", str(spec), "--workers", "-1"])
