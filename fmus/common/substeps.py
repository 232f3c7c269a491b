"""How many equal internal sub-steps a communication step needs (no FMI imports)."""

from __future__ import annotations

import math


def substeps(h: float, h_max: float) -> int:
    """ceil(h / h_max) with a relative tolerance of 1e-9, at least 1: h = 3 h_max gives 3 even when
    the division rounds up to 3.0000000000000004, and 1.1e-3 / 1e-4 gives 11."""
    return max(1, math.ceil(h / h_max * (1.0 - 1e-9)))
