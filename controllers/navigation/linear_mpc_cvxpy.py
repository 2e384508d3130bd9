"""The baseline's program in cvxpy, as MPC-DCBF peers write it: states and commands as variables,
the linearized model as equality rows, everything that changes per call a ``Parameter`` (DPP),
so one ``(N, K)`` program is compiled once and re-solved by Clarabel
(:mod:`controllers.navigation.linear_mpc` for the model, cost and rows).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.navigation.linear_mpc_qp import SETTLE_MARGIN
from controllers.results import Status


class CvxpyMpcProgram:
    """The compiled DPP problem for N steps and K obstacles of one
    :class:`~controllers.navigation.linear_mpc.LinearMpcDcbf` (its map, limits and weights are
    constants of the program)."""

    def __init__(self, setup, n: int, k: int) -> None:
        import cvxpy as cp

        fmap, lim, cfg = setup
        self.n, self.k = n, k
        par = {}

        def param(name: str, shape=(), **kw):
            par[name] = cp.Parameter(shape, name=name, **kw)
            return par[name]

        dphi, length, side = cp.Variable(n), cp.Variable(n), cp.Variable(n)
        phi, px, py = cp.Variable(n), cp.Variable(n), cp.Variable(n)
        phi0, p0x, p0y = param("phi0"), param("p0x"), param("p0y")
        ax, ay, blx, bly, bsx, bsy, cx, cy = (
            param(name, n) for name in ("ax", "ay", "blx", "bly", "bsx", "bsy", "cx", "cy")
        )
        gx, gy, ek, e0, theta, along = (
            param(name, n) for name in ("gx", "gy", "ek", "e0", "theta", "along")
        )
        l_hi, s_lo, s_hi = param("l_hi", n), param("s_lo", n), param("s_hi", n)
        turn_hi = param("turn_hi", n, nonneg=True)
        l_prev, change0 = param("l_prev"), param("change0", nonneg=True)
        steps = np.arange(1, n + 1, dtype=float)
        px_prev = (
            cp.hstack([cp.reshape(p0x, (1,), order="C"), px[:-1]])
            if n > 1
            else cp.reshape(p0x, (1,), order="C")
        )
        py_prev = (
            cp.hstack([cp.reshape(p0y, (1,), order="C"), py[:-1]])
            if n > 1
            else cp.reshape(p0y, (1,), order="C")
        )
        slope = (lim.fast_turn - lim.max_turn) / (lim.max_length - lim.full_turn_length)
        cons = [
            phi == phi0 + fmap.heading_gain * cp.cumsum(dphi) + fmap.heading_bias * steps,
            px == px_prev + cp.multiply(ax, phi) + cp.multiply(blx, length)
            + cp.multiply(bsx, side) + cx,
            py == py_prev + cp.multiply(ay, phi) + cp.multiply(bly, length)
            + cp.multiply(bsy, side) + cy,
            cp.abs(dphi) <= turn_hi,
            cp.abs(dphi) <= lim.max_turn + slope * (length - lim.full_turn_length),
            length >= lim.min_length,
            length <= l_hi,
            side >= s_lo,
            side <= s_hi,
            cp.abs(length[0] - l_prev) <= change0,
        ]  # fmt: skip
        if n > 1:
            cons.append(cp.abs(cp.diff(length)) <= lim.max_length_change)
        for lag in range(1, min(lim.settle_steps, n - 1) + 1):  # the turns lag steps before
            cons.append(
                cp.abs(dphi[:-lag])
                <= lim.max_turn + slope * (length[lag:] - lim.full_turn_length) - SETTLE_MARGIN
            )
        if k:
            nx, ny, off = param("nx", (n, k)), param("ny", (n, k)), param("off", (n, k))
            h0 = param("h0", k)
            ones = np.ones((1, k))
            hl = (
                cp.multiply(nx, cp.reshape(px, (n, 1), order="C") @ ones)
                + cp.multiply(ny, cp.reshape(py, (n, 1), order="C") @ ones)
                + off
            )
            keep = 1.0 - cfg.gamma
            cons.append(hl[0] >= keep * h0)
            if n > 1:
                cons.append(hl[1:] >= keep * hl[:-1])
        error = cp.multiply(gx, px) + cp.multiply(gy, py) + cp.multiply(ek, phi) + e0
        advance = fmap.step_length + fmap.length_gain * (length - fmap.nominal_length)
        cost = (
            cfg.cross_track * cp.sum_squares(error)
            + cfg.heading * cp.sum_squares(phi - theta)
            - cfg.progress * (along @ advance)
            + cfg.turn_effort * cp.sum_squares(dphi)
            + cfg.length_effort * cp.sum_squares(length - fmap.nominal_length)
            + cfg.side_effort * cp.sum_squares(side)
        )
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        assert self.problem.is_dpp()
        self.params = par
        self.variables = (dphi, length, side)

    def solve(self, lin) -> tuple[Status, np.ndarray | None, float]:
        """``(status, u (N, 3) or None, objective)`` for a
        :class:`~controllers.navigation.linear_mpc.Linearization`."""
        p = self.params
        values = {
            "phi0": lin.phi0,
            "p0x": lin.p0[0],
            "p0y": lin.p0[1],
            "ax": lin.a[:, 0],
            "ay": lin.a[:, 1],
            "blx": lin.bl[:, 0],
            "bly": lin.bl[:, 1],
            "bsx": lin.bs[:, 0],
            "bsy": lin.bs[:, 1],
            "cx": lin.c[:, 0],
            "cy": lin.c[:, 1],
            "gx": lin.grad[:, 0],
            "gy": lin.grad[:, 1],
            "ek": lin.ek,
            "e0": lin.e0,
            "theta": lin.theta,
            "along": lin.along,
            "l_hi": lin.l_hi,
            "turn_hi": lin.turn_hi,
            "s_lo": lin.s_lo,
            "s_hi": lin.s_hi,
            "l_prev": lin.l_prev,
            "change0": lin.change0,
        }
        if self.k:
            values.update(
                nx=lin.normals[..., 0], ny=lin.normals[..., 1], off=lin.offsets, h0=lin.h0
            )
        for name, value in values.items():
            p[name].value = value
        try:
            self.problem.solve(solver="CLARABEL")
        except Exception:  # cvxpy raises SolverError on numerical failure
            return Status.SOLVER_FAILURE, None, math.nan
        status = self.problem.status
        if status in ("infeasible", "infeasible_inaccurate"):
            return Status.INFEASIBLE, None, math.nan
        dphi, length, side = self.variables
        if status not in ("optimal", "optimal_inaccurate") or dphi.value is None:
            return Status.SOLVER_FAILURE, None, math.nan
        u = np.column_stack((dphi.value, length.value, side.value))
        return Status.OPTIMAL, u, float(self.problem.value)
