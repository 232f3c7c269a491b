"""The compiled row copy of the recorder against numpy's concatenation of the same arrays.

`harness.row_gather` reads each column at its element's address, converting to float64; the
reference is the recorder's numpy path (np.concatenate into a float64 row, then the columns'
indices), so a wrong address, stride, kind or conversion shows as a different row.
"""

from __future__ import annotations

import numpy as np
import pytest

from harness import raw_memory, row_gather

pytestmark = pytest.mark.skipif(not raw_memory.AVAILABLE, reason="numba missing or disabled")


def arrays_of_every_kind(rng: np.random.Generator) -> list[np.ndarray]:
    floats = rng.standard_normal(5)
    floats[1] = np.nan
    return [
        floats,
        rng.integers(-(2**31), 2**31 - 1, size=3, dtype=np.int32),
        rng.integers(-(2**62), 2**62, size=2, dtype=np.int64),
        np.array([True, False, True]),
        rng.standard_normal(8)[::2],  # a strided view
    ]


def test_rows_equal_numpy_concatenation_for_every_kind_and_order():
    rng = np.random.default_rng(7)
    arrays = arrays_of_every_kind(rng)
    columns = [(j, i) for j, a in enumerate(arrays) for i in range(len(a))]
    columns = [columns[c] for c in rng.permutation(len(columns))] + [(0, 0), (3, 1)]  # repeats too
    offsets = np.cumsum([0, *(len(a) for a in arrays)])
    flat_index = [offsets[j] + i for j, i in columns]
    times = np.zeros(4)
    values = np.zeros((4, len(columns)))
    plan = row_gather.plan(arrays, columns, times, values)
    assert plan is not None
    for n in range(4):
        for a in arrays:  # new values in place, as the master's blocks
            a[...] = rng.integers(-9, 9, size=len(a)).astype(a.dtype) if a.dtype != np.float64 \
                else rng.standard_normal(len(a))
        row_gather.gather(plan, n, 0.5 * n)
        expected = np.concatenate(arrays).astype(np.float64)[flat_index]
        assert np.array_equal(values[n].view(np.uint64), expected.view(np.uint64))
        assert times[n] == 0.5 * n
    assert np.all(values[:, -1] == values[:, -1].astype(bool))  # the Boolean as 0.0 / 1.0


def test_unknown_dtype_means_no_plan_and_bad_index_is_refused():
    times, values = np.zeros(2), np.zeros((2, 1))
    assert row_gather.plan([np.zeros(2, dtype=np.float32)], [(0, 1)], times, values) is None
    with pytest.raises(IndexError):
        row_gather.plan([np.zeros(2)], [(0, 2)], times, values)
