"""The speed yardstick: the most trivial pythonfmu FMU (y = u), one line of work per step."""

from pythonfmu.enums import Fmi2Causality
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.variables import Real


class Yardstick(Fmi2Slave):
    """Copies its input `u` to its output `y` at every step."""

    author = "Stewart co-simulation project"
    description = "Trivial FMU used as the benchmark yardstick"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time: float, step_size: float) -> bool:
        self.y = self.u
        return True
