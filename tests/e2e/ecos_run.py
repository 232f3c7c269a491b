"""Run an SSP archive in Ecos (pip ecospy) and write variables at every communication point.

    python ecos_run.py ARCHIVE STEP STOP PARAMETER_SET OUT.csv COMPONENT.VARIABLE [...]

Writes OUT.csv (`time` and the variables, full precision; first row after initialisation) and
prints `complete <rows>` once it is closed. Then it terminates and frees the simulation and returns
normally, so a crash of the FMU binaries at process exit shows in the exit code. Ecos's shared
library needs libtbb.so.12 (pip tbb), which is not on the library path: it is loaded first from
the tbb distribution's files. Runs in its own process: pythonfmu FMUs load into its interpreter.
"""

import ctypes
import sys
from importlib.metadata import distribution


def _load_tbb() -> None:
    lib = next(f for f in distribution("tbb").files if f.name == "libtbb.so.12")
    ctypes.CDLL(str(lib.locate()), mode=ctypes.RTLD_GLOBAL)


def main() -> None:
    archive, step, stop, parameter_set, out, *names = sys.argv[1:]
    _load_tbb()
    from ecospy import EcosLib, EcosSimulation, SimulationListener

    EcosLib.set_log_level("err")
    ids = [n.replace(".", "::", 1) for n in names]
    sim = EcosSimulation(step_size=float(step), ssp_path=archive)
    rows: list[list[float]] = []

    def record(t: float) -> None:
        rows.append([t, *(sim.get_real(i) for i in ids)])

    class Recorder(SimulationListener):
        def post(self, info) -> None:
            record(info.time)

    sim.add_listener("recorder", Recorder())
    sim.init(parameter_set=parameter_set)
    record(sim.get_time())
    sim.step(round(float(stop) / float(step)))
    with open(out, "w") as f:
        f.write(",".join(["time", *names]) + "\n")
        for row in rows:
            f.write(",".join(repr(v) for v in row) + "\n")
    print(f"complete {len(rows)}", flush=True)
    sim.terminate()
    sim.free()


if __name__ == "__main__":
    main()
