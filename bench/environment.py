"""Benchmark of the Environment FMU's adapter in process (no FMU build needed).

Prints us per communication step of the Environment slave (set the 12 Real inputs, doStep, get its
10 Real outputs) with the tool point in contact and slipping and the push active, and the cost of
the readable reference `environment_wrench` and of the compiled kernel alone (when present).

    .venv/bin/python bench/environment.py

Figures are the best of 5 repeats in CPU time of the process; compare runs made side by side.
"""

from __future__ import annotations

import time
import timeit

import numpy as np

from fmus.common.vocabulary import POSE, TWIST
from fmus.environment.contact import environment_wrench
from fmus.environment.environment_fmu import Environment
from fmus.environment.table import plane_contact, push_schedule


def best_us(func, number: int, repeat: int = 5) -> float:
    """Best of `repeat` runs, us per call, in CPU time of this process."""
    return min(timeit.repeat(func, number=number, repeat=repeat, timer=time.process_time)) / number * 1e6


def main() -> None:
    env = Environment(instance_name="bench")
    names = [v.name for v in env.VARIABLES]
    vr = {n: i for i, n in enumerate(names)}
    env.set_real([vr["push_force"], vr["push_rise"]], [200.0, 0.01])
    env.enter_initialization_mode()
    env.exit_initialization_mode()
    pose = [0.001, -0.002, env.values["plane_z"] - 0.1 + 2e-4, 0.01, -0.02, 0.03]  # 0.2 mm in
    twist = [0.02, -0.01, 0.001, 0.1, -0.05, 0.02]  # slipping
    in_vrs = [vr[n] for n in (*POSE, *TWIST)]
    in_values = pose + twist
    out_vrs = [i for i, v in enumerate(env.VARIABLES) if v.causality == "output"]
    t = [0.12]

    def fmu_step() -> None:
        env.set_real(in_vrs, in_values)
        env.do_step(t[0], 1e-4)
        env.get_real(out_vrs)

    fmu_step()
    assert env.values["normal_force"] > 0.0 and env.values["push"] > 0.0, "bench inputs: not in contact"
    contact, push = plane_contact(env.values), push_schedule(env.values)
    p, w = np.array(pose), np.array(twist)
    print(f"Environment step (set 12, doStep, get 10) (us): {best_us(fmu_step, 5000):.2f}")
    print(f"reference environment_wrench (us):              "
          f"{best_us(lambda: environment_wrench(contact, push, 0.12, p, w), 5000):.2f}")
    try:
        from fmus.environment.kernel import environment_outputs, pack
    except ImportError:
        return
    packed, out = pack(contact, push), np.empty(10)
    print(f"compiled environment_outputs (us):              "
          f"{best_us(lambda: environment_outputs(packed, 0.12, p, w, out), 20000):.2f}")


if __name__ == "__main__":
    main()
