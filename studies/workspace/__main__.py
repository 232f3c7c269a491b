"""python -m studies.workspace --poses N --cosim M --out DIR [--workers W | --scheduler ADDRESS]"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

# small dense matrices: single-threaded BLAS (as the Dask nanny sets for its workers) is 2-3x faster
for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.workspace",
                                description="the workspace, its linear map and a co-simulated sample "
                                            "(resumable: rerun the same command)")
    p.add_argument("--poses", type=int, required=True, help="poses of the linear map")
    p.add_argument("--cosim", type=int, required=True, help="co-simulated rows (variants x 3 scenarios)")
    p.add_argument("--out", type=Path, required=True)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one per core)")
    g.add_argument("--scheduler", help="an existing Dask cluster, tcp://HOST:PORT")
    p.add_argument("--stop-time", type=float, help="co-simulation stop time (default: each archive's own)")
    p.add_argument("--volume-samples", type=int, default=400_000, help="Monte-Carlo samples per volume")
    p.add_argument("--chunk-poses", type=int, default=200, help="poses per linear-map task")
    args = p.parse_args(argv)
    from harness.errors import HarnessError
    from studies.workspace.study import Options, run

    try:
        rec = run(Options(args.poses, args.cosim, args.out, args.workers, args.scheduler, args.stop_time,
                          args.volume_samples, args.chunk_poses))
    except HarnessError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"wrote {args.out}: {rec['linear_map']['rows']} linear-map rows"
          + (f", {rec['cosim']['rows']} co-simulated rows" if "cosim" in rec else "")
          + f" in {rec['wall_s']:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
