"""The text ``repr`` gives a float, compiled: the shortest decimal that reads back as it.

A sweep writes the time of every event into its row's events text, and
Python's ``repr`` of a float (David Gay's shortest round-trip digits) was
most of that work, about half a microsecond a time.  The same digits are
found here by an exact interval test (as in Steele and White's method):

- the decimals that read back as ``x`` are those within half an ulp of it,
  the ends included where ``x``'s significand is even (reading rounds a tie
  to even); below a power of two the lower half-ulp is half as wide;
- the shortest text is ``d 10^-k`` with the smallest ``k`` at which the
  interval scaled by ``10^k`` holds an integer ``d`` (one more digit, one
  more ``k``: if ``k`` holds one, so does ``k + 1``), and of those integers
  the one nearest ``x 10^k``, a tie to the even one.

With ``x = num 2^-s`` exactly, the scaled ends ``num 10^k 2^-s`` are whole
numbers and remainders of 128-bit products (two 64-bit words), exact for
``|k| <= 19``: every ``x`` from ``TEXT_MIN`` (1e-3) up to ``2^53``, 17
digits at most.  Outside it :func:`write_repr` declines (returns -1) and the
caller writes ``repr``'s own text.  In that range ``repr`` writes fixed
notation (``0.001``, ``0.30000000000000004``, ``123456.0``), and so does
:func:`write_repr`.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit

#: the smallest magnitude written here (below it :func:`write_repr` declines): 17 digits need k <= 19
TEXT_MIN = 1e-3
#: the largest magnitude written here (exclusive): below it an ulp is at most 1, so that x = num 2^-s with s >= 1
TEXT_MAX = 2.0**53
#: the longest text written: a sign, "0.00" and 17 digits
TEXT_WIDTH = 22

_U0 = np.uint64(0)
_U1 = np.uint64(1)
_U10 = np.uint64(10)
_U32 = np.uint64(32)
_M32 = np.uint64(0xFFFFFFFF)
_POW10 = np.array([10**i for i in range(20)], dtype=np.uint64)
_TWO53 = 9007199254740992.0
_HIDDEN = np.uint64(2**52)
_ZERO, _DOT, _MINUS = (ord(c) for c in "0.-")


@njit(cache=True, _nrt=False, python=False)
def _mul128(a, b):
    """The 128-bit product of two 64-bit words, as ``(high, low)``."""
    a0, a1 = a & _M32, a >> _U32
    b0, b1 = b & _M32, b >> _U32
    p00 = a0 * b0
    mid = a1 * b0 + (p00 >> _U32)
    mid2 = a0 * b1 + (mid & _M32)
    return a1 * b1 + (mid >> _U32) + (mid2 >> _U32), (mid2 << _U32) | (p00 & _M32)


@njit(cache=True, _nrt=False, python=False)
def _scaled(a, k, s):
    """``floor(a 10^k / 2^s)`` and whether it is exact, for ``|k| <= 19``, ``1 <= s <= 127``
    (the quotient fits in 64 bits where the callers use it)."""
    if k >= 0:
        hi, lo = _mul128(a, _POW10[k])
        exact = True
    else:
        p = _POW10[-k]
        lo = a // p
        hi = _U0
        exact = lo * p == a
    if s >= 64:
        sh = np.uint64(s - 64)
        q = hi >> sh
        return q, exact and lo == _U0 and (hi & ((_U1 << sh) - _U1)) == _U0
    sh = np.uint64(s)
    q = (lo >> sh) | (hi << np.uint64(64 - s))
    return q, exact and (lo & ((_U1 << sh) - _U1)) == _U0


@njit(cache=True, _nrt=False, python=False)
def _bounds(lower, upper, k, s, inclusive):
    """The least and greatest integers in the interval ``(lower, upper) 10^k / 2^s``
    (ends included if ``inclusive``)."""
    fl, fl_exact = _scaled(lower, k, s)
    fu, fu_exact = _scaled(upper, k, s)
    if inclusive:
        return (fl if fl_exact else fl + _U1), fu
    return fl + _U1, (fu - _U1 if fu_exact else fu)


@njit("i8(f8, u1[::1], i8)", cache=True, _nrt=False)
def write_repr(x, out, pos):
    """Write ``repr(x)`` into ``out`` from ``pos`` (at least :data:`TEXT_WIDTH` bytes free);
    returns the position after it, or -1 for an ``x`` outside ``[TEXT_MIN, TEXT_MAX)`` in
    magnitude that is not zero (nothing is written then)."""
    if x == 0.0:
        if math.copysign(1.0, x) < 0.0:
            out[pos] = _MINUS
            pos += 1
        out[pos] = _ZERO
        out[pos + 1] = _DOT
        out[pos + 2] = _ZERO
        return pos + 3
    a = abs(x)
    if not (TEXT_MIN <= a < TEXT_MAX):
        return -1  # (and NaN)
    mant, ex = math.frexp(a)
    m = np.uint64(mant * _TWO53)  # x = m 2^(ex - 53), m in [2^52, 2^53)
    if m == _HIDDEN:
        # a power of two: the double below it is half an ulp away, the interval's lower end a quarter
        num, lower, upper, s = m << np.uint64(2), (m << np.uint64(2)) - _U1, (m << np.uint64(2)) + np.uint64(2), 55 - ex
    else:
        num, lower, upper, s = m << _U1, (m << _U1) - _U1, (m << _U1) + _U1, 54 - ex
    inclusive = (m & _U1) == _U0
    # the smallest k whose scaled interval holds an integer, searched from 16 digits
    k = 15 - int(math.floor(math.log10(a)))
    if k > 19:
        return -1
    lo, hi = _bounds(lower, upper, k, s, inclusive)
    if lo <= hi:
        while k > -19:
            lo1, hi1 = _bounds(lower, upper, k - 1, s, inclusive)
            if lo1 > hi1:
                break
            k, lo, hi = k - 1, lo1, hi1
    else:
        while lo > hi:
            k += 1
            if k > 19:
                return -1
            lo, hi = _bounds(lower, upper, k, s, inclusive)
    # the integer nearest x 10^k, a tie to the even one, inside the interval
    d, _ = _scaled(num, k, s)
    twice, twice_exact = _scaled(num << _U1, k, s)
    if twice - (d << _U1) == _U1 and (not twice_exact or (d & _U1) == _U1):
        d += _U1
    d = min(max(d, lo), hi)
    n = 1
    while n < 20 and d >= _POW10[n]:
        n += 1
    # x = 0.DIGITS 10^decpt, with -2 <= decpt <= 16 in the range written here, where repr
    # writes fixed notation (it turns to an exponent below -3 and above 16)
    decpt = n - k
    if x < 0.0:
        out[pos] = _MINUS
        pos += 1
    if decpt <= 0:
        out[pos] = _ZERO
        out[pos + 1] = _DOT
        pos += 2
        for _ in range(-decpt):
            out[pos] = _ZERO
            pos += 1
        return _digits(d, n, out, pos, 0)
    if decpt >= n:
        pos = _digits(d, n, out, pos, 0)
        for _ in range(decpt - n):
            out[pos] = _ZERO
            pos += 1
        out[pos] = _DOT
        out[pos + 1] = _ZERO
        return pos + 2
    return _digits(d, n, out, pos, decpt)


@njit(cache=True, _nrt=False, python=False)
def _digits(d, n, out, pos, point):
    """The ``n`` digits of ``d`` from ``pos``, a point after the first ``point`` of them
    (none for 0 or ``n``); returns the position after them."""
    with_point = 0 < point < n
    end = pos + n + (1 if with_point else 0)
    i = end - 1
    for j in range(n - 1, -1, -1):  # (j: the digit's place from the left, written from the right)
        out[i] = _ZERO + np.int64(d % _U10)
        d //= _U10
        i -= 1
        if with_point and j == point:
            out[i] = _DOT
            i -= 1
    return end
