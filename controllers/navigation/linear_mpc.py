"""A linearized MPC-DCBF footstep planner: the peer baseline the horizon planner is compared with.

How MPC-DCBF planners are usually solved (one QP per touchdown): an N-step horizon over the
per-step commands ``u_j = (dphi_j, l_j, s_j)`` (heading change [rad], step length [m], side
offset [m]), with the footstep map (eq. 25) and every barrier linearized about the previous
plan, shifted by one step (at the first call: the nominal straight rollout). Per step j the
footstep ``p_{j+1}`` lands at ``t_{j+1} = time + (j + 1) step_time``.

- Model: ``phi_{j+1} = phi_j + heading_gain dphi_j + heading_bias`` (exact, linear) and
  ``p_{j+1} = p_j + R(phi_{j+1}) o_j(l_j, s_j)`` linearized about the reference:
  ``p_{j+1} = p_j + a_j phi_{j+1} + bl_j l_j + bs_j s_j + c_j``.
- Cost: a quadratic path CLF, cross-track error of the centre point (linearized, the gradient
  of the error at the reference's projection) and heading error to the path's tangent there,
  progress (each step's forward advance times the cosine of the reference heading to that
  tangent) as a linear term, plus effort on ``dphi``, ``l - nominal`` and ``s``.
- Limits (:class:`StepLimits`): boxes, the turn limit as two linear rows per side, the length
  change as linear rows (``restart_change`` only from a stop: an inner approximation), side
  steps towards the swing foot only, and only where the reference comes within ``side_zone``
  of an obstacle (then the length of that step and of the one before it is capped at
  ``side_length``: the walker's rule "side steps only on and after short steps" is not
  convex, so the mode is taken from the reference); the settle rule (a step's turn limit at
  its length binds the turns of the ``settle_steps`` before it) as linear rows within the
  plan and as a cap on the length of its first steps after the turns before it.
- Safety: one linear D-CBF row per obstacle per step, ``h(p_{j+1}) >= (1 - gamma) h(p_j)``
  (eq. 30 along the horizon) with ``h(p) = dist(p, E(t)) - radius`` linearized about the
  reference footstep (gradient: the outward normal, :func:`distance.distance_and_normal`),
  the obstacles at their predicted poses at each step's time.

No slack: a program without a solution is ``Status.INFEASIBLE``. Two back ends: the cvxpy DPP
program (:mod:`controllers.navigation.linear_mpc_cvxpy`, compiled once per ``(N, K)``, solved
by Clarabel) and the condensed QP handed to clarabel directly (:meth:`LinearMpcDcbf.plan` with
``backend="clarabel"``). The plan is rolled out on the map (:mod:`.map_check`), where it may
be unsafe: that is what the baseline is measured for.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np

from controllers.angles import wrap
from controllers.errors import check
from controllers.navigation.barrier import EllipseBarrier
from controllers.navigation.distance import distance_and_normal, signed_distance
from controllers.navigation.footstep_map import Footstep, FootstepMap
from controllers.navigation.limits import StepLimits
from controllers.navigation.linear_mpc_qp import (
    SETTLE_MARGIN,
    Linearization,
    MpcConfig,
    MpcSetup,
    solve_condensed,
)
from controllers.navigation.map_check import rollout
from controllers.navigation.obstacles import Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.results import Status

_J = np.array([[0.0, -1.0], [1.0, 0.0]])  # d R(phi) / d phi = J R(phi)


class MpcPlan(NamedTuple):
    """One call's answer.

    Attributes:
        status: ``OPTIMAL``, ``INFEASIBLE`` or ``SOLVER_FAILURE``.
        commands: (N, 3) ``(dphi, length, side)`` per step, or None without a solution.
        footsteps: the commands rolled out on the footstep map (empty without a solution).
        objective: the program's optimal value (NaN without a solution).
        solve_time: wall time of the whole call (linearization included) [s].
        linearization: the data the program was built from.
    """

    status: Status
    commands: np.ndarray | None
    footsteps: tuple[Footstep, ...]
    objective: float
    solve_time: float
    linearization: Linearization


Backend = Literal["cvxpy", "clarabel"]


class LinearMpcDcbf:
    """The baseline planner; holds the previous plan (the next call's reference), the path
    tracker and the compiled programs.

    Args:
        footstep_map: the map (eq. 25).
        path: the desired path.
        obstacles: the obstacles (not inflated; the barrier keeps ``config.radius`` clear).
        limits: the walker's step limits.
        config: weights and horizon.
        backend: ``"cvxpy"`` (DPP program + Clarabel) or ``"clarabel"`` (condensed QP).
    """

    def __init__(
        self,
        *,
        footstep_map: FootstepMap,
        path: FunctionPath | PolylinePath,
        obstacles: Sequence[Obstacle] = (),
        limits: StepLimits | None = None,
        config: MpcConfig | None = None,
        backend: Backend = "cvxpy",
    ) -> None:
        check(backend in ("cvxpy", "clarabel"), "backend", backend, "'cvxpy' or 'clarabel'")
        check(isinstance(footstep_map, FootstepMap), "footstep_map", footstep_map, "FootstepMap")
        check(limits is None or isinstance(limits, StepLimits), "limits", limits, "StepLimits")
        check(config is None or isinstance(config, MpcConfig), "config", config, "MpcConfig")
        self.footstep_map = footstep_map
        self.limits = StepLimits() if limits is None else limits
        self.config = MpcConfig() if config is None else config
        self.backend = backend
        self._programs: dict[tuple[int, int], object] = {}
        self.set_path(path)
        self.set_obstacles(obstacles)

    @property
    def setup(self) -> MpcSetup:
        return MpcSetup(self.footstep_map, self.limits, self.config)

    def set_path(self, path: FunctionPath | PolylinePath) -> None:
        check(isinstance(path, FunctionPath | PolylinePath), "path", path, "a path")
        self.path = path
        self.tracker = path.tracker()
        self._previous: np.ndarray | None = None
        self._turns: tuple[float, ...] = ()  # first commands' dphi, latest first

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        self.obstacles = tuple(obstacles)
        for i, o in enumerate(self.obstacles):
            check(isinstance(o, Obstacle), f"obstacles[{i}]", o, "an Obstacle")
        self._axes = np.array([o.ellipse.semi_axes for o in self.obstacles]).reshape(-1, 2)
        self._yaw = np.array([o.ellipse.yaw for o in self.obstacles], dtype=float)
        # the poses at each step's time, vectorized (only its centres are used)
        self._poses = EllipseBarrier(self.obstacles, gamma=self.config.gamma)
        self._previous = None

    def reset(self) -> None:
        """Forget the previous plan and the progress along the path."""
        self.tracker.reset()
        self._previous = None
        self._turns = ()

    def h(self, point: np.ndarray, t: float) -> np.ndarray:
        """(K,) true barrier ``dist(p, E_i(t)) - radius`` [m] at a (2,) point."""
        return signed_distance(point, self._centres(t), self._axes, self._yaw) - self.config.radius

    def _centres(self, t: float) -> np.ndarray:
        """(K, 2) obstacle centres at time ``t`` [s] [m]."""
        return self._poses.centres(t)

    def nominal(self) -> np.ndarray:
        """(N, 3) the straight nominal rollout's commands."""
        n = self.config.horizon
        return np.column_stack((np.zeros(n), np.full(n, self.footstep_map.nominal_length),
                                np.zeros(n)))  # fmt: skip

    def linearize(
        self,
        step: Footstep,
        time: float,
        reference: np.ndarray,
        *,
        previous_length: float,
        step_index: int | None = None,
        previous_turns: Sequence[float] = (),
    ) -> Linearization:
        """The program's data at stance ``step``, time ``time`` [s], about the (N, 3)
        ``reference`` commands; the tracker must be at this stance already.
        ``previous_turns``: the commanded ``dphi`` [rad] of the steps before, latest first."""
        fmap, lim, cfg = self.footstep_map, self.limits, self.config
        ref = np.asarray(reference, dtype=float).reshape(cfg.horizon, 3)
        n, k = len(ref), len(self.obstacles)
        feet = rollout(fmap, step, ref)
        stance = [step, *feet[:-1]]
        phi_ref = np.array([f.heading for f in feet])
        p_ref = np.array([f.position for f in feet])
        a, bl, bs, c = (np.empty((n, 2)) for _ in range(4))
        grad, ek, e0 = np.empty((n, 2)), np.empty(n), np.empty(n)
        theta = np.empty(n)
        for j, (prev, foot) in enumerate(zip(stance, feet, strict=True)):
            rot = _rot(phi_ref[j])
            o = fmap.offset(prev.side, False, ref[j, 1], ref[j, 2])
            a[j] = _J @ rot @ o
            bl[j], bs[j] = fmap.length_gain * rot[:, 0], fmap.side_gain * rot[:, 1]
            c[j] = rot @ o - a[j] * phi_ref[j] - bl[j] * ref[j, 1] - bs[j] * ref[j, 2]
            centre = fmap.centre(foot)
            here = self.tracker.locate(centre)
            lever = _J @ (centre - foot.position)  # d centre / d phi
            grad[j], ek[j] = here.gradient, float(here.gradient @ lever)
            e0[j] = here.error - grad[j] @ foot.position - ek[j] * phi_ref[j]
            theta[j] = phi_ref[j] + wrap(here.heading - phi_ref[j])
        normals, offsets = np.zeros((n, k, 2)), np.zeros((n, k))
        near = np.full(n, np.inf)
        h0 = self.h(step.position, time)
        for j in range(n):
            t = time + (j + 1) * fmap.step_time
            d, nrm = distance_and_normal(p_ref[j], self._centres(t), self._axes, self._yaw)
            hj = np.asarray(d).reshape(k) - cfg.radius
            normals[j] = np.asarray(nrm).reshape(k, 2)
            offsets[j] = hj - normals[j] @ p_ref[j]
            near[j] = hj.min() if k else np.inf
        side_ok = near < cfg.side_zone
        if step_index is not None:  # no side step before first_side_step from standing
            side_ok &= step_index + np.arange(n) >= lim.first_side_step
        # a side step only after a step up to side_length: the first one after the stance's
        # own step, the others by capping the step before each side step
        side_ok[0] &= abs(previous_length) <= lim.side_length + 1e-9
        l_hi = np.where(side_ok | np.append(side_ok[1:], False), lim.side_length, lim.max_length)
        # the settle rule on the turns taken before the plan (those within it are rows)
        for j in range(min(n, lim.settle_steps)):
            cap = lim.longest_after(previous_turns[: lim.settle_steps - j])
            if cap < lim.max_length:  # kept inside by SETTLE_MARGIN (see there)
                l_hi[j] = min(l_hi[j], cap - SETTLE_MARGIN)
        toward = np.array([-1.0 if s.side == "left" else 1.0 for s in stance])  # swing side
        s_lo = np.where(side_ok & (toward < 0), -lim.max_side, 0.0)
        s_hi = np.where(side_ok & (toward > 0), lim.max_side, 0.0)
        change0 = (
            max(lim.max_length_change, lim.restart_change)
            if abs(previous_length) <= 1e-9
            else lim.max_length_change
        )
        along = np.cos(phi_ref - theta)
        return Linearization(step.heading, step.position, ref, phi_ref, p_ref, a, bl, bs, c,
                             grad, ek, e0, theta, along, normals, offsets, h0, l_hi, s_lo, s_hi,
                             float(previous_length), change0,
                             np.where(side_ok, lim.side_turn, lim.max_turn))  # fmt: skip

    def plan(
        self,
        step: Footstep,
        time: float,
        *,
        previous_length: float | None = None,
        step_index: int | None = None,
        reference: np.ndarray | None = None,
        previous_turns: Sequence[float] | None = None,
    ) -> MpcPlan:
        """Plan N steps from touchdown ``step`` at ``time`` [s]; ``previous_length`` [m] is the
        step just taken (None: this planner's last first step, or the nominal length);
        ``step_index``: the next step's index from standing (0 the first; None: well after
        the start), for the walker's ``first_side_step``. ``reference`` (N, 3): the
        commands to linearize about instead of the shifted previous plan (e.g. this stance's
        last solution: one more sequential-QP iteration). ``previous_turns``: the commanded
        ``dphi`` [rad] of the steps before, latest first (None: this planner's first steps)."""
        t0 = _time.perf_counter()
        fmap = self.footstep_map
        self.tracker.update(fmap.centre(step))
        if previous_length is None:
            previous_length = (
                fmap.nominal_length if self._previous is None else float(self._previous[0, 1])
            )
        if reference is not None:
            ref = np.asarray(reference, dtype=float)
            n = self.config.horizon
            check(ref.shape == (n, 3), "reference", ref.shape, f"must have shape ({n}, 3)")
        elif self._previous is None:
            ref = self.nominal()
        else:  # the previous plan shifted by one step, its last command repeated
            ref = np.vstack((self._previous[1:], self._previous[-1:]))
        turns = self._turns if previous_turns is None else tuple(previous_turns)
        lin = self.linearize(
            step,
            time,
            ref,
            previous_length=previous_length,
            step_index=step_index,
            previous_turns=turns,
        )
        if self.backend == "cvxpy":
            status, u, objective = self._cvxpy_program().solve(lin)
        else:
            status, u, objective = solve_condensed(self.setup, lin)
        if status != Status.OPTIMAL:
            self._previous = None
            return MpcPlan(status, None, (), math.nan, _time.perf_counter() - t0, lin)
        self._previous = u
        self._turns = (float(u[0, 0]), *turns)[: self.limits.settle_steps]
        feet = tuple(rollout(fmap, step, u))
        return MpcPlan(status, u, feet, objective, _time.perf_counter() - t0, lin)

    def _cvxpy_program(self):
        key = (self.config.horizon, len(self.obstacles))
        if key not in self._programs:
            from controllers.navigation.linear_mpc_cvxpy import CvxpyMpcProgram

            self._programs[key] = CvxpyMpcProgram(self.setup, *key)
        return self._programs[key]


def _rot(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])
