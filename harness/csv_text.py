"""CSV rows of float64 blocks as bytes, exactly as Python's `repr` writes each double (compiled).

Python's `repr(float)` is the SHORTEST decimal string that reads back as the same double (of
several, the closest), laid out as `repr` does: positional when the decimal exponent is in
[-4, 16), else `d.ddde+XX` with at least two exponent digits; `inf`, `-inf`, `nan`, `-0.0`.
The shortest digits come from the Ryu algorithm (Ulf Adams, "Ryu: fast float-to-string
conversion", PLDI 2018; the d2s routine with its full tables, which are computed here from their
definition with Python integers), in numba's uint64 arithmetic and LLVM's 128-bit products.

`format_into(times, values, buf)` writes the CSV lines of a block (time then the values, `,`
between, `\\n` after each row) into one uint8 buffer in one compiled call, with no Python object
per value; `format_block` gives them as bytes. A value equal to the one above it in its column
(a constant input or parameter) is a copy of the text above. The common layouts (`0.000ddd`,
`dd.ddd`) are written without branches on the data (random signs and magnitudes mispredict).
numba missing or disabled (`STEWART_NO_NUMBA=1`): `AVAILABLE` is False and the recorder formats
with `repr` (same bytes, slower). The equality with `repr` is a property test
(tests/master/test_recorder_text.py).
"""

from __future__ import annotations

import numpy as np

from harness.raw_memory import AVAILABLE

if AVAILABLE:
    import numba

_POW5_INV_BITCOUNT = 125
_POW5_BITCOUNT = 125
_MASK64 = (1 << 64) - 1


def _tables() -> tuple[np.ndarray, np.ndarray]:
    """DOUBLE_POW5_INV_SPLIT (342 entries) and DOUBLE_POW5_SPLIT (326), as (n, 2) uint64 [lo, hi]."""
    inv = np.zeros((342, 2), dtype=np.uint64)
    for q in range(342):
        p = 5**q
        v = (1 << (p.bit_length() - 1 + _POW5_INV_BITCOUNT)) // p + 1
        inv[q] = (v & _MASK64, v >> 64)
    fwd = np.zeros((326, 2), dtype=np.uint64)
    for i in range(326):
        p = 5**i
        shift = p.bit_length() - _POW5_BITCOUNT
        v = p >> shift if shift >= 0 else p << -shift
        fwd[i] = (v & _MASK64, v >> 64)
    return inv, fwd


POW5_INV_SPLIT, POW5_SPLIT = _tables()

# a row's widest text: 24 characters a double ('-2.2250738585072014e-308') and its separator
MAX_CHARS = 25

_U = np.uint64


def _pow5bits(e: int) -> int:
    return ((e * 1217359) >> 19) + 1


def _log10_pow2(e: int) -> int:
    return (e * 78913) >> 18


def _log10_pow5(e: int) -> int:
    return (e * 732923) >> 20


def _pow5_factor(value: np.uint64) -> int:
    count = 0
    while True:
        q = value // _U(5)
        r = value - _U(5) * q
        if r != _U(0):
            break
        value = q
        count += 1
    return count


