"""Exit status of FMI hosts that use our FMUs, over many runs, beside pythonfmu 0.7's own binaries.

    .venv/bin/python bench/hosts.py [--runs N] [--models PlatformDynamics ...] [--valgrind]

Builds every FMU twice into a temporary folder: as `harness build` does (our export library,
fmus/export/) and as pythonfmu's builder alone does (its prebuilt binary, run with the environment
`harness env` prints, which that binary needs). Then, for each FMU and binary:

* the generic C host tests/host/fmi2_host.c (FMI 2.0 calls only; dlopen RTLD_LOCAL and
  RTLD_GLOBAL; ending with dlclose, without dlclose, without fmi2FreeInstance, or with nothing
  after the last step), N runs of each, 20 steps, our binaries with an EMPTY environment;
* plain fmpy scripts (simulate_fmu; FMU2Slave with and without freeInstance), N runs each;
* with --valgrind, one C-host run under valgrind with numba on, counting reads of freed memory
  (minutes per FMU: numba's JIT is slow under valgrind).

Printed: runs that exited 0 / all runs, and the exit statuses seen otherwise (134 = SIGABRT).
"""

from __future__ import annotations

import argparse
import collections
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from buildtools.build import FMU_SOURCES, build_fmu  # noqa: E402
from buildtools.host_env import host_environment  # noqa: E402

EMPTY_ENV = {"PATH": "/usr/bin:/bin"}
ENDS = ("dlclose", "free", "terminate", "none")
FMPY_SCRIPT = """
import sys
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
path, mode = sys.argv[1], sys.argv[2]
if mode == "simulate":
    simulate_fmu(path, stop_time=0.02, output_interval=1e-3)
else:
    md = read_model_description(path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="s")
    s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    for k in range(20):
        s.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
    if mode == "free":
        s.terminate(); s.freeInstance()
"""


def compile_host(folder: Path) -> Path:
    import fmpy

    exe = folder / "fmi2_host"
    subprocess.run(["cc", "-std=c99", "-O1", f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(exe),
                    str(REPO / "tests" / "host" / "fmi2_host.c"), "-ldl"], check=True)
    return exe


def pythonfmu_only(source, dest: Path) -> Path:
    """The FMU as pythonfmu 0.7's builder alone makes it (its own binary)."""
    from pythonfmu.builder import FmuBuilder

    from buildtools.fmi_export import copy_fmus_package

    with tempfile.TemporaryDirectory() as tmp:
        package = copy_fmus_package(Path(tmp))
        return Path(FmuBuilder.build_FMU(source.script, dest=dest / f"{source.model_name}.fmu",
                                         project_files=[package]))


def unzip(fmu: Path, folder: Path) -> tuple[Path, str, str]:
    from fmpy import read_model_description

    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    md = read_model_description(str(fmu))
    return folder, md.coSimulation.modelIdentifier, md.guid


def host_command(exe: Path, unzipped: tuple[Path, str, str], end: str, scope: str) -> list[str]:
    folder, identifier, guid = unzipped
    cmd = [str(exe), str(folder), identifier, guid, "0.001", "20", "--end", end]
    return cmd + (["--global"] if scope == "global" else [])


Commands = list[tuple[list[str], dict[str, str] | None]]


def tally(commands: Commands, runs: int) -> tuple[int, int, collections.Counter]:
    ok, codes = 0, collections.Counter()
    for _ in range(runs):
        for cmd, env in commands:
            code = subprocess.run(cmd, env=env, capture_output=True, timeout=600).returncode
            ok += code == 0
            if code:
                codes[128 - code if code < 0 else code] += 1
    return ok, runs * len(commands), codes


def valgrind_freed_reads(exe: Path, unzipped: tuple[Path, str, str], env: dict[str, str]) -> int:
    proc = subprocess.run(["valgrind", *host_command(exe, unzipped, "dlclose", "local")], env=env,
                          capture_output=True, text=True, timeout=3600)
    return proc.stderr.count("free'd")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--models", nargs="*", default=[s.model_name for s in FMU_SOURCES])
    parser.add_argument("--valgrind", action="store_true")
    args = parser.parse_args()
    pythonfmu_env = {**EMPTY_ENV, **host_environment()}
    print(f"{'FMU':18} {'binary':10} {'C host (8 ways)':>18} {'fmpy scripts':>14} {'other exits':>14}"
          + ("  valgrind freed reads" if args.valgrind else ""))
    with tempfile.TemporaryDirectory(prefix="bench_hosts_") as tmp:
        root = Path(tmp)
        exe = compile_host(root)
        for source in (s for s in FMU_SOURCES if s.model_name in args.models):
            variants = {
                "ours": (build_fmu(source, root / "ours"), EMPTY_ENV),
                "pythonfmu": (pythonfmu_only(source, root / "pythonfmu"), pythonfmu_env),
            }
            for label, (fmu, env) in variants.items():
                unzipped = unzip(fmu, root / label / source.model_name)
                host = [(host_command(exe, unzipped, end, scope), env)
                        for end in ENDS for scope in ("local", "global")]
                fmpy = [([sys.executable, "-c", FMPY_SCRIPT, str(fmu), mode], None) for mode in
                        ("simulate", "free", "no-free")]
                h_ok, h_all, h_codes = tally(host, args.runs)
                f_ok, f_all, f_codes = tally(fmpy, args.runs)
                other = dict(h_codes + f_codes)
                line = (f"{source.model_name:18} {label:10} {f'{h_ok}/{h_all}':>18} {f'{f_ok}/{f_all}':>14} "
                        f"{str(other or '-'):>14}")
                if args.valgrind and shutil.which("valgrind"):
                    line += f"  {valgrind_freed_reads(exe, unzipped, env)}"
                print(line, flush=True)


if __name__ == "__main__":
    main()
