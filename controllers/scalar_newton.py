"""The one safeguarded scalar Newton method of stepsafe (shared by both controller stacks).

Both exact 1-D solvers, the CBF-CLF program (14) for a scalar input
(:mod:`controllers.cbf.scalar_program`) and the navigation program (30) for the heading change
(:mod:`controllers.navigation.exact`), minimize a strictly convex C^1 cost on an interval by
finding the root of its increasing derivative. This module holds that root finder once.
"""

from __future__ import annotations

from collections.abc import Callable

RTOL = 1e-15
"""Stop when a step moves x by at most ``RTOL (1 + |x|)``: a few ulps, i.e. machine precision."""
MAX_ITER = 60
"""Bisection alone shrinks any bracket below ``RTOL`` in fewer steps for brackets up to ~1e3."""


def increasing_root(
    derivative: Callable[[float], tuple[float, float]],
    lo: float,
    hi: float,
    x: float,
    *,
    rtol: float = RTOL,
    max_iter: int = MAX_ITER,
    stop_at_exact_root: bool = True,
) -> float:
    """Root of an increasing ``g`` in the bracket ``[lo, hi]`` (``g(lo) < 0 < g(hi)``), from ``x``.

    ``derivative(x)`` returns ``(g(x), g'(x))`` (``g' > 0``). Each Newton step that leaves the
    current bracket is replaced by bisection, and every evaluation shrinks the bracket by its
    sign, so the method converges from any start inside it.

    Args:
        derivative: ``x -> (g(x), g'(x))``.
        lo, hi: The bracket.
        x: Start, ``lo <= x <= hi``.
        rtol: Relative step size at which to stop.
        max_iter: Cap on evaluations; the last iterate is returned when it is reached.
        stop_at_exact_root: Return x at once when ``g(x) == 0``. With False (the navigation
            planner's historical behaviour, kept so that its shipped-scene traces stay
            byte-identical: they changed in the 16th digit otherwise) an exact root closes the
            bracket from below, the Newton step lands on its end and is replaced by bisection,
            and Newton returns to the root within ``rtol`` (e.g. 7e-16 instead of 0).
    """
    for _ in range(max_iter):
        g, dg = derivative(x)
        if g == 0.0 and stop_at_exact_root:
            return x
        if g > 0.0:
            hi = x
        else:
            lo = x
        step = x - g / dg
        x_new = step if lo < step < hi else 0.5 * (lo + hi)
        if abs(x_new - x) <= rtol * (1.0 + abs(x)):
            return x_new
        x = x_new
    return x
