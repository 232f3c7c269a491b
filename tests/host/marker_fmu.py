"""A one-output FMU for the Python-host tests: `marker` is `BUILD_MARKER` of the bundled
`fmus.common.errors` (a test bundles two copies of the package that differ only there); its first
step imports a module lazily (a test deletes the first extraction before that)."""

from __future__ import annotations

from fmus.common import errors
from fmus.common.slave import TableSlave
from fmus.common.variables import Variable


class Marker(TableSlave):
    """marker = fmus.common.errors.BUILD_MARKER of the code this FMU runs (0 when absent)."""

    VARIABLES = (Variable("marker", "output", 0.0, "1", "BUILD_MARKER of the bundled package"),)

    def setup(self) -> None:
        self.values["marker"] = float(getattr(errors, "BUILD_MARKER", 0.0))

    def step(self, t: float, h: float) -> None:
        from fmus.hydraulics import valves  # imported lazily, on the first step only

        assert valves.__name__.endswith("hydraulics.valves")
        self.setup()
