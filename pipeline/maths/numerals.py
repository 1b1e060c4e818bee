"""Numbers as C's and Python's ``%.6g`` write them, byte for byte, in a compiled loop.

The tree and points styles give POV-Ray every point of a frame as text (``sphere{<x,y,0>,
PointRadius}``, 30,000 a frame), written in the film's process while POV-Ray renders the
frames before: Python's ``%`` formatting took 14 ms a frame of it.  This writes the same text
(built ahead of time by ``pipeline.maths.native``):

- six significant digits, correctly rounded from the double's exact value, half-way cases to
  the even digit: the scaled value ``a * 10^k`` (``10^k`` exact for ``k <= 22``) carries one
  rounding, under 1.2e-10 at six digits, so only a fraction that close to one half needs more,
  and it is decided exactly from the double's bits (a float32 point's halves are dyadic:
  ``0.001953125`` is ``0.00195312``);
- the exponent of the rounded value chooses the notation: ``-4 <= X < 6`` fixed, otherwise
  ``d.ddddde+XX``; trailing zeros and a bare point dropped; ``-0`` for negative zero.

Where it cannot be sure (a near-tie that is not exact, a magnitude outside 1e-17 .. 1e28, a NaN
or an infinity) it says so (-1), and the caller formats with Python.  The tests compare it with
Python's ``%`` on millions of values, float32 ranges swept bit by bit among them.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["SIGNATURE", "POWERS"]

# rows, prefix, separator, suffix, powers of ten, out -> bytes written (or -1)
SIGNATURE = "int64(float64[:, ::1], uint8[::1], uint8, uint8[::1], float64[::1], uint8[::1])"
# 10^0 .. 10^22, each exact as a double.
POWERS = np.array([10.0 ** k for k in range(23)])
# The most bytes a number takes ("-1.23457e+100"), for the caller's buffer.
NUMBER_BYTES = 14
_TEN = (1, 10, 100, 1000, 10000, 100000, 1000000)


def _rows_loop(rows, prefix, separator, suffix, powers, out):
    """Each row as ``prefix``, its numbers joined by ``separator``, ``suffix``, into ``out``
    (room for them all); the bytes written, or -1 if a number could not be written for sure."""
    count, width = rows.shape
    pos = 0
    for r in range(count):
        for i in range(prefix.shape[0]):
            out[pos] = prefix[i]
            pos += 1
        for c in range(width):
            if c > 0:
                out[pos] = separator
                pos += 1
            pos = _put_g6(rows[r, c], out, pos, powers)
            if pos < 0:
                return -1
        for i in range(suffix.shape[0]):
            out[pos] = suffix[i]
            pos += 1
    return pos


def _put_g6(x, out, pos, powers):
    """Write ``'%.6g' % x`` at ``out[pos:]``; the position after it, or -1 where this cannot be
    sure of the digits (see the module)."""
    if x != x or x - x != 0.0:      # NaN or an infinity
        return -1
    if x == 0.0:
        if math.copysign(1.0, x) < 0.0:
            out[pos] = 45
            pos += 1
        out[pos] = 48
        return pos + 1
    a = x
    if x < 0.0:
        out[pos] = 45
        pos += 1
        a = -x
    e = int(math.floor(math.log10(a)))
    for attempt in range(3):
        k = 5 - e
        if k >= 0:
            if k > 22:
                return -1
            s = a * powers[k]
        else:
            if -k > 22:
                return -1
            s = a / powers[-k]
        if s < 100000.0:
            e -= 1
        elif s >= 1000000.0:
            e += 1
        else:
            break
    else:
        return -1
    if s < 100000.0 or s >= 1000000.0:
        return -1
    whole = math.floor(s)
    fraction = s - whole
    d = int(whole)
    # s carries one rounding (relative 2^-53: under 1.2e-10 here), so a fraction this close to
    # one half is decided in exact arithmetic: a * 10^k is m 5^k 2^(q + k) for a = m 2^q, and
    # lies exactly half-way between two integers when q + k + 1 <= 0 and m has exactly
    # -(q + k + 1) factors 2 (5^k is odd).  Then it rounds to the even one, as C and Python
    # do; any other value this close is left to Python's own formatting.
    if abs(fraction - 0.5) <= 2e-10:
        if k < 0:
            return -1
        mantissa, exponent = math.frexp(a)
        m = int(mantissa * 9007199254740992.0)      # 2^53: exact
        t = exponent - 53 + k + 1
        if t > 0:
            return -1
        twos = 0
        while m % 2 == 0 and twos <= -t:
            m //= 2
            twos += 1
        if twos != -t:
            return -1
        # Exactly whole + 1/2 (whole is the float's floor, the exact one too: the tie is
        # exact and s is within 1.2e-10 of it).
        if d % 2 == 1:
            d += 1
    elif fraction > 0.5:
        d += 1
    if d == 1000000:
        d = 100000
        e += 1
    # The significant digits without trailing zeros: d has `count` of them.
    count = 6
    while count > 1 and d % 10 == 0:
        d //= 10
        count -= 1
    if -4 <= e < 6:
        if e >= count - 1:
            # An integer: its digits, then e + 1 - count zeros.
            pos = _put_digits(d, count, out, pos)
            for i in range(e + 1 - count):
                out[pos] = 48
                pos += 1
        elif e >= 0:
            # e + 1 digits, the point, the rest.
            high = d // _TEN[count - e - 1]
            pos = _put_digits(high, e + 1, out, pos)
            out[pos] = 46
            pos = _put_digits(d - high * _TEN[count - e - 1], count - e - 1, out, pos + 1)
        else:
            out[pos] = 48
            out[pos + 1] = 46
            pos += 2
            for i in range(-e - 1):
                out[pos] = 48
                pos += 1
            pos = _put_digits(d, count, out, pos)
    else:
        if count > 1:
            high = d // _TEN[count - 1]
            out[pos] = 48 + high
            out[pos + 1] = 46
            pos = _put_digits(d - high * _TEN[count - 1], count - 1, out, pos + 2)
        else:
            out[pos] = 48 + d
            pos += 1
        out[pos] = 101
        if e < 0:
            out[pos + 1] = 45
            e = -e
        else:
            out[pos + 1] = 43
        pos += 2
        if e >= 100:
            pos = _put_digits(e, 3, out, pos)
        else:
            pos = _put_digits(e, 2, out, pos)
    return pos


def _put_digits(value, count, out, pos):
    """``value``'s last ``count`` decimal digits, leading zeros included."""
    for i in range(count - 1, -1, -1):
        out[pos + i] = 48 + value % 10
        value //= 10
    return pos + count
