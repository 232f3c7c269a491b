"""Toy FMU for the sweep tests: a second-order servo y'' = wn^2 (u - y) - 2 zeta wn y'.

Integrated with `substeps` explicit midpoint sub-steps per communication step (the knob the benchmark
turns to make a variant cost what a real one does). Bad input: `wn <= 0` or `substeps < 1` is a
ModelError at initialization; `t_fail` makes do_step fail (fmi2Discard) from that time on; a
negative `zeta` makes the response diverge, which is reported as a ModelError once |y| > 1e6.
"""

from __future__ import annotations

from fmus.common.errors import ModelError
from fmus.common.slave import TableSlave
from fmus.common.variables import Variable


class SweepToyPlant(TableSlave):
    """Second-order servo following input u; output y (no feed-through)."""

    STATE = ("pos", "vel")
    VARIABLES = (
        Variable("wn", "parameter", 20.0, "1/s", "natural frequency"),
        Variable("zeta", "parameter", 0.7, "1", "damping ratio"),
        Variable("y0", "parameter", 0.0, "m", "initial position"),
        Variable("substeps", "parameter", 1, "", "integration sub-steps per communication step"),
        Variable("t_fail", "parameter", 1e300, "s", "do_step fails from this time on"),
        Variable("u", "input", 0.0, "m", "position command"),
        Variable("y", "output", 0.0, "m", "position", depends_on=()),
    )

    def setup(self) -> None:
        v = self.values
        if not v["wn"] > 0:
            raise ModelError(f"parameter wn must be positive, got {v['wn']}")
        if int(v["substeps"]) < 1:
            raise ModelError(f"parameter substeps must be >= 1, got {v['substeps']}")
        self.pos = float(v["y0"])
        self.vel = 0.0
        v["y"] = self.pos

    def step(self, t: float, h: float) -> None:
        v = self.values
        if t + h > v["t_fail"] + 1e-12:
            raise ModelError(f"toy failure requested at t_fail={v['t_fail']}")
        wn, zeta, u = v["wn"], v["zeta"], v["u"]
        n = int(v["substeps"])
        dt = h / n
        p, q = self.pos, self.vel
        for _ in range(n):
            a = wn * wn * (u - p) - 2.0 * zeta * wn * q
            pm, qm = p + 0.5 * dt * q, q + 0.5 * dt * a
            am = wn * wn * (u - pm) - 2.0 * zeta * wn * qm
            p, q = p + dt * qm, q + dt * am
        if abs(p) > 1e6:
            raise ModelError(f"diverged: |y| = {abs(p):.3g} m > 1e6 m")
        self.pos, self.vel = p, q
        v["y"] = p
