"""Eq. 30 solved globally on the footstep map (the paper mode with ``barrier="distance"``).

The program of one step is 1-D in the heading change ``x`` [rad] once the CLF slack is
eliminated (``d = max(0, clf(x))``)::

    minimize   J(x) = x^2 + p max(0, V_{k+1}(x) - (1 - c3) V_k)^2
    subject to sd_i(q(x)) - radius_i >= (1 - gamma) h_i(p_k)   for every obstacle i
               |x| <= dphi_max

with ``V_{k+1}`` and the barrier points ``q`` taken on :meth:`FootstepMap.next` itself, not on
eq. 26's tangent line. The rows' forbidden intervals come exactly from
:class:`controllers.navigation.arc_rows.ArcRows`; ``J`` is smooth (C^1) and, on the box, convex
to within the map's curvature (``V_{k+1}`` is a square of a nearly affine error plus a heading
term), so its minimizer over the feasible set is its minimizer over the box when that is
feasible, else the better of the two feasible ends bracketing it (the same enumeration as
:mod:`controllers.navigation.exact`). ``tests/test_map_program.py`` checks the whole against a
200,001-point brute force on the map.

``V_{k+1}(x)``: the path error ``e`` at the next centre point and, with a heading weight
``w > 0``, ``w psi^2`` at the next heading (:class:`controllers.navigation.clf.PathClf`). With
``w = 0`` (the paper's ``V = e^2``) the point is :meth:`FootstepMap.centre` of the next
footstep; with ``w > 0`` it is the walking-line point: the next centre point at ``x = 0`` plus
the forward advance turned to the new heading, the half-width lever arm held (its tangent at 0
is ``clf.walking_line_slope``: the lever arm the linear row leaves out, docs/fidelity.md eq. 28,
is left out here too; the advance along the new heading is exact). The heading error ``psi``
is measured to the line-of-sight heading with the path's direction taken where the next centre
point lands at ``x = 0``, as the linearized row does, and the error's part ``atan(e / ell)``
exact: a drawn path's direction is piecewise constant, and taken at each candidate's own
closest point it makes ``V_{k+1}`` jump where that point changes segment; at a corner the jump
made walking straight on look best (7 of the 12 random drawn paths of
``tests/test_planner_robustness.py`` were left by more than 0.2 m RMS).
"""

from __future__ import annotations

import math
import time

import numpy as np

from controllers.navigation.arc_rows import ArcRows, feasible_intervals
from controllers.navigation.clf import PathClf
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.paths import PathTracker
from controllers.navigation.problem import NavSolution
from controllers.results import Status

_GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))
_XTOL = 1e-9  # [rad] Brent's tolerance on an interior minimizer (J is flat there: J'' x^2)
_BRENT_ITERS = 100
_VERIFY_TOL = 1e-9  # accepted violation of a row at the answer (relative), as the planner's
_SAMPLES = 49  # headings the objective is sampled on before Brent refines its minima