def _shortest(bits: np.uint64) -> tuple[np.uint64, int]:
    """Ryu d2d: (digits, exponent) with digits * 10**exponent the shortest round-trip decimal of a
    finite nonzero double given by its IEEE bits (sign ignored)."""
    ieee_mantissa = bits & _U((1 << 52) - 1)
    ieee_exponent = int((bits >> _U(52)) & _U(0x7FF))
    if ieee_exponent == 0:
        e2 = 1 - 1023 - 52 - 2
        m2 = ieee_mantissa
    else:
        e2 = ieee_exponent - 1023 - 52 - 2
        m2 = (_U(1) << _U(52)) | ieee_mantissa
    even = (m2 & _U(1)) == _U(0)
    accept_bounds = even
    mv = _U(4) * m2
    mm_shift = _U(1) if (ieee_mantissa != _U(0) or ieee_exponent <= 1) else _U(0)
    vm_trailing = False
    vr_trailing = False
    if e2 >= 0:
        q = _log10_pow2(e2) - (1 if e2 > 3 else 0)
        e10 = q
        k = _POW5_INV_BITCOUNT + _pow5bits(q) - 1
        i = -e2 + q + k
        lo = POW5_INV_SPLIT[q, 0]
        hi = POW5_INV_SPLIT[q, 1]
        vr = _mul_shift64(_U(4) * m2, lo, hi, i)
        vp = _mul_shift64(_U(4) * m2 + _U(2), lo, hi, i)
        vm = _mul_shift64(_U(4) * m2 - _U(1) - mm_shift, lo, hi, i)
        if q <= 21:
            if mv % _U(5) == _U(0):
                vr_trailing = _pow5_factor(mv) >= q
            elif accept_bounds:
                vm_trailing = _pow5_factor(mv - _U(1) - mm_shift) >= q
            elif _pow5_factor(mv + _U(2)) >= q:
                vp -= _U(1)
    else:
        q = _log10_pow5(-e2) - (1 if -e2 > 1 else 0)
        e10 = q + e2
        i = -e2 - q
        k = _pow5bits(i) - _POW5_BITCOUNT
        j = q - k
        lo = POW5_SPLIT[i, 0]
        hi = POW5_SPLIT[i, 1]
        vr = _mul_shift64(_U(4) * m2, lo, hi, j)
        vp = _mul_shift64(_U(4) * m2 + _U(2), lo, hi, j)
        vm = _mul_shift64(_U(4) * m2 - _U(1) - mm_shift, lo, hi, j)
        if q <= 1:
            vr_trailing = True
            if accept_bounds:
                vm_trailing = mm_shift == _U(1)
            else:
                vp -= _U(1)
        elif q < 63:
            vr_trailing = (mv & ((_U(1) << _U(q)) - _U(1))) == _U(0)
    removed = 0
    last_removed = 0
    ten = _U(10)
    if vm_trailing or vr_trailing:
        while True:
            vp_div = vp // ten
            vm_div = vm // ten
            if vp_div <= vm_div:
                break
            vm_mod = int(vm - ten * vm_div)
            vr_div = vr // ten
            vr_mod = int(vr - ten * vr_div)
            vm_trailing = vm_trailing and vm_mod == 0
            vr_trailing = vr_trailing and last_removed == 0
            last_removed = vr_mod
            vr = vr_div
            vp = vp_div
            vm = vm_div
            removed += 1
        if vm_trailing:
            while True:
                vm_div = vm // ten
                vm_mod = int(vm - ten * vm_div)
                if vm_mod != 0:
                    break
                vp_div = vp // ten
                vr_div = vr // ten
                vr_mod = int(vr - ten * vr_div)
                vr_trailing = vr_trailing and last_removed == 0
                last_removed = vr_mod
                vr = vr_div
                vp = vp_div
                vm = vm_div
                removed += 1
        if vr_trailing and last_removed == 5 and vr % _U(2) == _U(0):
            last_removed = 4
        up = (vr == vm and (not accept_bounds or not vm_trailing)) or last_removed >= 5
        output = vr + (_U(1) if up else _U(0))
    else:
        # the common case (Ryu's specialisation): two digits at a time first
        round_up = False
        vp_div = vp // _U(100)
        vm_div = vm // _U(100)
        if vp_div > vm_div:
            vr_div = vr // _U(100)
            round_up = vr - _U(100) * vr_div >= _U(50)
            vr = vr_div
            vp = vp_div
            vm = vm_div
            removed += 2
        while True:
            vp_div = vp // ten
            vm_div = vm // ten
            if vp_div <= vm_div:
                break
            vr_div = vr // ten
            vr_mod = int(vr - ten * vr_div)
            round_up = vr_mod >= 5
            vr = vr_div
            vp = vp_div
            vm = vm_div
            removed += 1
        output = vr + (_U(1) if (vr == vm or round_up) else _U(0))
    return output, e10 + removed


