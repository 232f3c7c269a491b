"""Cost of one FMI value call through our FMUs: microseconds per fmi2GetReal / fmi2SetReal.

    .venv/bin/python bench/fmi_calls.py [--fmus build/fmus] [--calls 20000]

Per FMU of `--fmus`, one instance is driven as the master drives it (`harness.fmu.FmuSlave`,
set-up, initialisation, one step), then the master's per-step calls are timed in a loop:

* `get`: one fmi2GetReal of every Real output (the master's published block),
* `set`: one fmi2SetReal of every Real input (the master's connected block).

The figure is the whole call as the master pays it: the ctypes call, the export library's bridge
into Python (fmus/export/fmi2_python.c) and the slave's value access (fmus/common/slave.py).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from harness.fmu import FmuSlave, read_model  # noqa: E402
from harness.ssp import safe_extract  # noqa: E402


def _per_call(fn, calls: int) -> float:
    """Best of three loops of `calls` calls, in microseconds per call."""
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, time.perf_counter() - t0)
    return best / calls * 1e6


def measure(fmu_path: Path, workdir: Path, calls: int) -> tuple[int, float, int, float]:
    """(n outputs, us per get, n inputs, us per set) for one FMU."""
    unzip = safe_extract(fmu_path, workdir / fmu_path.stem)
    model = read_model(unzip, fmu_path.name)
    slave = FmuSlave(fmu_path.stem, unzip, model)
    try:
        outs = [v.name for v in model.variables.values() if v.causality == "output" and v.type == "Real"]
        ins = [v.name for v in model.variables.values() if v.causality == "input" and v.type == "Real"]
        slave.setup_experiment(0.0, None)
        slave.enter_initialization_mode()
        out_block = slave.block("Real", outs) if outs else None
        in_block = slave.block("Real", ins) if ins else None
        if out_block:
            out_block.read()
        if in_block:
            for i, name in enumerate(ins):  # the inputs keep their start values
                in_block.values[i] = slave.get_value(name)
            in_block.write()
        slave.exit_initialization_mode()
        slave.do_step(0.0, 1e-4)
        get_us = _per_call(out_block.read, calls) if out_block else float("nan")
        set_us = _per_call(in_block.write, calls) if in_block else float("nan")
        return len(outs), get_us, len(ins), set_us
    finally:
        slave.terminate()
        slave.free()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmus", type=Path, default=REPO / "build" / "fmus")
    ap.add_argument("--calls", type=int, default=20000)
    args = ap.parse_args(argv)
    print(f"{'FMU':<20} {'outputs':>7} {'us/get':>8} {'inputs':>7} {'us/set':>8}")
    with tempfile.TemporaryDirectory(prefix="fmi_calls_") as tmp:
        for path in sorted(args.fmus.glob("*.fmu")):
            n_out, get_us, n_in, set_us = measure(path, Path(tmp), args.calls)
            print(f"{path.stem:<20} {n_out:>7} {get_us:>8.2f} {n_in:>7} {set_us:>8.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
