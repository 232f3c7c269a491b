"""One recorded row, copied from the components' value arrays into the recorder's block (compiled).

The recorder samples the same value arrays at every row (the master's preallocated output and
probe blocks, updated in place) into the same block arrays, so every address is fixed: `plan`
packs them once, and `gather(plan, n, time)` stores row n of the block (its time, and each column
converted to float64 as numpy's concatenation into a float64 row does) in one compiled call. The
recorder holds all these arrays (they stay alive) and uses numpy when `plan` is None.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from harness import raw_memory

#: source dtype -> kind code of the compiled copy
KINDS = {np.dtype(np.float64): 0, np.dtype(np.int32): 1, np.dtype(np.int64): 2, np.dtype(np.bool_): 3}
#: the plan's first rows: (address of the block's first row, bytes per row), (address of the
#: first time, bytes per time); then one row (element address, kind) per column
HEADER_ROWS = 2


def plan(arrays: Sequence[np.ndarray], columns: Sequence[tuple[int, int]], times: np.ndarray,
         values: np.ndarray) -> np.ndarray | None:
    """The int64 plan (see HEADER_ROWS) of columns given as (array number, index) into the float64
    block `times`, `values` (C-contiguous); None without numba or when an array's dtype has no
    compiled copy."""
    if not raw_memory.AVAILABLE or any(a.dtype not in KINDS for a in arrays):
        return None
    if times.dtype != np.float64 or values.dtype != np.float64 or not values.flags.c_contiguous:
        raise ValueError("the block must be C-contiguous float64 arrays")
    if values.shape[1] != len(columns) or len(times) != len(values):
        raise ValueError("the block's shape does not match the columns")
    rows = np.empty((HEADER_ROWS + len(columns), 2), dtype=np.int64)
    rows[0] = (values.ctypes.data, values.strides[0])
    rows[1] = (times.ctypes.data, times.strides[0])
    for c, (j, i) in enumerate(columns):
        a = arrays[j]
        if not 0 <= i < len(a):
            raise IndexError(f"column {c}: index {i} outside its array of {len(a)}")
        rows[HEADER_ROWS + c] = (a.ctypes.data + i * a.strides[0], KINDS[a.dtype])
    return rows


def _gather(plan: np.ndarray, n: int, time: float) -> None:
    row = plan[0, 0] + n * plan[0, 1]
    put_float64(plan[1, 0] + n * plan[1, 1], time)
    for c in range(plan.shape[0] - HEADER_ROWS):
        source = plan[HEADER_ROWS + c, 0]
        kind = plan[HEADER_ROWS + c, 1]
        if kind == 0:
            x = get_float64(source)
        elif kind == 1:
            x = float(get_int32(source))
        elif kind == 2:
            x = float(get_int64(source))
        else:
            x = 1.0 if get_uint8(source) else 0.0
        put_float64(row + 8 * c, x)


gather = None
if raw_memory.AVAILABLE:
    import numba

    from harness.raw_memory import get_float64, get_int32, get_int64, get_uint8, put_float64

    gather = numba.njit(cache=True, nogil=True)(_gather)