#: "00" .. "99" as ASCII codes, two digits written per division (and the same as native uint16)
_DIGIT_PAIRS = np.frombuffer("".join(f"{i:02d}" for i in range(100)).encode(), dtype=np.uint8).copy()
_DIGIT_PAIRS16 = _DIGIT_PAIRS.view(np.uint16)
_POW10 = np.array([10**i for i in range(20)], dtype=np.uint64)
_SIGN = _U(1 << 63)
_ZEROS_AFTER_POINT = np.frombuffer(b"0.000000", dtype=np.uint64)[0]
_EXPONENT = _U(0x7FF << 52)

# The writers below address the output buffer by its raw address (`_put8`, `_put16`, `_put64`,
# `_get64`: compiled intrinsics of harness.raw_memory), never as an array (see there why). They
# run compiled only (without numba the recorder writes `repr`).


def _put_digits(end: int, value: np.uint64, count: int) -> np.uint64:
    """The `count` low decimal digits of value into the bytes just before address `end`; the
    value left above them. Eight digits at a time are split off, then written in pairs."""
    hundred = _U(100)
    while count >= 8:
        q = value // _U(100_000_000)
        _put_8_digits(end - 8, value - _U(100_000_000) * q)
        value = q
        end -= 8
        count -= 8
    while count >= 2:
        q = value // hundred
        _put16(end - 2, _DIGIT_PAIRS16[int(value - hundred * q)])
        end -= 2
        count -= 2
        value = q
    if count:
        q = value // _U(10)
        _put8(end - 1, 48 + int(value - _U(10) * q))
        value = q
    return value


def _put_zeros(address: int, count: int) -> None:
    for i in range(count):
        _put8(address + i, 48)


def _digit_count(value: np.uint64) -> int:
    """The number of decimal digits of 0 < value < 10**17 (from its bit length, one compare)."""
    t = ((64 - _leading_zeros(value)) * 1233) >> 12  # floor(bit length * log10(2)), or one less
    return t + (1 if value >= _POW10[t] else 0)


def _put_17_digits(at: int, value: np.uint64) -> None:
    """value < 10**17 as 17 digits with leading zeros at address at."""
    high = value // _U(100_000_000)
    _put_8_digits(at + 9, value - _U(100_000_000) * high)
    top = high // _U(100_000_000)
    _put_8_digits(at + 1, high - _U(100_000_000) * top)
    _put8(at, 48 + int(top))


def _put_8_digits(at: int, chunk: np.uint64) -> None:
    """chunk < 10**8 as 8 digits at address at: two halves of four, two pairs each (short
    dependency chains)."""
    hundred = _U(100)
    high = chunk // _U(10_000)
    low = chunk - _U(10_000) * high
    high_pair = high // hundred
    low_pair = low // hundred
    _put16(at + 6, _DIGIT_PAIRS16[int(low - hundred * low_pair)])
    _put16(at + 4, _DIGIT_PAIRS16[int(low_pair)])
    _put16(at + 2, _DIGIT_PAIRS16[int(high - hundred * high_pair)])
    _put16(at, _DIGIT_PAIRS16[int(high_pair)])


