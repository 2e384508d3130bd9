"""The shared safeguarded Newton root finder (controllers/scalar_newton.py)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.scalar_newton import RTOL, increasing_root


@settings(max_examples=200, deadline=None)
@given(
    a=st.floats(0.5, 50.0),  # g' = 3 x^2 + a > 0, as the method requires
    b=st.floats(-1e3, 1e3),
    start=st.floats(0.0, 1.0),
)
def test_root_of_a_cubic_matches_numpy(a, b, start):
    """g(x) = x^3 + a x - b is increasing with one real root; numpy's roots are independent."""
    lo, hi = -20.0, 20.0
    roots = np.roots([1.0, 0.0, a, -b])
    ref = float(roots[np.argmin(np.abs(roots.imag))].real)
    x = increasing_root(lambda x: (x**3 + a * x - b, 3 * x * x + a), lo, hi, lo + start * 40.0)
    assert x == pytest.approx(ref, abs=1e-9 * (1 + abs(ref)))


def test_bisection_takes_over_where_newton_alone_diverges():
    """Plain Newton on atan from x = 3 overshoots to ever larger |x|; the bracket keeps it."""
    x = increasing_root(
        lambda x: (math.atan(x - 0.25), 1.0 / (1.0 + (x - 0.25) ** 2)), -10, 10, 3.0
    )
    assert abs(x - 0.25) <= 4 * RTOL


def test_an_exact_root_is_returned_at_once_unless_told_otherwise():
    calls = []

    def g(x):
        calls.append(x)
        return 2.0 * x, 2.0

    assert increasing_root(g, -1.0, 3.0, 0.0) == 0.0 and len(calls) == 1
    # The navigation planner's historical path: bisection away, Newton back within rtol.
    x = increasing_root(g, -1.0, 3.0, 0.0, stop_at_exact_root=False)
    assert x != 0.0 and abs(x) <= 2 * RTOL
