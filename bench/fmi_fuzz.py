"""The long fuzz corpus of the FMI interface: seeded random FMI 2.0 call sequences against every FMU.

    .venv/bin/python bench/fmi_fuzz.py [--fmus build/fmus] [--sequences 100] [--calls 300] [--seed 1000]
                                       [--valgrind]

Compiles tests/host/fmi2_hostile.c and runs its fuzz mode on each built FMU (unzipped into a
temporary folder, an empty environment): `--sequences` sequences of `--calls` calls each, seeds
`--seed`, `--seed`+1, ..., every sequence in a child process under a time limit (see the C file for
what a sequence does). Prints per FMU the sequences, clean ones, signals, hangs, unlogged refusals
and the wall time. The suite runs a short corpus (tests/host/test_fmi2_fuzz.py); `--valgrind` runs
each child under memcheck (slow: a few sequences) and counts the processes with invalid accesses.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "host"))
from host_support import genuine_valgrind_reports, hostile_state  # noqa: E402

SUMMARY = re.compile(r"fuzz: (\d+) sequences, (\d+) clean, (\d+) signals, (\d+) hangs, (\d+) unlogged")
SECONDS = 120


def compile_host(folder: Path) -> Path:
    import fmpy

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SystemExit("no C compiler")
    exe = folder / "fmi2_hostile"
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run([cc, "-std=c99", "-O1", f"-I{include}", "-o", str(exe),
                    str(REPO / "tests" / "host" / "fmi2_hostile.c"), "-ldl", "-lm"], check=True)
    return exe


def main(argv: list[str] | None = None) -> int:
    from fmpy import read_model_description

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus", type=Path, default=REPO / "build" / "fmus")
    parser.add_argument("--sequences", type=int, default=100)
    parser.add_argument("--calls", type=int, default=300)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--valgrind", action="store_true")
    args = parser.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="fmi_fuzz_"))
    failed = False
    try:
        exe = compile_host(work)
        state, canary = hostile_state(work)
        head = f"{'FMU':<18}{'sequences':>10}{'clean':>7}{'signals':>8}{'hangs':>6}{'unlogged':>9}"
        print(head + f"{'wall s':>8}" + ("  valgrind" if args.valgrind else ""))
        for fmu in sorted(args.fmus.glob("*.fmu")):
            md = read_model_description(str(fmu))
            folder = work / fmu.stem
            with zipfile.ZipFile(fmu) as zf:
                zf.extractall(folder)
            wrapper: list[str] = []
            env = {"PATH": "/usr/bin:/bin"}
            if args.valgrind:
                wrapper = ["valgrind", "-q", f"--log-file={work}/{fmu.stem}.vg.%p.log"]
                env["STEWART_NO_NUMBA"] = "1"
            t0 = time.perf_counter()
            result = subprocess.run(
                [*wrapper, str(exe), str(folder), md.coSimulation.modelIdentifier, md.guid, "fuzz",
                 str(len(md.modelVariables)), str(args.seed), str(args.sequences), str(args.calls),
                 str(SECONDS), str(state)], env=env, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            found = SUMMARY.search(result.stdout)
            counts = found.groups() if found else ("?",) * 5
            extra = ""
            if args.valgrind:
                logs = list(work.glob(f"{fmu.stem}.vg.*.log"))
                invalid = re.compile(r"Invalid (read|write|free)|free'd")
                bad = [p for p in logs if invalid.search(genuine_valgrind_reports(p.read_text()))]
                extra = f"  {len(bad)} of {len(logs)} processes with invalid accesses"
                failed |= bool(bad)
            cells = "".join(f"{c:>{w}}" for c, w in zip(counts, (10, 7, 8, 6, 9), strict=True))
            print(f"{fmu.stem:<18}{cells}{wall:>8.1f}{extra}")
            failed |= result.returncode != 0
        if canary.exists():
            print("the canary file exists: a deserialized state ran code")
            failed = True
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