def _put_positional(at: int, output: np.uint64, n: int, decpt: int) -> int:
    """`0.000ddd` (-4 < decpt <= 0) or `dd.ddd` (0 < decpt < n) of the n digits of output at
    address at; the width. Fixed-size moves chosen by selects rather than branches: the digits are
    written as 17 at a scratch place 48 bytes ahead, then their last n moved into place; for
    dd.ddd the digits after the first decpt are moved one byte right and the point put between."""
    _put64(at, _ZEROS_AFTER_POINT)  # "0.000000"
    scratch = at + 48
    _put_17_digits(scratch, output)
    first = scratch + 17 - n
    fraction = decpt > 0
    digits_at = at if fraction else at + 2 - decpt
    _put64(digits_at, _get64(first))
    _put64(digits_at + 8, _get64(first + 8))
    _put8(digits_at + 16, int(_get8(first + 16)))
    # dd.ddd: the (at most 16) fraction digits one byte right, then the point (for 0.000ddd the
    # same bytes are stored back where they are, and the point over the point)
    move_from = at + decpt if fraction else at
    move_to = move_from + 1 if fraction else at
    low = _get64(move_from)
    high = _get64(move_from + 8)
    _put64(move_to, low)
    _put64(move_to + 8, high)
    _put8(at + decpt if fraction else at + 1, 46)
    return n + 1 if fraction else 2 - decpt + n


