"""The exact minimizer of the scalar-input CBF-CLF program (14) once ``d`` is eliminated.

For m = 1 the box and the affine barrier row leave an interval of inputs, and eliminating the
relaxation ``d = max(0, clf(u))`` leaves a strictly convex 1-D cost (see
:func:`minimize_scalar_program`). Pure floating-point arithmetic, no numpy: ~10-30 us a solve.
"""

from __future__ import annotations

from controllers.scalar_newton import increasing_root


def minimize_scalar_program(
    a2: float, b1: float, c0: float, p: float, lo: float, hi: float
) -> float:
    """argmin over ``lo <= u <= hi`` of ``phi(u) = u^2 + p max(0, a2 u^2 + b1 u + c0)^2``.

    ``a2 >= 0``, so ``c(u) = a2 u^2 + b1 u + c0`` is convex, ``max(0, c)^2`` is convex and C^1,
    and ``phi`` is strictly convex: ``phi'`` is increasing and continuous, and the minimizer is an
    end point or the unique root of ``phi'``, found by Newton steps safeguarded by bisection to
    machine precision (:func:`controllers.scalar_newton.increasing_root`).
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
    return increasing_root(dphi, lo, hi, min(max(0.0, lo), hi))
