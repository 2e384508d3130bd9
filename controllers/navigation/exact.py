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

import math
import time

import numpy as np

from controllers.navigation.problem import BarrierRows, NavProblem, NavSolution, failed
from controllers.results import Status
from controllers.scalar_newton import increasing_root

_NUDGE = 1e-10  # candidates move this far [rad] out of the forbidden intervals


def clf_minimizer(problem: NavProblem) -> float:
    """Minimizer over the box of ``J(x) = x^2 + p max(0, (e0 + e1 x)^2 - bound)^2`` [rad].

    ``J'' >= 2`` everywhere, so with ``J'(0) != 0`` the root of ``J'`` lies between 0 and
    ``-J'(0) / 2``; safeguarded Newton on that bracket (:func:`increasing_root`).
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
    return increasing_root(grad, lo, hi, 0.0, stop_at_exact_root=False)  # traces bit for bit


def solve(problem: NavProblem) -> NavSolution:
    """Global minimizer of eq. 30 (exact for the given rows); ``infeasible`` when no ``dphi``
    in the box satisfies every D-CBF row."""
    t0 = time.perf_counter()
    if not isinstance(problem.barrier, BarrierRows):
        return _solve_intervals(problem, t0)
    a, b, delta, rhs = problem.barrier
    c = delta - rhs
    x = clf_minimizer(problem)
    if len(a):
        margins = (a * x + b) * x + c
        if margins.min() < 0.0:
            x = _closest_feasible(problem, x, c)
            if x is None:
                return failed(problem, Status.INFEASIBLE, time.perf_counter() - t0)
            margins = (a * x + b) * x + c
        active = margins <= 1e-9 * (1.0 + np.abs(rhs))
    else:
        active = np.zeros(0, bool)
    return _optimal(problem, x, active, t0)


def _optimal(problem: NavProblem, x: float, active: np.ndarray, t0: float) -> NavSolution:
    """The optimal answer at ``x`` [rad] with its (K,) ``active`` rows, timed from ``t0``."""
    j, d = _objective(problem, x)
    return NavSolution(
        dphi=x,
        d=d,
        objective=j,
        status=Status.OPTIMAL,
        active=active,
        solve_time=time.perf_counter() - t0,
    )


def _objective(problem: NavProblem, x: float) -> tuple[float, float]:
    """``(J(x), d(x))`` in plain floats (the numpy form costs more than the solve)."""
    e0, e1, bound, _ = problem.clf
    u = e0 + e1 * x
    d = u * u - bound
    d = d if d > 0.0 else 0.0
    return x * x + problem.p * d * d, d


def forbidden_intervals(
    a: np.ndarray, b: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Open intervals ``(lo, hi)`` where ``a x^2 + b x + c < 0`` (``a > 0``), sorted by ``lo``.

    Rows with no real roots forbid nothing and are dropped. Roots by the cancellation-free
    formula ``q = -(b + sign(b) sqrt(disc)) / 2``, roots ``q / a`` and ``c / q`` (``q != 0``
    since ``disc > 0``). Both ends move out by ``_NUDGE`` so that they are feasible.
    """
    disc = b * b - 4.0 * a * c
    keep = disc > 0.0
    if not keep.all():
        a, b, c, disc = a[keep], b[keep], c[keep], disc[keep]
    q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
    r1, r2 = q / a, c / q
    lo = np.minimum(r1, r2)
    order = np.argsort(lo)
    return lo[order] - _NUDGE, np.maximum(r1, r2)[order] + _NUDGE


def _solve_intervals(problem: NavProblem, t0: float) -> NavSolution:
    """:func:`solve` for rows that give their forbidden intervals themselves (the distance
    barrier, :class:`controllers.navigation.distance_barrier.DistanceRows`): each row's left
    side is convex in ``dphi``, so it forbids one open interval, and the same enumeration
    applies."""
    rows = problem.barrier
    x = clf_minimizer(problem)
    if len(rows.rhs):
        lo, hi = rows.forbidden()
        x = _bracketing(problem, x, lo, hi)
        if x is None:
            return failed(problem, Status.INFEASIBLE, time.perf_counter() - t0)
        margins = rows.margins(x)
        active = margins <= 1e-9 * (1.0 + np.abs(rows.rhs))
    else:
        active = np.zeros(0, bool)
    return _optimal(problem, x, active, t0)


def _closest_feasible(problem: NavProblem, x: float, c: np.ndarray) -> float | None:
    """The better (by ``J``) of the two feasible points bracketing ``x``, or None."""
    lo, hi = forbidden_intervals(problem.barrier.alpha, problem.barrier.beta, c)
    return _bracketing(problem, x, lo, hi)


def _bracketing(problem: NavProblem, x: float, lo: np.ndarray, hi: np.ndarray) -> float | None:
    """The better (by ``J``) of the two feasible points bracketing ``x`` given the forbidden
    intervals ``(lo, hi)`` sorted by ``lo`` (``x`` itself if it is in none), or None.

    The merged forbidden interval covering ``x`` runs from the start of its group of
    overlapping intervals to the running maximum of their ends at the group's last member.
    """
    m = problem.dphi_max
    if not len(lo):
        return x
    reach = np.maximum.accumulate(hi)
    n = int(np.searchsorted(lo, x, side="left"))  # lo[:n] < x
    if n == 0 or reach[n - 1] <= x:  # x only looked infeasible by rounding at a root
        return x
    gaps = lo[1:] >= reach[:-1]  # gaps[j - 1]: interval j starts a new group
    after = gaps[n - 1 :]
    end = n - 1 + int(after.argmax()) if after.any() else len(lo) - 1
    before = gaps[: n - 1][::-1]
    start = n - 1 - int(before.argmax()) if before.any() else 0
    best, best_j = None, math.inf
    for v in (float(lo[start]), float(reach[end])):
        if -m <= v <= m:
            j = _objective(problem, v)[0]
            if j < best_j:
                best, best_j = v, j
    return best
