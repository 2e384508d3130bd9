"""Exact global solver of the one-step navigation program (eq. 30) for scalar ``dphi``.

The D-CBF rows ``B_i(dphi) >= rhs_i`` are convex quadratics bounded *below*, so each forbids
the open interval between its roots and the feasible set is the box minus a finite union of
open intervals. The objective with the slack eliminated, ``J(x) = x^2 + p max(0, clf(x))^2``,
is convex on R, hence its minimum over that set is the box-clipped unconstrained minimizer if
it is feasible, and otherwise one of the two feasible points that bracket it: the ends of the
merged forbidden interval covering it. Everything over obstacles is numpy (sort + cumulative
max), O(K log K).
"""

from __future__ import annotations

import time

import numpy as np

from controllers.nav_problem import NavProblem, NavSolution, failed
from controllers.results import Status

_NUDGE = 1e-10  # candidates move this far [rad] (relative) out of the forbidden intervals


def clf_minimizer(problem: NavProblem) -> float:
    """Minimizer over the box of ``J(x) = x^2 + p max(0, (e0 + e1 x)^2 - bound)^2`` [rad].

    ``J'' >= 2`` everywhere, so with ``J'(0) != 0`` the root of ``J'`` lies between 0 and
    ``-J'(0) / 2``; safeguarded Newton on that bracket.
    """
    e0, e1, bound, _ = problem.clf
    p, m = problem.p, problem.dphi_max
    q0 = e0 * e0 - bound
    if q0 <= 0.0 or e0 * e1 == 0.0:
        return 0.0

    def grad(x: float) -> tuple[float, float]:
        u = e0 + e1 * x
        q = u * u - bound
        if q <= 0.0:
            return 2.0 * x, 2.0
        return 2.0 * x + 4.0 * p * q * u * e1, 2.0 + 4.0 * p * e1 * e1 * (3.0 * u * u - bound)

    g0 = 4.0 * p * q0 * e0 * e1
    far = min(abs(g0) / 2.0, m)
    lo, hi = (0.0, far) if g0 < 0.0 else (-far, 0.0)
    edge = hi if g0 < 0.0 else lo
    if (grad(edge)[0] <= 0.0) == (g0 < 0.0):  # J still falls at the box edge
        return edge
    x = 0.0
    for _ in range(60):
        g, h = grad(x)
        if g > 0.0:
            hi = x
        else:
            lo = x
        step = x - g / h
        x_new = step if lo < step < hi else 0.5 * (lo + hi)
        if abs(x_new - x) <= 1e-15 * (1.0 + abs(x)):
            return x_new
        x = x_new
    return x


def solve(problem: NavProblem) -> NavSolution:
    """Global minimizer of eq. 30 (exact for the given rows); ``infeasible`` when no ``dphi``
    in the box satisfies every D-CBF row."""
    t0 = time.perf_counter()
    a, b, delta, rhs = problem.barrier
    c = delta - rhs
    x = clf_minimizer(problem)
    if len(a) and float(((a * x + b) * x + c).min()) < 0.0:
        x = _closest_feasible(problem, x, c)
    if x is None:
        return failed(problem, Status.INFEASIBLE, time.perf_counter() - t0)
    margins = (a * x + b) * x + c
    d = max(float(problem.clf_value(x)), 0.0)
    return NavSolution(
        dphi=x,
        d=d,
        objective=x * x + problem.p * d * d,
        status=Status.OPTIMAL,
        active=margins <= 1e-9 * (1.0 + np.abs(rhs)),
        solve_time=time.perf_counter() - t0,
    )


def forbidden_intervals(
    a: np.ndarray, b: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Open intervals ``(lo, hi)`` where ``a x^2 + b x + c < 0`` (``a > 0``), sorted by ``lo``.

    Rows with no real roots forbid nothing and are dropped. Roots by the cancellation-free
    formula ``q = -(b + sign(b) sqrt(disc)) / 2``, roots ``q / a`` and ``c / q``.
    """
    disc = b * b - 4.0 * a * c
    keep = disc > 0.0
    a, b, c, disc = a[keep], b[keep], c[keep], disc[keep]
    q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
    r1 = q / a
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = np.where(q != 0.0, c / q, -r1)
    lo, hi = np.minimum(r1, r2), np.maximum(r1, r2)
    order = np.argsort(lo)
    lo, hi = lo[order], hi[order]
    return lo - _NUDGE * (1.0 + np.abs(lo)), hi + _NUDGE * (1.0 + np.abs(hi))


def _closest_feasible(problem: NavProblem, x: float, c: np.ndarray) -> float | None:
    """The better (by ``J``) of the two feasible points bracketing ``x``, or None."""
    m = problem.dphi_max
    lo, hi = forbidden_intervals(problem.barrier.alpha, problem.barrier.beta, c)
    reach = np.maximum.accumulate(hi)  # merged groups: a new one starts where lo >= reach so far
    n = int(np.searchsorted(lo, x, side="left"))
    if n == 0 or reach[n - 1] <= x:  # x only looked infeasible by rounding at a root
        return x
    starts = np.flatnonzero(np.concatenate(([True], lo[1:] >= reach[:-1])))
    g = int(np.searchsorted(starts, n - 1, side="right")) - 1
    left = float(lo[starts[g]])
    right = float(reach[starts[g + 1] - 1] if g + 1 < len(starts) else reach[-1])
    inside = [v for v in (left, right) if -m <= v <= m]
    if not inside:
        return None
    return min(inside, key=lambda v: float(problem.objective(v)))
