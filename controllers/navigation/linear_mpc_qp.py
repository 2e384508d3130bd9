"""The linearized MPC-DCBF baseline's program as data: its parameters, the linearization about
the reference (:meth:`controllers.navigation.linear_mpc.LinearMpcDcbf.linearize` fills it) and
the condensed QP in the stacked commands ``u = (dphi (N), l (N), s (N))``, solved by clarabel
directly (:func:`solve_condensed`). The condensed form eliminates the states; the cvxpy program
(:mod:`controllers.navigation.linear_mpc_cvxpy`) keeps them as variables with equality rows,
so the two are independent writings of one program (the tests compare them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from controllers.errors import check
from controllers.navigation.foot import BIPED_FOOT
from controllers.navigation.footstep_map import FootstepMap
from controllers.navigation.limits import StepLimits
from controllers.rates import check_gamma
from controllers.results import Status

SETTLE_MARGIN = 1e-6
"""[m] (and [rad] in its rows) how far inside the settle rule's length cap the program keeps
its steps: the solvers meet their rows to ~1e-9, and a length 1e-9 over the cap costs
~4.4e-9 rad of the turn limit, more than the 1e-9 the walker's check grants."""


@dataclass(frozen=True)
class MpcConfig:
    """Parameters of the baseline (weights are per step of the horizon).

    Attributes:
        horizon: steps N planned ahead (>= 1).
        gamma: D-CBF rate in (0, 1] [-].
        footprint, margin, map_error: the disc about a footstep kept clear is their sum [m].
        cross_track: weight of the squared cross-track error [1/m^2].
        heading: weight of the squared heading error to the path tangent [1/rad^2].
        progress: weight of the progress along the path tangent (linear, rewarded) [1/m].
        turn_effort, length_effort, side_effort: weights of ``dphi^2`` [1/rad^2],
            ``(l - nominal_length)^2`` and ``s^2`` [1/m^2].
        side_zone: side steps are allowed where the reference footstep is closer than this to
            an obstacle's barrier [m].
    """

    horizon: int = 4
    gamma: float = 0.3
    footprint: float = BIPED_FOOT.radius
    margin: float = 0.0
    map_error: float = 0.0
    cross_track: float = 10.0
    heading: float = 1.0
    progress: float = 1.0
    turn_effort: float = 0.1
    length_effort: float = 10.0
    side_effort: float = 10.0
    side_zone: float = 0.3

    def __post_init__(self) -> None:
        check(
            isinstance(self.horizon, int) and self.horizon >= 1,
            "MpcConfig.horizon",
            self.horizon,
            "must be an int >= 1",
        )
        check_gamma(self.gamma, "MpcConfig.gamma")
        for name in (
            "footprint",
            "margin",
            "map_error",
            "cross_track",
            "heading",
            "progress",
            "turn_effort",
            "length_effort",
            "side_effort",
            "side_zone",
        ):
            v = getattr(self, name)
            check(math.isfinite(v) and v >= 0.0, f"MpcConfig.{name}", v, "must be finite, >= 0")

    @property
    def radius(self) -> float:
        """The disc about a footstep point the barrier keeps clear [m]."""
        return self.footprint + self.margin + self.map_error


class Linearization(NamedTuple):
    """The program's data at one call, all about the reference; N steps, K obstacles.

    Attributes:
        phi0, p0: stance heading [rad] and (2,) position [m].
        ref: (N, 3) reference commands; phi_ref (N,) [rad], p_ref (N, 2) [m] its footsteps.
        a, bl, bs, c: (N, 2) each, the model ``p_{j+1} = p_j + a_j phi_{j+1} + bl_j l_j +
            bs_j s_j + c_j`` [m/rad], [-], [-], [m].
        grad, ek, e0: (N, 2), (N,), (N,): cross-track error of the centre point
            ``grad . p + ek phi + e0`` [m] (``ek``: its lever arm in the heading).
        theta, along: (N,) path heading [rad] (unwrapped near ``phi_ref``) and
            ``cos(phi_ref - theta)``, the share of a step's length that is progress [-].
        normals, offsets: (N, K, 2), (N, K): ``h(p_{j+1}) ~= normals . p + offsets`` [m].
        h0: (K,) ``h`` at the stance now [m].
        l_hi, s_lo, s_hi: (N,) step bounds [m] (the others are the limits' own).
        l_prev, change0: previous step length and the first step's allowed change [m].
        turn_hi: (N,) ``|dphi|`` bound [rad]: ``max_turn``, or ``side_turn`` where a side step
            is allowed (side steps only with small turns).
    """

    phi0: float
    p0: np.ndarray
    ref: np.ndarray
    phi_ref: np.ndarray
    p_ref: np.ndarray
    a: np.ndarray
    bl: np.ndarray
    bs: np.ndarray
    c: np.ndarray
    grad: np.ndarray
    ek: np.ndarray
    e0: np.ndarray
    theta: np.ndarray
    along: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    h0: np.ndarray
    l_hi: np.ndarray
    s_lo: np.ndarray
    s_hi: np.ndarray
    l_prev: float
    change0: float
    turn_hi: np.ndarray


