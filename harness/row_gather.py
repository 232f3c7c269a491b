"""One recorded row, copied from the components' value arrays into the recorder's block (compiled).

The recorder samples the same value arrays at every row (the master's preallocated output and
probe blocks, updated in place), so the source of each column is a fixed address: `plan` packs
(address, kind) per column once, and `gather(plan, row_address, time_address, time)` stores the
time and copies a row in one compiled call, converting Integer and Boolean values to float64 as
numpy's concatenation into a float64 row does. The recorder holds the arrays (they stay alive)
and uses numpy when `plan` is None."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from harness import raw_memory

#: source dtype -> kind code of the compiled copy
KINDS = {np.dtype(np.float64): 0, np.dtype(np.int32): 1, np.dtype(np.int64): 2, np.dtype(np.bool_): 3}


def plan(arrays: Sequence[np.ndarray], columns: Sequence[tuple[int, int]]) -> np.ndarray | None:
    """(m, 2) int64 rows (element address, kind) for columns given as (array number, index);
    None without numba or when an array's dtype has no compiled copy."""
    if not raw_memory.AVAILABLE or any(a.dtype not in KINDS for a in arrays):
        return None
    rows = np.empty((len(columns), 2), dtype=np.int64)
    for c, (j, i) in enumerate(columns):
        a = arrays[j]
        if not 0 <= i < len(a):
            raise IndexError(f"column {c}: index {i} outside its array of {len(a)}")
        rows[c] = (a.ctypes.data + i * a.strides[0], KINDS[a.dtype])
    return rows


def _gather(plan: np.ndarray, row_address: int, time_address: int, time: float) -> None:
    put_float64(time_address, time)
    for c in range(plan.shape[0]):
        source = plan[c, 0]
        kind = plan[c, 1]
        if kind == 0:
            x = get_float64(source)
        elif kind == 1:
            x = float(get_int32(source))
        elif kind == 2:
            x = float(get_int64(source))
        else:
            x = 1.0 if get_uint8(source) else 0.0
        put_float64(row_address + 8 * c, x)


gather = None
if raw_memory.AVAILABLE:
    import numba

    from harness.raw_memory import get_float64, get_int32, get_int64, get_uint8, put_float64

    gather = numba.njit(cache=True, nogil=True)(_gather)
