"""The compiled text of a float is the text of Python's ``repr``, or declined outside its range."""

import math
import random

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rockslide.integrate.floattext import TEXT_MAX, TEXT_MIN, TEXT_WIDTH, write_repr


def _text(x: float) -> str | None:
    out = np.zeros(TEXT_WIDTH + 8, dtype=np.uint8)
    n = write_repr(x, out, 3)  # (written from an offset: nothing before it is touched)
    if n < 0:
        return None
    assert 3 < n <= 3 + TEXT_WIDTH and not out[:3].any()
    return out[3:n].tobytes().decode("ascii")


@settings(max_examples=3000, deadline=None)
@given(st.floats(min_value=TEXT_MIN, max_value=TEXT_MAX, exclude_max=True))
def test_a_float_in_range_is_written_as_repr_writes_it(x):
    assert _text(x) == repr(x)
    assert _text(-x) == repr(-x)


@settings(max_examples=2000, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True))
def test_any_float_is_written_as_repr_or_declined_outside_the_range(x):
    text = _text(x)
    if x == 0.0 or TEXT_MIN <= abs(x) < TEXT_MAX:
        assert text == repr(x)
    else:
        assert text is None


def test_ties_powers_and_their_neighbours():
    # 1 + 2^-17 is ...3125 exactly: at 17 digits a tie between ...312 and ...313, both
    # reading back as it (repr takes the even one); powers of two have a narrower lower
    # half-ulp; powers of ten and their neighbours test the search for the shortest digits
    cases = [1.0 + 2.0**-17, 0.001, 0.1, 0.3, 0.30000000000000004, 123456.0, 2.0**53 - 1.0, 9.999999999999999e2]
    cases += [2.0**k for k in range(-9, 53)] + [10.0**k for k in range(-3, 16)]
    cases += [np.nextafter(x, d) for x in list(cases) for d in (0.0, math.inf)]
    rng = random.Random(7)
    for p in range(1, 60):  # exact values with one digit more than 17 digits give: ties at the last
        cases += [rng.randint(1, 2**53 - 1) * 2.0**-p for _ in range(200)]
    checked = 0
    for x in map(float, cases):
        if TEXT_MIN <= x < TEXT_MAX:
            assert _text(x) == repr(x), repr(x)
            checked += 1
    assert checked > 8000
    assert _text(0.0) == "0.0" and _text(-0.0) == "-0.0"
    for x in (TEXT_MIN / 2, 5e-324, TEXT_MAX, 1e300, math.inf, -math.inf, math.nan):
        assert _text(x) is None