class MpcSetup(NamedTuple):
    """What the program is built for: the map (eq. 25), the walker's limits and the weights."""

    footstep_map: FootstepMap
    limits: StepLimits
    config: MpcConfig


class Condensed(NamedTuple):
    """The linear model in the stacked commands ``u = (dphi (N), l (N), s (N))``:
    ``phi = phi_base + Lphi u`` and ``p_x = px_base + Gx u`` (same for y), (N,) and (N, 3N)
    each [rad], [m]."""

    phi_base: np.ndarray
    lphi: np.ndarray
    px_base: np.ndarray
    gx: np.ndarray
    py_base: np.ndarray
    gy: np.ndarray


def condense(fmap: FootstepMap, lin: Linearization) -> Condensed:
    """Eliminate the states of the linear model (an independent form of the cvxpy program's
    dynamics rows)."""
    n = len(lin.ref)
    low = np.tril(np.ones((n, n)))
    lphi = np.zeros((n, 3 * n))
    lphi[:, :n] = fmap.heading_gain * low
    phi_base = lin.phi0 + fmap.heading_bias * np.arange(1, n + 1)
    out = []
    for axis in (0, 1):
        d = lin.a[:, axis, None] * lphi
        d[:, n:] += np.hstack((np.diag(lin.bl[:, axis]), np.diag(lin.bs[:, axis])))
        d_base = lin.a[:, axis] * phi_base + lin.c[:, axis]
        out.append((lin.p0[axis] + np.cumsum(d_base), low @ d))
    (pxb, gx), (pyb, gy) = out
    return Condensed(phi_base, lphi, pxb, gx, pyb, gy)


def quadratic_cost(setup: MpcSetup, lin: Linearization, m: Condensed):
    """``(P, q, const)`` with cost ``u^T P u / 2 + q^T u + const`` (the module's cost)."""
    cfg, n = setup.config, len(lin.ref)
    eye = np.eye(3 * n)
    gx, gy = lin.grad[:, 0], lin.grad[:, 1]
    squares = [
        (cfg.cross_track, gx[:, None] * m.gx + gy[:, None] * m.gy + lin.ek[:, None] * m.lphi,
         gx * m.px_base + gy * m.py_base + lin.ek * m.phi_base + lin.e0),
        (cfg.heading, m.lphi, m.phi_base - lin.theta),
        (cfg.turn_effort, eye[:n], np.zeros(n)),
        (cfg.length_effort, eye[n : 2 * n], np.full(n, -setup.footstep_map.nominal_length)),
        (cfg.side_effort, eye[2 * n :], np.zeros(n)),
    ]  # fmt: skip
    p = sum(2.0 * w * mm.T @ mm for w, mm, _ in squares)
    q = sum(2.0 * w * mm.T @ v for w, mm, v in squares)
    const = sum(w * v @ v for w, _, v in squares)
    # progress: each step's forward advance forward(l_j) (FootstepMap.forward) times the share
    # along the path (the centre points would reward a zig-zag through their lever arms)
    fmap = setup.footstep_map
    q[n : 2 * n] -= cfg.progress * fmap.length_gain * lin.along
    const -= (
        cfg.progress
        * (fmap.step_length - fmap.length_gain * fmap.nominal_length)
        * float(lin.along.sum())
    )
    return p, q, float(const)


def barrier_rows(setup: MpcSetup, lin: Linearization, m: Condensed):
    """``(H, hv)``: the linearized ``h(p_{j+1})`` of every step and obstacle as ``H u + hv``,
    (N K, 3N) and (N K,), step-major."""
    nx, ny = lin.normals[..., 0], lin.normals[..., 1]
    hmat = nx[..., None] * m.gx[:, None, :] + ny[..., None] * m.gy[:, None, :]
    hv = nx * m.px_base[:, None] + ny * m.py_base[:, None] + lin.offsets
    return hmat.reshape(-1, hmat.shape[-1]), hv.reshape(-1)


