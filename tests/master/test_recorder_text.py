"""The compiled CSV formatter writes exactly the bytes of the recorder's former per-row `repr` code.

The reference below is the recorder's formatting code as it was before the block formatter (one
`repr` per value, rows joined by Python); the formatter under test is a different code path
(Ryu's shortest digits in numba and its own layout), so equality over random doubles of every
kind (all bit patterns: subnormals, -0.0, inf, nan, integers, powers of ten at the layout's
switch points) is a real check.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from harness import csv_text
from harness.recorder import format_rows

pytestmark = pytest.mark.skipif(not csv_text.AVAILABLE, reason="numba missing or disabled")


def old_rows(times: list[float], rows: list[list[float]]) -> bytes:
    """The recorder's former formatting: `repr(t) + "," + ",".join(map(repr, values))` per row."""
    pending = [repr(t) + "," + ",".join(map(repr, values)) if values else repr(t)
               for t, values in zip(times, rows, strict=True)]
    return ("\n".join(pending) + "\n").encode() if pending else b""


def from_bits(bits: int) -> float:
    return struct.unpack("<d", struct.pack("<Q", bits))[0]


EDGES = [0.0, -0.0, float("inf"), -float("inf"), float("nan"), 5e-324, -5e-324, 2.2250738585072014e-308,
         2.225073858507201e-308, 1.7976931348623157e308, 1e16, 9999999999999998.0, 1e15, 1e-4,
         9.999999999999999e-05, 1e-5, 0.1, 0.30000000000000004, 1.0, 123.0, 2.0**53, 2.0**53 + 2, 2.0**63,
         1e22, 1e23, 5e-5, 0.5, 1.5e300, -1.25e-310, 4.35, 2.0**-1074 * 3, 1e21, 1.2345678901234567e-7]

doubles = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True),
    st.integers(0, 2**64 - 1).map(from_bits),
    st.integers(-(2**53), 2**53).map(float),
    st.sampled_from(EDGES),
    st.integers(-330, 310).map(lambda e: float(f"1e{e}")),
)


def test_edge_values_one_by_one():
    for x in EDGES:
        assert csv_text.format_block(np.array([x]), np.zeros((1, 0))) == (repr(x) + "\n").encode(), x


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 6), st.integers(0, 7), st.data())
@example(1, 0, None)
def test_blocks_equal_the_old_repr_rows(n_rows, n_cols, data):
    if data is None:  # the explicit example: one row of only the time
        times, rows = [0.25], [[]]
    else:
        times = data.draw(st.lists(doubles, min_size=n_rows, max_size=n_rows))
        rows = [data.draw(st.lists(doubles, min_size=n_cols, max_size=n_cols)) for _ in times]
    values = np.array(rows, dtype=np.float64).reshape(len(times), n_cols)
    assert csv_text.format_block(np.array(times, dtype=np.float64), values) == old_rows(times, rows)


def test_many_random_bit_patterns():
    rng = np.random.default_rng(20261219)
    bits = rng.integers(0, 2**64 - 1, size=(2000, 50), dtype=np.uint64, endpoint=True)
    values = bits.view(np.float64)
    times = np.arange(2000) * 1e-4
    assert csv_text.format_block(times, values) == old_rows(times.tolist(), values.tolist())


def test_simulation_like_values():
    """Smooth signals and times t0 + k*h, the common case (16 or 17 digits, positional layout)."""
    k = np.arange(5000)
    times = 0.0 + k * 1e-4
    values = np.column_stack([1.4 + 0.002 * np.tanh(times), 1e-6 * np.sin(300 * times), 1e5 * np.cos(times),
                              np.round(times * 100)])
    assert csv_text.format_block(times, values) == old_rows(times.tolist(), values.tolist())


def test_python_fallback_rows_equal_the_old_rows():
    """The `%r` block path (integer blocks, or no numba) against the old code, floats and ints."""
    times = [0.0, 1e-4, 0.30000000000000004]
    floats = np.array([[1.0, -0.0], [5e-324, float("nan")], [1e16, 2.5]])
    assert format_rows(np.array(times), floats).encode() == old_rows(times, floats.tolist())
    ints = np.array([[1, -2], [0, 2**31 - 1], [3, 4]], dtype=np.int32)
    assert format_rows(np.array(times), ints).encode() == old_rows(times, ints.tolist())


def test_tables_match_ryus_published_entries():
    """Two entries of each table as printed in Ryu's d2s_full_table.h (computed here from 5**i)."""
    assert csv_text.POW5_INV_SPLIT[0].tolist() == [1, 2305843009213693952]
    assert csv_text.POW5_INV_SPLIT[1].tolist() == [11068046444225730970, 1844674407370955161]
    assert csv_text.POW5_SPLIT[0].tolist() == [0, 1152921504606846976]
    assert csv_text.POW5_SPLIT[1].tolist() == [0, 1441151880758558720]


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 8), st.integers(1, 6), st.data())
def test_values_repeating_the_row_above_are_the_same_text(n_rows, n_cols, data):
    """A value equal to the one above it is copied from the text above (the formatter's fast path):
    columns drawn from a few values, so that runs, alternations and changes all occur."""
    pool = data.draw(st.lists(doubles, min_size=1, max_size=3))
    times = data.draw(st.lists(doubles, min_size=n_rows, max_size=n_rows))
    rows = [[data.draw(st.sampled_from(pool)) for _ in range(n_cols)] for _ in times]
    values = np.array(rows, dtype=np.float64)
    assert csv_text.format_block(np.array(times, dtype=np.float64), values) == old_rows(times, rows)


def test_constant_columns_of_every_edge_value_and_the_widest_text():
    """Every edge value (nan and -0.0 included) and the 24-character texts held over many rows,
    beside a changing column, in one block and across blocks of a buffer that is reused."""
    widest = [-2.2250738585072014e-308, -1.2345678901234567e-100, -9.999999999999999e-05]
    constants = [*EDGES, *widest]
    n = 300
    times = np.arange(n) * 1e-4
    values = np.empty((n, len(constants) + 1))
    values[:, :-1] = constants
    values[:, -1] = np.sin(times * 1e3)
    buf = None
    for rows in (slice(0, 1), slice(0, n), slice(1, 7)):
        buf, end = csv_text.format_into(times[rows], values[rows], buf)
        assert buf[:end].tobytes() == old_rows(times[rows].tolist(), values[rows].tolist())
    assert [len(repr(x)) for x in widest] == [24, 24, 22]
