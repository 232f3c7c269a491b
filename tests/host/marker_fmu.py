"""A one-output FMU for the side-by-side test: `marker` is `BUILD_MARKER` of the bundled
`fmus.common.errors` (the test bundles two copies of the package that differ only there)."""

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
        self.setup()
