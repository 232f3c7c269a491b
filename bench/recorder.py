"""Cost of the recorder per recorded row: 100 float columns, 10k rows, each output format.

    python bench/recorder.py [--rows 10000] [--columns 100] [--constant 0]

A stand-in execution publishes the columns from ten components (ten arrays of outputs, as the
master's output blocks, here views of one buffer); every row is new standard-normal doubles
(copied into the buffer before each sample; that copy is timed separately and subtracted), but
for `--constant` columns that hold one value throughout (as inputs and parameters do).
Measured: `sample` for every row plus `commit` (the last block's formatting, the file
closed and renamed), in microseconds per row, wall and CPU time of this process (the CPU time is
the steadier figure on a shared machine), after a first small run that pays the imports and the
load of the compiled CSV formatter (printed as "first use"). Formats whose optional dependency is missing are
skipped with a note.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness import recorder as _recorder


@dataclass
class _Var:
    causality: str = "output"
    type: str = "Real"
    unit: str | None = "m"


class _Component:
    def __init__(self, names: list[str]) -> None:
        self.variables = {n: _Var() for n in names}


class _Execution:
    """What the recorder uses of harness.master.Execution."""

    def __init__(self, n_components: int, per_component: int) -> None:
        names = [f"y{i}" for i in range(per_component)]
        self.by_name = {f"c{j}": _Component(names) for j in range(n_components)}
        self.buffer = np.zeros(n_components * per_component)  # one copy per row updates all
        self.arrays = {c: self.buffer[j * per_component : (j + 1) * per_component]
                       for j, c in enumerate(self.by_name)}

    def watch(self, component: str, variable: str) -> None:
        pass

    def watched_arrays(self, component: str, variable: str) -> tuple[np.ndarray, int]:
        return self.arrays[component], int(variable[1:])

    def refresh_probes(self) -> None:
        pass


def bench(suffix: str, rows: int, columns: int, constant: int = 0) -> tuple[float, float]:
    """(wall, CPU) microseconds per row."""
    n_comp = 10
    per = columns // n_comp
    ex = _Execution(n_comp, per)
    variables = [(c, f"y{i}") for c in ex.by_name for i in range(per)]
    data = np.random.default_rng(0).standard_normal((rows, n_comp * per))
    data[:, :constant] = data[0, :constant]
    with tempfile.TemporaryDirectory() as tmp:
        rec = _recorder.CsvRecorder(Path(tmp) / f"out{suffix}", variables)
        rec.attach(ex)
        buffer = ex.buffer
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(rows):
            buffer[:] = data[k]
            rec.sample(k, 1e-4 * k)
        rec.commit(True)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(rows):  # the copies into the stand-in arrays alone
            buffer[:] = data[k]
        wall -= time.perf_counter() - t0
        cpu -= time.process_time() - c0
    return wall / rows * 1e6, cpu / rows * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=10_000)
    parser.add_argument("--columns", type=int, default=100)
    parser.add_argument("--constant", type=int, default=0, help="columns that never change")
    args = parser.parse_args()
    formats = getattr(_recorder, "FORMATS", {".csv": None})
    for suffix in formats:
        try:
            if hasattr(_recorder, "output_format"):
                _recorder.output_format(Path(f"x{suffix}"))
        except Exception as err:  # a missing optional dependency
            print(f"{suffix:9s} skipped: {err}")
            continue
        t0 = time.perf_counter()
        bench(suffix, 10, args.columns)  # imports, the compiled formatter's first load
        first = time.perf_counter() - t0
        wall, cpu = bench(suffix, args.rows, args.columns, args.constant)
        constant = f", {args.constant} of them constant" if args.constant else ""
        print(f"{suffix:9s} {wall:7.2f} us/row wall, {cpu:7.2f} us/row CPU "
              f"({args.columns} float columns{constant}, {args.rows} rows; first use {first:.2f} s)")


if __name__ == "__main__":
    main()
