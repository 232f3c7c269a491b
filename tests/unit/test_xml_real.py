"""xml_real: the one float-to-XML formatting, exact (it parses back to the same double)."""

import math

import numpy as np
import pytest

from fmus.common.variables import xml_real

HARD = (0.17453292519943295, 1.3683514387105964, 0.1 + 0.2, 1 / 3, 5e-324, 2.2250738585072014e-308,
        1.7976931348623157e308, -0.0, 1e-4, 123456789.12345679, math.pi / 180)


@pytest.mark.parametrize("x", HARD)
def test_parses_back_bit_for_bit(x):
    text = xml_real(x)
    assert float(text).hex() == x.hex() and math.copysign(1, float(text)) == math.copysign(1, x)
    assert xml_real(np.float64(x)) == text  # numpy scalars too (repr would write "np.float64(...)")


def test_sixteen_digits_would_not_round_trip():
    assert any(float(f"{x:.16g}") != x for x in HARD)  # what pythonfmu writes: why xml_real exists


@pytest.mark.parametrize("x", [math.inf, -math.inf, math.nan])
def test_refuses_non_finite(x):
    with pytest.raises(ValueError, match="exact finite"):
        xml_real(x)