class MapObjective:
    """``J(x)`` of eq. 30 on the footstep map at stance ``step`` (slack eliminated).

    Args:
        clf: the CLF (``c3``, heading weight, lookahead).
        fmap: the footstep map.
        step: the stance footstep.
        tracker: the path tracker, already updated to this stance.
        v_now: ``V_k`` [m^2].
        p: the slack weight [-].
    """

    def __init__(
        self,
        clf: PathClf,
        fmap: FootstepMap,
        step: Footstep,
        tracker: PathTracker,
        v_now: float,
        p: float,
    ) -> None:
        self.clf, self.fmap, self.step, self.tracker, self.p = clf, fmap, step, tracker, p
        self.bound = (1.0 - clf.c3) * v_now
        ref = fmap.next(step, 0.0)
        self._ref = fmap.centre(ref)  # the next centre point at x = 0
        self._phi0 = ref.heading
        self._c0, self._s0, self._side = math.cos(ref.heading), math.sin(ref.heading), ref.side
        self._forward = float(fmap.offset(step.side, False)[0])
        self._half = 0.5 * fmap.offset(ref.side, True)  # the centre offset in its frame
        self._path_heading = tracker.locate(self._ref).heading  # held over x (see above)
        self._cache: dict[float, float] = {}

    def clf_value(self, x: float) -> float:
        """``V_{k+1}(x) - (1 - c3) V_k`` [m^2] on the map; the slack must be at least this."""
        got = self._cache.get(x)
        if got is None:
            if self.clf.heading_weight == 0.0:
                nxt = self.fmap.next(self.step, x)
                point = self.fmap.centre(nxt)
            else:  # the walking-line point (:meth:`_walking_line`), in plain floats
                step, fmap = self.step, self.fmap
                phi = step.heading + fmap.heading_gain * x + fmap.heading_bias  # as values()
                c, s = math.cos(phi) - self._c0, math.sin(phi) - self._s0
                point = np.array(
                    (self._ref[0] + self._forward * c, self._ref[1] + self._forward * s)
                )
                nxt = Footstep(float(point[0]), float(point[1]), phi, self._side)
            here = self.tracker.locate(point)._replace(heading=self._path_heading)
            got = self._cache[x] = self.clf.value(nxt, self.fmap, here) - self.bound
        return got

    def values(self, x: np.ndarray) -> np.ndarray:
        """(n,) ``J`` at (n,) heading changes [rad] (the same map, vectorized)."""
        fmap, step = self.fmap, self.step
        x = np.asarray(x, dtype=float)
        phi = step.heading + fmap.heading_gain * x + fmap.heading_bias
        if self.clf.heading_weight == 0.0:
            c, s = np.cos(phi), np.sin(phi)
            fwd, lat = fmap.offset(step.side, False)
            _, half = self._half
            lat = lat + half  # eq. 25's next foot, then the centre point beside it
            points = np.column_stack((step.x + c * fwd - s * lat, step.y + s * fwd + c * lat))
        else:
            points = self._walking_line(x)
        error, _ = self.tracker.locate_many(points)
        d = np.maximum(self.clf.values(phi, error, self._path_heading) - self.bound, 0.0)
        return x * x + self.p * d * d

    def _walking_line(self, x: np.ndarray) -> np.ndarray:
        """(n, 2) walking-line points [m]: the next centre point at ``x = 0`` plus the
        forward advance turned to the new heading (the lateral lever arm held)."""
        fmap = self.fmap
        phi = self.step.heading + fmap.heading_gain * x + fmap.heading_bias
        turned = np.column_stack((np.cos(phi) - self._c0, np.sin(phi) - self._s0))
        return self._ref + self._forward * turned

    def slack(self, x: float) -> float:
        """The optimal slack ``d(x) = max(0, clf(x))`` [m^2]."""
        return max(self.clf_value(x), 0.0)

    def __call__(self, x: float) -> float:
        d = self.slack(x)
        return x * x + self.p * d * d


def brent(
    f,
    lo: float,
    hi: float,
    x: float,
    tol: float = _XTOL,
    *,
    known: tuple[float, float, float] | None = None,
) -> float:
    """Brent's minimization of a unimodal ``f`` on ``[lo, hi]`` from ``x`` (parabolic steps
    through the three best points, golden section when they fail); the best point seen is
    returned, the ends included. ``known = (f(x), f(lo), f(hi))`` (a sampled bracket) lets
    the first step be parabolic through the three samples."""
    a, b = lo, hi
    if known is None:
        w = v = x
        fx = fw = fv = f(x)
        d = e = 0.0
        flo = fhi = math.nan
    else:
        fx, flo, fhi = known
        (w, fw), (v, fv) = sorted(((lo, flo), (hi, fhi)), key=lambda p: p[1])
        d = e = hi - lo  # as if the last steps were the bracket's: parabolic steps allowed
    for _ in range(_BRENT_ITERS):
        m = 0.5 * (a + b)
        tol1 = tol
        tol2 = 2.0 * tol1
        if abs(x - m) <= tol2 - 0.5 * (b - a):
            break
        use_golden = True
        if abs(e) > tol1:
            r = (x - w) * (fx - fv)
            q = (x - v) * (fx - fw)
            pp = (x - v) * q - (x - w) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                pp = -pp
            q = abs(q)
            if abs(pp) < abs(0.5 * q * e) and q * (a - x) < pp < q * (b - x):
                e, d = d, pp / q
                u = x + d
                if u - a < tol2 or b - u < tol2:
                    d = tol1 if m >= x else -tol1
                use_golden = False
        if use_golden:
            e = (a - x) if x >= m else (b - x)
            d = _GOLDEN * e
        u = x + (d if abs(d) >= tol1 else (tol1 if d > 0 else -tol1))
        fu = f(u)
        if fu <= fx:
            if u >= x:
                a = x
            else:
                b = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v in (x, w):
                v, fv = u, fu
    for end, f_end in ((lo, flo), (hi, fhi)) if known else ((lo, f(lo)), (hi, f(hi))):
        if f_end < fx:  # a minimum at an end is approached to tol only: take the end
            x, fx = end, f_end
    return x


