"""The navigation planner's parameters and its per-step answer (eq. 30).

:class:`PlannerConfig` holds the parameters of eq. 30 and of the planner around it, validated
at construction; :class:`Decision` is what
:meth:`controllers.navigation.planner.NavigationPlanner.decide`
returns at each touchdown.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from controllers.errors import check
from controllers.navigation.foot import BIPED_FOOT
from controllers.navigation.footstep_map import Footstep
from controllers.ranges import Range
from controllers.rates import GAMMA
from controllers.results import Fallback, PlannerState, Status

PLANNER_RANGES: dict[str, Range] = {
    "gamma": GAMMA,  # eq. 30: 1 - gamma in [0, 1)
    "c3": Range(ge=0.0, le=1.0),  # eq. 28: V may not grow
    # The slack weight: below 1e-3 the CLF row is ignored, above 1e8 eq. 30 is badly scaled.
    "p": Range(ge=1.0e-3, le=1.0e8),
    "dphi_max": Range(gt=0.0, le=3.2),  # a half turn per step at most [rad]
    "margin": Range(ge=0.0, le=100.0),  # [m]
    "heading_weight": Range(ge=0.0, le=1.0e3),  # [m^2/rad^2]
    # [m]: atan(e / lookahead) is meaningless below a centimetre (e is a path error in metres).
    "lookahead": Range(ge=0.01, le=1.0e6),
    "footprint": Range(ge=0.0, le=10.0),  # [m]
    # [m] when given; a step of 0 would never advance (the walker's limits are narrower).
    "step_length": Range(gt=0.0, le=10.0),
    # The receding-horizon planner (mode = "horizon"):
    "horizon": Range(ge=1, le=12),  # [steps]: 12 steps of 0.45 s look 5.4 s ahead
    "beam": Range(ge=1, le=4096),  # [sequences] kept per step of the search
    "speed_uncertainty": Range(ge=0.0, le=10.0),  # [m/s]
    "barrier_cap": Range(gt=0.0, le=100.0),  # [m]
    "track_weight": Range(ge=0.0, le=1.0e3),  # [1/m]
    "turn_weight": Range(ge=0.0, le=1.0e3),  # [m/rad]
    "side_weight": Range(ge=0.0, le=1.0e3),  # [1/m]
    "length_change_weight": Range(ge=0.0, le=1.0e3),  # [1/m]
    "progress_epsilon": Range(ge=0.0, le=10.0),  # [m]
    "detour_weight": Range(ge=0.0, le=100.0),  # [-]
    "hold_steps": Range(ge=0, le=20),  # [steps]
}
"""Allowed values of :class:`PlannerConfig`'s numeric fields (the scene format and the GUI read
them too)."""


def default_gamma(mode: str) -> float:
    """The decay rate a planner of ``mode`` gets without one: :data:`PAPER_GAMMA` in the paper
    mode, :data:`HORIZON_GAMMA` otherwise."""
    return PAPER_GAMMA if mode == "paper" else HORIZON_GAMMA


PAPER_GAMMA = 0.3
"""The paper mode's default decay rate (the paper's figures use it)."""
HORIZON_GAMMA = 0.6
"""The horizon planner's default decay rate. At 0.3 the per-foot decay let a foot close on an
obstacle by only 30 % of its barrier per two steps, and the robot passed obstacles 7-27 cm
farther out than its barrier needed (docs/fidelity.md, "Measured tightness"). It was held at
0.3 while a wall across the path was then held before for good reported ``evading`` (the plans
kept putting a short step off), which ``horizon_choice._dead_end`` now reports ``blocked``."""


@dataclass(frozen=True)
class PlannerConfig:
    """Parameters of eq. 30 and of the planner around it.

    Attributes:
        mode: ``"horizon"`` (default: the receding-horizon planner over heading, step length
            and side step, :mod:`controllers.navigation.horizon`) or ``"paper"`` (eq. 30: one
            step, heading only, the nominal step length; what reproduces the paper).
        gamma: D-CBF decay rate in (0, 1] [-]; ``None`` (default): the mode's,
            :data:`PAPER_GAMMA` in the paper mode, :data:`HORIZON_GAMMA` in the horizon mode
            (set at construction: ``dataclasses.replace(config, mode=...)`` keeps the value).
        c3: D-CLF decrease rate in [0, 1] [-].
        p: weight of the CLF slack ``d`` [-].
        dphi_max: heading-change bound per step [rad] (Remark 9).
        heading_weight: weight [m^2/rad^2] of the heading error in ``V = e^2 + w psi^2``; 0 is
            the paper's ``V = e^2`` (see :class:`controllers.navigation.clf.PathClf`).
        lookahead: line-of-sight distance [m]: ``psi`` is the heading error to
            ``path heading - atan(e / lookahead)``, which points toward the path.
        margin: extra user safety margin added to the obstacle inflation [m].
        solver: ``"exact"`` (global, :mod:`controllers.navigation.exact`), ``"cvxpy"`` (tangent
        rows,
            :mod:`controllers.navigation.solver_cvxpy`) or ``"clarabel"`` (the same, clarabel
            directly).
        footprint: radius covering the foot about the footstep point [m]; the default is the
            shipped biped's sole half-diagonal (:data:`controllers.navigation.foot.BIPED_FOOT`).
        barrier_point: where on a footstep the barriers are evaluated: ``"centre"`` (the
            walking centre line, obstacles then grown by another ``step_width / 2`` so the feet
            stay out) or ``"foot"`` (the stance foot itself, eq. 29 as in the paper).
        relinearize: how many times at most the barrier rows are re-linearized about the
            solution when it fails a barrier on the (nonlinear) footstep map.
        barrier: ``"distance"`` (default: ``h = dist(p, E) - r``, the exact signed distance of
            the footprint disc to the uninflated ellipse, :mod:`controllers.navigation.
            distance_barrier`) or ``"containment"`` (eq. 29 on an ellipse containing the
            ellipse grown by ``r``; wider than needed, kept for comparison).
        fallback: what an infeasible step does first: ``"turn_in_place"`` (step in place
            turning toward a feasible next step; the state changes, so it cannot loop) or
            ``"stop"`` (step in place holding the heading, which loops in front of a static
            obstacle).
        step_length: the step length [m] commanded every step (``Decision.length``) and
            planned with (``FootstepMap.next(..., length=)``); ``None``: the walker's nominal
            step. The walker's limits (``StepLimits.admit``) refuse one outside its range or
            whose turn limit is below ``dphi_max``; from standing or a stop it is approached
            within the walker's per-step length change.
        horizon: steps ``N`` the horizon planner plans ahead (each followed by a step in
            place it can hold) [steps].
        beam: partial sequences the horizon search keeps per step [-].
        speed_uncertainty: how fast a moving obstacle's predicted position may err [m/s]: its
            radius grows by this times the prediction time.
        barrier_cap: the horizon planner's barrier is ``min(B, barrier_cap)`` [m]: the same
            safe set; obstacles farther than this do not slow the robot (eq. 30's decay
            applies within it).
        track_weight: weight of ``e^2 + heading_weight psi^2`` per planned step [1/m] (the
            cost is in metres of progress along the path).
        turn_weight: weight of ``|dphi|`` per planned step [m/rad] (linear: alternating
            turns gain ``~ step_width |dphi|`` of progress per step on the map).
        side_weight: weight of the side step's square per planned step [1/m].
        length_change_weight: weight of the step length change's square per step [1/m].
        progress_epsilon: a plan gaining no more progress than this over the horizon is
            ``blocked`` [m].
        hold_steps: a plan's last stance, held by stepping in place, must stay clear of the
            moving obstacles' predicted motion for this many steps more [steps] (a plan must
            not end where a moving obstacle is headed).
        detour_weight: weight of the cost beyond the horizon at the plan's end [-]: the detour
            static obstacles impose (:mod:`controllers.navigation.route`) and the depth of the
            last stance in moving obstacles' predicted paths; 0: none.
    """

    gamma: float | None = None
    c3: float = 0.1
    p: float = 1.0e4
    dphi_max: float = 0.3
    margin: float = 0.0
    heading_weight: float = 0.01
    lookahead: float = 1.0
    solver: Literal["exact", "cvxpy", "clarabel"] = "exact"
    footprint: float = BIPED_FOOT.radius
    barrier_point: Literal["centre", "foot"] = "centre"
    relinearize: int = 4
    fallback: Literal["turn_in_place", "stop"] = "turn_in_place"
    barrier: Literal["distance", "containment"] = "distance"
    step_length: float | None = None
    mode: Literal["horizon", "paper"] = "horizon"
    horizon: int = 8
    beam: int = 16
    speed_uncertainty: float = 0.05
    barrier_cap: float = 0.5
    track_weight: float = 0.1
    turn_weight: float = 0.3
    side_weight: float = 1.0
    length_change_weight: float = 1.0
    progress_epsilon: float = 0.02
    detour_weight: float = 1.0
    hold_steps: int = 8

    def __post_init__(self) -> None:
        if self.gamma is None:  # the mode's default (frozen: set once, here)
            object.__setattr__(self, "gamma", default_gamma(self.mode))
        for name, rng in PLANNER_RANGES.items():
            if getattr(self, name) is not None:  # step_length: None is the nominal step
                rng.check(f"PlannerConfig.{name}", getattr(self, name))
        check(
            self.solver in ("exact", "cvxpy", "clarabel"),
            "PlannerConfig.solver",
            self.solver,
            "'exact', 'cvxpy' or 'clarabel'",
        )
        check(
            self.barrier_point in ("centre", "foot"),
            "PlannerConfig.barrier_point",
            self.barrier_point,
            "'centre' or 'foot'",
        )
        check(
            self.fallback in ("turn_in_place", "stop"),
            "PlannerConfig.fallback",
            self.fallback,
            "'turn_in_place' or 'stop'",
        )
        check(
            self.barrier in ("distance", "containment"),
            "PlannerConfig.barrier",
            self.barrier,
            "'distance' or 'containment'",
        )
        check(
            self.step_length is None or self.mode == "paper",
            "PlannerConfig.step_length",
            self.step_length,
            "fixes the paper mode's step length; the horizon planner chooses its own "
            '(set mode = "paper")',
        )
        check(
            self.mode in ("horizon", "paper"),
            "PlannerConfig.mode",
            self.mode,
            "'horizon' or 'paper'",
        )
        for name in ("horizon", "beam", "hold_steps"):
            value = getattr(self, name)
            check(
                isinstance(value, int) and not isinstance(value, bool),
                f"PlannerConfig.{name}",
                value,
                "must be an int",
            )
        check(
            isinstance(self.relinearize, int) and self.relinearize >= 0,
            "PlannerConfig.relinearize",
            self.relinearize,
            "must be an int >= 0",
        )


@dataclass(frozen=True)
class Decision:
    """The planner's answer at one touchdown.

    Attributes:
        dphi: commanded heading change [rad]; when stepping in place, the in-place turn (0 for
            ``"stop"``, see :meth:`FootstepMap.turn_in_place`).
        d: CLF slack [m^2] (NaN when stepping in place).
        V: Lyapunov value ``V_k = e_k^2 + heading_weight psi_k^2`` at this step [m^2].
        barriers: (K,) barrier of the next footstep at the next touchdown time: with
            ``barrier="distance"`` the signed distance [m] of the footprint disc grown by the
            map error and margin to each obstacle, else eq. 29 on the inflated ellipses [-].
        active: (K,) bool, barrier rows active at the solver's solution.
        status: what the solver found (after checking on the footstep map).
        fallback: the substitute applied when the program had no usable solution
            (``Fallback.NONE`` when the solver's heading passed).
        stop: step in place.
        solve_time: solver wall time, all re-linearizations included [s].
        reached_end: the path's end has been reached (then ``stop`` is True).
        next_step: the next footstep the footstep map predicts for this decision.
        error: path error ``e_k`` at the centre line [m].
        progress: arc length reached along the path [m].
        iterations: solves done (1 + re-linearizations; 0 if none).
        length: commanded step length [m] (``None``: the walker's nominal step).
        side: commanded side offset of the landing foot [m] (left positive, towards the swing
            foot's side only; 0: none).
        plan: the footsteps of the committed sequence, ``next_step`` first (empty for a
            one-step decision).
        backup: the footsteps of the backup sequence that keeps the first step safe (empty if
            none was needed or found).
        state: what the planner is doing (tracking, evading, blocked, unavoidable).
    """

    dphi: float
    d: float
    V: float
    barriers: np.ndarray
    active: np.ndarray
    status: Status
    fallback: Fallback
    stop: bool
    solve_time: float
    reached_end: bool
    next_step: Footstep
    error: float = math.nan
    progress: float = math.nan
    iterations: int = 0
    length: float | None = None
    side: float = 0.0
    plan: tuple[Footstep, ...] = ()
    backup: tuple[Footstep, ...] = ()
    state: PlannerState = PlannerState.TRACKING

    @property
    def feasible(self) -> bool:
        return self.status == Status.OPTIMAL
