"""The footstep map's error bound from a fitted exponential tail (robot.step_map.tail_bound),
checked against distributions whose tail is known in closed form."""

import math

import numpy as np
import pytest

from controllers.errors import ParameterError
from robot.step_map import EXCEEDANCE, tail_bound


def test_exponential_errors_give_the_closed_form_level():
    # X ~ Exp(scale s): P(X > b) = exp(-b / s), so the level exceeded with probability p is
    # s ln(1 / p); the fit sees only samples.
    rng = np.random.default_rng(0)
    scale = 0.003
    errors = rng.exponential(scale, 400_000)
    for p in (1e-4, 1e-5, EXCEEDANCE):
        got = tail_bound(errors, exceedance=p)
        exact = scale * math.log(1 / p)
        assert got["bound"] == pytest.approx(max(exact, errors.max()), rel=0.03)
        assert got["scale"] == pytest.approx(scale, rel=0.05)
        assert got["rate"] == pytest.approx(0.01, rel=0.01)


def test_a_non_exponential_body_does_not_change_the_tail_level():
    # Half-normal errors (s.d. 3 mm) with 2 % from an exponential tail above 12 mm (scale 4 mm):
    # far out, P(X > b) = 0.02 exp(-(b - 12 mm) / 4 mm), and only the part above the 99th
    # percentile (14.8 mm, where the body is 4.9 s.d. out) enters the fit.
    rng = np.random.default_rng(1)
    n = 400_000
    errors = np.abs(rng.normal(0.0, 0.003, n))
    tail = rng.uniform(size=n) < 0.02
    errors[tail] = 0.012 + rng.exponential(0.004, tail.sum())
    for p in (1e-4, 1e-5):
        exact = 0.012 + 0.004 * math.log(0.02 / p)
        assert tail_bound(errors, exceedance=p)["level"] == pytest.approx(exact, rel=0.05)


def test_the_bound_is_never_below_the_largest_error():
    errors = np.linspace(0.0, 0.01, 2000)
    errors[7] = 0.05  # one outlier the exponential fit above the 99th percentile does not reach
    got = tail_bound(errors)
    assert got["bound"] == got["max"] == 0.05


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"errors": np.zeros(999)}, r"^tail_bound.errors = 999: must be >= 1000 errors$"),
        ({"exceedance": 0.0}, r"^tail_bound.exceedance = 0.0: must be in \(0, 1\)$"),
        ({"quantile": 1.0}, r"^tail_bound.quantile = 1.0: must be in \[0.5, 1\)$"),
    ],
)
def test_inputs_are_validated_with_exact_messages(kwargs, message):
    args = {"errors": np.ones(1000), **kwargs}
    with pytest.raises(ParameterError, match=message):
        tail_bound(args.pop("errors"), **args)