def _put_double(base: int, pos: int, bits: np.uint64) -> int:
    """Write repr of the double with IEEE bits `bits` at base + pos; the new position."""
    magnitude = bits & ~_SIGN
    if magnitude > _EXPONENT:  # nan (of any sign and payload)
        _put8(base + pos, 110)  # n
        _put8(base + pos + 1, 97)  # a
        _put8(base + pos + 2, 110)
        return pos + 3
    _put8(base + pos, 45)  # -, kept only if negative (no branch: signs of samples are random)
    pos += int(bits >> _U(63))
    if magnitude == _EXPONENT:
        _put8(base + pos, 105)  # i
        _put8(base + pos + 1, 110)  # n
        _put8(base + pos + 2, 102)  # f
        return pos + 3
    if magnitude == _U(0):
        _put8(base + pos, 48)
        _put8(base + pos + 1, 46)
        _put8(base + pos + 2, 48)
        return pos + 3
    output, exp = _shortest(magnitude)
    n = _digit_count(output)
    decpt = n + exp  # as in Python's float formatting: the digits are 0.d1d2... * 10**decpt
    at = base + pos
    if -4 < decpt < n:  # 0.000ddd or dd.ddd: the common layout, without branches
        return pos + _put_positional(at, output, n, decpt)
    if -4 < decpt <= 16:
        if decpt <= 0:  # 0.000ddd
            _put8(at, 48)
            _put8(at + 1, 46)
            _put_zeros(at + 2, -decpt)
            width = 2 - decpt + n
            _put_digits(at + width, output, n)
            return pos + width
        if decpt >= n:  # ddd000.0
            _put_digits(at + n, output, n)
            _put_zeros(at + n, decpt - n)
            _put8(at + decpt, 46)
            _put8(at + decpt + 1, 48)
            return pos + decpt + 2
        rest = _put_digits(at + n + 1, output, n - decpt)  # dd.ddd
        _put8(at + decpt, 46)
        _put_digits(at + decpt, rest, decpt)
        return pos + n + 1
    if n > 1:  # d.ddde+XX
        lead = _put_digits(at + n + 1, output, n - 1)
        _put8(at + 1, 46)
        _put8(at, 48 + int(lead))
        pos += n + 1
    else:
        _put8(at, 48 + int(output))
        pos += 1
    at = base + pos
    _put8(at, 101)  # e
    e = decpt - 1
    if e < 0:
        _put8(at + 1, 45)
        e = -e
    else:
        _put8(at + 1, 43)
    pos += 2
    if e >= 100:
        _put8(base + pos, 48 + e // 100)
        pos += 1
    _put16(base + pos, _DIGIT_PAIRS16[e % 100])
    return pos + 2


def _format_block(time_bits: np.ndarray, value_bits: np.ndarray, buf: np.ndarray) -> int:
    """The CSV rows of a block into buf; their length. A value equal to the one above it (a
    constant input or parameter) is a copy of the text above, not formatted again."""
    n, m = value_bits.shape
    base = _address(buf)
    above_bits = np.empty(m, dtype=np.uint64)
    above_at = np.empty(m, dtype=np.int64)
    above_len = np.empty(m, dtype=np.int64)
    pos = 0
    for r in range(n):
        pos = _put_double(base, pos, time_bits[r])
        for c in range(m):
            _put8(base + pos, 44)  # ,
            pos += 1
            bits = value_bits[r, c]
            if r and bits == above_bits[c]:
                src = base + above_at[c]
                dst = base + pos
                _put64(dst, _get64(src))  # 24 bytes (the widest text): no loop, no branch
                _put64(dst + 8, _get64(src + 8))
                _put64(dst + 16, _get64(src + 16))
                above_at[c] = pos
                pos += above_len[c]
            else:
                end = _put_double(base, pos, bits)
                above_bits[c] = bits
                above_at[c] = pos
                above_len[c] = end - pos
                pos = end
        _put8(base + pos, 10)  # \n
        pos += 1
    return pos


if AVAILABLE:
    from llvmlite import ir as _ir
    from numba import types as _types
    from numba.extending import intrinsic as _intrinsic

    from harness.raw_memory import address as _address
    from harness.raw_memory import get64 as _get64
    from harness.raw_memory import get_uint8 as _get8
    from harness.raw_memory import leading_zeros as _leading_zeros
    from harness.raw_memory import put8 as _put8
    from harness.raw_memory import put16 as _put16
    from harness.raw_memory import put64 as _put64

    @_intrinsic
    def _mul_shift64(typingctx, m, lo, hi, j):
        """((m * (hi * 2**64 + lo)) >> j) for 64 <= j < 192, in LLVM's 128-bit integers."""

        def codegen(context, builder, signature, args):
            m, lo, hi, j = args
            i128 = _ir.IntType(128)
            m128 = builder.zext(m, i128)
            low = builder.mul(m128, builder.zext(lo, i128))
            high = builder.mul(m128, builder.zext(hi, i128))
            total = builder.add(builder.lshr(low, _ir.Constant(i128, 64)), high)
            shift = builder.zext(builder.sub(j, _ir.Constant(j.type, 64)), i128)
            return builder.trunc(builder.lshr(total, shift), _ir.IntType(64))

        return _types.uint64(_types.uint64, _types.uint64, _types.uint64, _types.int64), codegen

    # the helpers inlined into the block loop
    _inline = numba.njit(cache=True, nogil=True, inline="always")
    _pow5bits = _inline(_pow5bits)
    _log10_pow2 = _inline(_log10_pow2)
    _log10_pow5 = _inline(_log10_pow5)
    _pow5_factor = _inline(_pow5_factor)
    _shortest = _inline(_shortest)
    _put_digits = _inline(_put_digits)
    _put_zeros = _inline(_put_zeros)
    _digit_count = _inline(_digit_count)
    _put_8_digits = _inline(_put_8_digits)
    _put_17_digits = _inline(_put_17_digits)
    _put_positional = _inline(_put_positional)
    _put_double = _inline(_put_double)
    _format_block = numba.njit(cache=True, nogil=True)(_format_block)

#: the bytes a block may need beyond its text: the 24-byte copy of a repeated value
_SLACK = 96


def format_into(times: np.ndarray, values: np.ndarray,
                buf: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """The CSV lines of a float64 block written into buf (a uint8 array, grown if too small):
    (the buffer, the length of the text)."""
    n, m = values.shape
    size = n * (m + 1) * MAX_CHARS + _SLACK
    if buf is None or len(buf) < size:
        buf = np.empty(size, dtype=np.uint8)
    times = np.ascontiguousarray(times, dtype=np.float64)
    values = np.ascontiguousarray(values, dtype=np.float64)
    return buf, _format_block(times.view(np.uint64), values.view(np.uint64), buf)


def format_block(times: np.ndarray, values: np.ndarray, buf: np.ndarray | None = None) -> bytes:
    """CSV lines of a float64 block: each row `repr(time),repr(v0),...` and a newline."""
    buf, end = format_into(times, values, buf)
    return buf[:end].tobytes()
