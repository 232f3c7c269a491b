"""How many equal internal sub-steps a communication step needs (no FMI imports)."""

from __future__ import annotations

import math

from fmus.common.errors import ModelError

#: The most internal sub-steps one communication step may take: beyond this a step would run for
#: minutes or never end (`h_sub = 1e-300`); 1e6 is 1000 x the most any scenario needs.
MAX_SUBSTEPS = 1_000_000


def substeps(h: float, h_max: float, name: str = "h_sub") -> int:
    """ceil(h / h_max) with a relative tolerance of 1e-9, at least 1: h = 3 h_max gives 3 even when
    the division rounds up to 3.0000000000000004, and 1.1e-3 / 1e-4 gives 11.

    Raises ModelError naming the parameter `name` (the sub-step h_max) when the count is not finite
    or exceeds MAX_SUBSTEPS.
    """
    n = h / h_max * (1.0 - 1e-9)
    if not (math.isfinite(n) and n <= MAX_SUBSTEPS):
        raise ModelError(
            f"parameter {name} = {h_max!r} s would need {n:.3g} internal sub-steps for a step of {h!r} s "
            f"(at most {MAX_SUBSTEPS}): increase {name}"
        )
    return max(1, math.ceil(n))
