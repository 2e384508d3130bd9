"""The exact minimizer of the scalar-input CBF-CLF program (14) once ``d`` is eliminated.

For m = 1 the box and the affine barrier row leave an interval of inputs, and eliminating the
relaxation ``d = max(0, clf(u))`` leaves a strictly convex 1-D cost (see
:func:`minimize_scalar_program`). Pure floating-point arithmetic, no numpy: ~10-30 us a solve.
"""

from __future__ import annotations


def minimize_scalar_program(
    a2: float, b1: float, c0: float, p: float, lo: float, hi: float
) -> float:
    """argmin over ``lo <= u <= hi`` of ``phi(u) = u^2 + p max(0, a2 u^2 + b1 u + c0)^2``.

    ``a2 >= 0``, so ``c(u) = a2 u^2 + b1 u + c0`` is convex, ``max(0, c)^2`` is convex and C^1,
    and ``phi`` is strictly convex: ``phi'`` is increasing and continuous, and the minimizer is an
    end point or the unique root of ``phi'``, found by Newton steps safeguarded by bisection to
    machine precision.
    """

    def dphi(u: float) -> tuple[float, float]:
        c = (a2 * u + b1) * u + c0
        if c <= 0.0:
            return 2.0 * u, 2.0
        dc = 2.0 * a2 * u + b1
        return 2.0 * u + 2.0 * p * c * dc, 2.0 + 2.0 * p * (dc * dc + 2.0 * a2 * c)

    g_lo, _ = dphi(lo)
    if g_lo >= 0.0:
        return lo
    g_hi, _ = dphi(hi)
    if g_hi <= 0.0:
        return hi
    u = min(max(0.0, lo), hi)
    for _ in range(200):
        g, dg = dphi(u)
        if g == 0.0:
            return u
        if g > 0.0:
            hi = u
        else:
            lo = u
        step = u - g / dg
        u_new = step if lo < step < hi else 0.5 * (lo + hi)
        if abs(u_new - u) <= 4e-16 * max(1.0, abs(u)) or hi - lo <= 4e-16 * max(1.0, abs(u)):
            return u_new
        u = u_new
    return u
