"""Run an unpacked SSP archive in libcosim (libcosimpy) and print the last values of variables.

    python libcosim_last_values.py FOLDER STOP_TIME COMPONENT MODEL VAR [VAR ...]

libcosim takes its step from the archive's osp:FixedStepAlgorithm annotation; its times are integer
nanoseconds. Runs in its own process: pythonfmu FMUs load into the host's interpreter.
"""

import os
import sys

from fmpy import read_model_description
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver


def main() -> None:
    folder, stop, component, model, *names = sys.argv[1:]
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(ssp_path=folder)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer=observer)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    md = read_model_description(os.path.join(folder, "resources", f"{model}.fmu"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ex.simulate_until(target_time=int(round(float(stop) * 1e9)))
    refs = [vr[n] for n in names]
    values = observer.last_real_values(slave_index=index[component], variable_references=refs)
    print(" ".join(repr(v) for v in values))
    # a normal interpreter exit: the test checks its status (libcosim aborted here with pythonfmu's
    # binaries, after the results)


if __name__ == "__main__":
    main()
