"""Benchmark of the workspace study's linear map: cost per (pose, payload) and where it goes.

Serial, in this process, over random poses of the workspace at one payload: the whole row pair
(both schemes) and its parts (model assembly, poles, gain margin, linear step response, holding
forces), with single-threaded BLAS as in a Dask worker (the nanny sets it; multi-threaded BLAS on
these small matrices is 2-3x slower here); and the vectorised workspace test (reach) per pose.
Speed is reported, never asserted.

    .venv/bin/python bench/workspace.py [--poses 50]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):  # as in a Dask worker
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fmus.common.kinematics import Geometry  # noqa: E402
from fmus.controllers.design.linear_analysis import closed_loop_poles, gain_margin, linear_model  # noqa: E402
from studies.workspace import reach as ws  # noqa: E402
from studies.workspace.linear import PAPER_MOVE, SCHEMES, holding_forces, linear_response, pose_rows  # noqa: E402


def _per(fn, items) -> float:
    t = time.perf_counter()
    for it in items:
        fn(it)
    return 1e3 * (time.perf_counter() - t) / len(items)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--poses", type=int, default=50)
    n = ap.parse_args().poses
    poses = ws.sample_inside(n, np.random.default_rng(1))
    geom = Geometry.reference()
    models = [linear_model(p, geom, top_mass=250.0) for p in poses]
    print(f"{n} poses, payload 250 kg, serial, ms per pose:")
    rows = [
        ("whole row pair (both schemes)", lambda p: pose_rows(p, 250.0, geom), poses),
        ("linear_model", lambda p: linear_model(p, geom, top_mass=250.0), poses),
        ("holding forces", lambda p: holding_forces(p, 250.0, geom), poses),
    ]
    for s, g in SCHEMES.items():
        decay = [-closed_loop_poles(m, s, g).real.max() for m in models]
        ok = [(m, d) for m, d in zip(models, decay, strict=True) if d > 0]
        rows += [
            (f"{s} poles", lambda m, s=s, g=g: closed_loop_poles(m, s, g), models),
            (f"{s} gain margin", lambda m, s=s, g=g: gain_margin(m, s, g, rel_tol=1e-2, allow_unstable=True),
             models),
            (f"{s} step response", lambda md, s=s: linear_response(md[0], s, PAPER_MOVE, md[1]), ok),
        ]
    for name, fn, items in rows:
        print(f"  {name:32s} {_per(fn, items):8.2f}")
    big = ws.sample_box(200_000, np.random.default_rng(2))
    t = time.perf_counter()
    ws.reach(big)
    print(f"  workspace test (vectorised)    {1e3 * (time.perf_counter() - t) / len(big):8.5f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