def solve_on_map(
    objective: MapObjective, rows: ArcRows, dphi_max: float
) -> tuple[NavSolution, list[tuple[float, float]]]:
    """The global minimizer of eq. 30 on the map, and the feasible intervals [rad].

    ``infeasible`` when no heading of the box satisfies every row on the map (the answer is
    checked on the rows before it is returned). The objective
    is sampled on ``_SAMPLES`` headings plus every feasible interval's ends; each sampled
    local minimum inside a feasible interval is refined by Brent's method between its
    neighbours, and the least of those and of the ends wins.
    """
    t0 = time.perf_counter()
    if len(rows):
        lo, hi = rows.forbidden(dphi_max)
    else:
        lo = hi = np.zeros(0)
    feasible = feasible_intervals(lo, hi, dphi_max)
    if not feasible:
        return failed_n(len(rows), Status.INFEASIBLE, time.perf_counter() - t0), feasible
    x = _least(objective, feasible, dphi_max)
    if len(rows):
        margins = rows.margins(x)
        scale = 1.0 + np.abs(rows.rhs)
        if margins.min() < -_VERIFY_TOL * scale.max():  # checked on the map (never seen)
            return failed_n(len(rows), Status.INFEASIBLE, time.perf_counter() - t0), []
        active = margins <= 1e-9 * scale
    else:
        active = np.zeros(0, bool)
    sol = NavSolution(
        dphi=float(x),
        d=objective.slack(x),
        objective=objective(x),
        status=Status.OPTIMAL,
        active=active,
        solve_time=time.perf_counter() - t0,
    )
    return sol, feasible


def _least(objective: MapObjective, feasible: list[tuple[float, float]], dphi_max: float) -> float:
    """The heading of least ``J`` over the union of the closed ``feasible`` intervals [rad]."""
    # the CLF row holds at 0 and 0 is feasible: J(0) = 0, the least value there is
    if objective.clf_value(0.0) <= 0.0 and any(a <= 0.0 <= b for a, b in feasible):
        return 0.0
    ends = np.array(feasible, dtype=float)  # (n, 2)
    grid = np.linspace(-dphi_max, dphi_max, _SAMPLES)
    xs = np.concatenate((grid, ends.ravel()))
    xs = xs[np.argsort(xs, kind="stable")]
    js = objective.values(xs)
    # which feasible interval each sample is in (-1: none), by the sorted interval ends
    k = np.searchsorted(ends[:, 0], xs, side="right") - 1
    inside = (k >= 0) & (xs <= ends[np.maximum(k, 0), 1])
    k = np.where(inside, k, -1)
    # local minima of the samples within one interval: both neighbours in it and no lower
    mid = slice(1, -1)
    same = (k[mid] >= 0) & (k[:-2] == k[mid]) & (k[2:] == k[mid])
    local = same & (js[mid] <= js[:-2]) & (js[mid] <= js[2:])
    at = np.flatnonzero(inside)
    best = int(at[np.argmin(js[at])])
    best_x, best_j = float(xs[best]), float(js[best])
    for i in np.flatnonzero(local) + 1:
        known = (float(js[i]), float(js[i - 1]), float(js[i + 1]))
        x = brent(objective, float(xs[i - 1]), float(xs[i + 1]), float(xs[i]), known=known)
        j = objective(x)
        if j < best_j:
            best_x, best_j = x, j
    return best_x


def failed_n(n: int, status: Status, solve_time: float) -> NavSolution:
    """A solution carrying no input for a program of ``n`` rows."""
    nan = float("nan")
    return NavSolution(nan, nan, nan, status, np.zeros(n, bool), solve_time)


__all__ = ["MapObjective", "brent", "failed_n", "solve_on_map"]
