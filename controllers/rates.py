"""The D-CBF decay rate ``gamma`` that both stacks take, validated in one place.

An exponential D-CBF (Proposition 4) asks ``B_{k+1} >= (1 - gamma) B_k``: with ``0 < gamma <= 1``
the bound ``B_k >= (1 - gamma)^k B_0`` keeps ``B_k >= 0`` whenever ``B_0 >= 0``. The reciprocal
D-CBF (eq. 13) only needs ``gamma > 0``; stepsafe keeps one range for every barrier.
"""

from __future__ import annotations

from controllers.errors import ParameterError
from controllers.ranges import Range

GAMMA = Range(gt=0.0, le=1.0)
"""The range of ``gamma`` [-] (the planner's config and the scene format read it too)."""


def check_gamma(gamma: float, name: str = "gamma") -> None:
    """Raise :class:`~controllers.errors.ParameterError` ``"{name} = {gamma}: must be in (0, 1]"``
    unless ``0 < gamma <= 1`` (NaN and infinities fail too)."""
    try:
        ok = GAMMA.contains(float(gamma))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ParameterError(f"{name} = {gamma!r}: {GAMMA.describe()}")
