"""Inputs that move, for the tests that must see a host skip `fmi2SetReal` or an FMU state that does
not restore: each FMU's reference case (fmus/<folder>/reference/result.py, the source of its
`<Model>_in.csv`), whose inputs and parameters make the outputs move."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fmus.reference import results
from fmus.reference.case import Case


def case(model: str) -> Case:
    return results.case(model)


def inputs_at_step(model: str, k: int) -> dict[str, float]:
    """The case's inputs held over step k (t_k = k h of the case)."""
    c = case(model)
    return dict(c.inputs(k * c.h))


def ramps(model: str, n_steps: int) -> dict[str, tuple[float, float]]:
    """Per input, (a, b) of the ramp u_k = a + b k (what a host that only ramps can feed): from the
    case's value at t = 0 to its farthest excursion over the case, reached at step `n_steps`."""
    table = case(model).input_table()
    out = {}
    for name, values in table.items():
        far = values[int(np.argmax(np.abs(values - values[0])))]
        out[name] = (float(values[0]), float(far - values[0]) / n_steps)
    return out


def real_parameters(model: str) -> dict[str, float]:
    """The case's parameters that are Real (a host that sets only Reals can set these)."""
    return {n: v for n, v in case(model).parameters.items() if isinstance(v, float)}


def moving_columns(rows: Sequence[Sequence[float]]) -> int:
    """How many columns of `rows` take more than one value."""
    data = np.asarray(rows, dtype=float)
    return int(np.sum(np.ptp(data, axis=0) > 0)) if data.size else 0