def linear_margins(setup: MpcSetup, lin: Linearization, u: np.ndarray) -> np.ndarray:
    """(N, K) margins [m] of the linearized D-CBF rows at commands ``u`` (N, 3)."""
    m = condense(setup.footstep_map, lin)
    hmat, hv = barrier_rows(setup, lin, m)
    n, k = lin.offsets.shape
    hl = (hmat @ np.asarray(u, dtype=float).T.reshape(-1) + hv).reshape(n, k)
    before = np.vstack((lin.h0[None], hl[:-1]))
    return hl - (1.0 - setup.config.gamma) * before


def objective(setup: MpcSetup, lin: Linearization, u: np.ndarray) -> float:
    """The program's cost at commands ``u`` (N, 3)."""
    p, q, const = quadratic_cost(setup, lin, condense(setup.footstep_map, lin))
    x = np.asarray(u, dtype=float).T.reshape(-1)
    return float(0.5 * x @ p @ x + q @ x + const)


def solve_condensed(setup: MpcSetup, lin: Linearization):
    """``(status, u (N, 3) or None, objective)``: the condensed QP through clarabel directly."""
    import clarabel
    from scipy import sparse

    lim, gamma = setup.limits, setup.config.gamma
    n, k = lin.offsets.shape
    m = condense(setup.footstep_map, lin)
    p, q, const = quadratic_cost(setup, lin, m)
    eye = np.eye(3 * n)
    dphi, length, side = eye[:n], eye[n : 2 * n], eye[2 * n :]
    slope = (lim.fast_turn - lim.max_turn) / (lim.max_length - lim.full_turn_length)
    turn_rhs = np.full(n, lim.max_turn - slope * lim.full_turn_length)
    fixed = lin.s_lo == lin.s_hi
    rows = [
        (dphi, lin.turn_hi),
        (-dphi, lin.turn_hi),
        (dphi - slope * length, turn_rhs),
        (-dphi - slope * length, turn_rhs),
        (length, lin.l_hi),
        (-length, np.full(n, -lim.min_length)),
        (side[~fixed], lin.s_hi[~fixed]),
        (-side[~fixed], -lin.s_lo[~fixed]),
        (length[:1], [lin.l_prev + lin.change0]),
        (-length[:1], [lin.change0 - lin.l_prev]),
        (length[1:] - length[:-1], np.full(n - 1, lim.max_length_change)),
        (length[:-1] - length[1:], np.full(n - 1, lim.max_length_change)),
    ]
    for lag in range(1, min(lim.settle_steps, n - 1) + 1):  # the turns lag steps before
        inner = turn_rhs[lag:] - SETTLE_MARGIN  # (rad here: the same small margin)
        rows.append((dphi[:-lag] - slope * length[lag:], inner))
        rows.append((-dphi[:-lag] - slope * length[lag:], inner))
    if k:
        hmat, hv = barrier_rows(setup, lin, m)
        shifted = np.vstack((np.zeros((k, 3 * n)), hmat[:-k]))
        before = np.concatenate((lin.h0, hv[:-k]))
        rows.append((-(hmat - (1.0 - gamma) * shifted), hv - (1.0 - gamma) * before))
    g = np.vstack([r[0] for r in rows])
    h = np.concatenate([np.asarray(r[1], dtype=float) for r in rows])
    a = np.vstack((side[fixed], g))
    b = np.concatenate((lin.s_hi[fixed], h))
    cones = [clarabel.ZeroConeT(int(fixed.sum())), clarabel.NonnegativeConeT(len(h))]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    try:
        sol = clarabel.DefaultSolver(
            sparse.csc_matrix(np.triu(p)), q, sparse.csc_matrix(a), b, cones, settings
        ).solve()
    except Exception:  # clarabel raises on numerical trouble in the factorization
        return Status.SOLVER_FAILURE, None, math.nan
    status = str(sol.status)
    if "Infeasible" in status:
        return Status.INFEASIBLE, None, math.nan
    if not status.endswith("Solved"):
        return Status.SOLVER_FAILURE, None, math.nan
    x = np.asarray(sol.x)
    return Status.OPTIMAL, x.reshape(3, n).T.copy(), float(sol.obj_val + const)
