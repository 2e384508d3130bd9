"""The horizon search's data: the problem of one decision, the batch of partial sequences
(:class:`Stances`) and the terms scored on a sequence's end (the cost beyond the horizon, the
held last stance). :mod:`controllers.navigation.search` expands and ranks them.

Tiers (best first): :data:`DECAYING` (every step safe and decaying), :data:`SAFE`,
:data:`HELD_UNSAFE` (safe, but the last stance, held, is in a moving obstacle's way),
:data:`UNSAFE` (a step not safe), :data:`REFUSED` (a command the walker refuses).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from controllers.navigation.body_cover import BodyCover
from controllers.navigation.config import PlannerConfig
from controllers.navigation.cover import SoleCover, sole_values
from controllers.navigation.facing import facing_cost
from controllers.navigation.footstep_map import FootstepMap, Side, other_side
from controllers.navigation.lattice import Lattice
from controllers.navigation.limits import StepLimits
from controllers.navigation.local_path import LocalPath
from controllers.navigation.obstacle_table import ObstacleTable
from controllers.navigation.route import RouteField

NO_VIOLATION = 1 << 20  # ``viol`` of a sequence that never violates
DECAYING, SAFE, HELD_UNSAFE, UNSAFE, REFUSED = range(5)  # the tiers, best first
_OVERLAP_STEP = 0.02  # [m] held-unsafe plans differing by less overlap than this rank by cost


SOONER = 0.02
"""[-] ``Weights.early`` of every search: the same plan with its progress made sooner wins a
tie. Without it a plan ``[hold, hold, side step, ...]`` costs what ``[side step, hold, hold,
...]`` does, the search returned the former, and re-planning at each touchdown the robot
held for good before a gap it had a safe way into (static_clutter seed 38)."""


@dataclass(frozen=True)
class Weights:
    """Cost weights: per step ``track (e^2 + heading psi^2) + turn |dphi| + side s^2 +
    length_change (l - l_prev)^2``, less the progress [m] at the end.

    With ``early > 0`` every step also earns ``early`` times the gain made so far (path
    progress less the detour field's growth): the same plan with its progress made sooner
    is cheaper, so a plan does not put off its progress behind steps in place (the horizon
    planner's detour search, :mod:`~controllers.navigation.horizon_choice`).

    The turn term is linear: on the footstep map a step's lateral offset turns with the
    heading, so alternating turns of ``+-delta`` land each foot ``~ step_width * delta``
    farther along; a quadratic penalty loses to that for small ``delta`` and the plans zigzag.
    """

    track: float  # [1/m]
    heading: float  # [m^2/rad^2]
    lookahead: float  # [m]
    turn: float  # [m/rad]
    side: float  # [1/m]
    length_change: float  # [1/m]
    detour: float = 0.0  # [-] weight of the route field's detour at the plan's end
    early: float = 0.0  # [-] per step: the gain so far (progress less detour) is rewarded

    @staticmethod
    def of(config: PlannerConfig) -> Weights:
        """The weights of ``config`` (its ``*_weight`` fields and ``lookahead``)."""
        return Weights(
            track=config.track_weight,
            heading=config.heading_weight,
            lookahead=config.lookahead,
            turn=config.turn_weight,
            side=config.side_weight,
            length_change=config.length_change_weight,
            detour=config.detour_weight,
            early=SOONER,
        )


@dataclass(frozen=True)
class Problem:
    """What one decision searches over (fixed for the decision).

    ``grow_sole`` / ``grow_swing`` (depth + 2, K): what each obstacle's barrier subtracts at
    each depth [m] (map error, margin, motion over the step, velocity uncertainty).
    """

    fmap: FootstepMap
    limits: StepLimits
    table: ObstacleTable
    cover: SoleCover
    path: LocalPath
    progress0: float
    gamma: float
    cap: float
    grow_sole: np.ndarray
    grow_swing: np.ndarray
    weights: Weights
    depth: int
    step_index: int  # the first planned step's index from standing (StepLimits.first_side_step)
    route: RouteField | None = None
    hold: int = 0
    half_width: float = 0.0  # [m] the robot's half width about its walking centre
    body: BodyCover | None = None  # the body between the feet (None: soles and swings only)
    direction: float = 0.0  # [rad] the path's direction at the robot (a mover's lane reads it)
    statics: StaticBody | None = None  # the body's obstacles, if the same at every depth
    path_end: float = math.inf  # [m] the path's arc length at its end (inf: closed)

    def facing(
        self, heading: np.ndarray, path_heading: np.ndarray, progress: np.ndarray
    ) -> np.ndarray:
        """The cost to go [m] of ending at ``heading`` where the path runs at ``path_heading``,
        at ``progress`` [m] (any shape; :func:`~controllers.navigation.facing.facing_cost`)."""
        return facing_cost(
            heading,
            path_heading,
            progress,
            fmap=self.fmap,
            limits=self.limits,
            turn_weight=self.weights.turn,
            path_end=self.path_end,
        )


@dataclass(frozen=True)
class StaticBody:
    """The static obstacles of a decision's table, the only ones the body bands are checked
    against (:mod:`~controllers.navigation.body_cover`), and their growths (Ks,) [m] for the
    band between the feet (``grow_pair``, the sole's) and the pelvis' path (``grow_path``, the
    swing's). A static obstacle's centre and growth are the same at every depth, so the bands
    of every depth are checked in one call against them, and not at all without any: the same
    floats as the whole table at each depth (a moving obstacle's band clearance is ``inf``)."""

    table: ObstacleTable
    grow_pair: np.ndarray
    grow_path: np.ndarray

    @staticmethod
    def of(
        table: ObstacleTable, grow_sole: np.ndarray, grow_swing: np.ndarray
    ) -> StaticBody | None:
        """The view of ``table`` with the growths (D, K) [m] of :func:`~controllers.navigation.
        horizon_growth.growth`; None if a static obstacle's centre or growth changes with the
        depth (then each depth is checked against the whole table)."""
        keep = ~table.moving
        sub = table.subset(keep)
        pair, path = grow_sole[:, keep], grow_swing[:, keep]
        same = (
            np.all(sub.centres == sub.centres[:1])
            and np.all(sub.mids == sub.centres[:1])
            and np.all(pair == pair[:1])
            and np.all(path == path[:1])
        )
        return StaticBody(sub, pair[0], path[0]) if same else None


@dataclass(frozen=True)
class Stances:
    """M partial sequences (see the module docstring); every field (M,) or (M, K)."""

    x: np.ndarray
    y: np.ndarray
    h: np.ndarray
    ox: np.ndarray
    oy: np.ndarray
    oh: np.ndarray
    length: np.ndarray
    turns: np.ndarray  # (M, S) commanded dphi of the last S = settle_steps steps, latest first
    bar: np.ndarray  # (M, K) stance foot's capped barrier
    other_bar: np.ndarray  # (M, K) the other foot's
    cost: np.ndarray
    progress: np.ndarray
    tier: np.ndarray
    viol: np.ndarray
    worst: np.ndarray
    parent: np.ndarray
    command: np.ndarray  # index into the depth's commands

    def __len__(self) -> int:
        return len(self.x)

    def take(self, index: np.ndarray) -> Stances:
        return Stances(*[getattr(self, f)[index] for f in _STANCE_FIELDS])

    def rows(self, lo: int, hi: int, index: np.ndarray, *, parent: bool) -> Stances:
        """Rows ``lo:hi`` of explicit sequences (views): ``command`` renumbered ``index``
        (``arange(hi - lo)``), and ``parent`` too if ``parent`` (the previous layer is cut the
        same way), else kept."""
        out = {f: getattr(self, f)[lo:hi] for f in _STANCE_FIELDS}
        out["command"] = index
        if parent:
            out["parent"] = index
        return Stances(**out)

    def score(
        self, progress0: float, ahead: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sort keys, best first under ``np.lexsort((k2, k1, tier))``: safe ones by cost less
        progress; those unsafe when held by the least overlap (to :data:`_OVERLAP_STEP`: out
        of the moving obstacle's way, not merely hit later), then cost; unsafe ones by the
        latest first violation, then the largest worst value. ``ahead`` (M,) [m]: a cost to
        go added to the cost (the beam ranks unfinished plans with it)."""
        total = self.cost - (self.progress - progress0)
        if ahead is not None:
            total = total + ahead
        held = self.tier == HELD_UNSAFE
        unsafe = self.tier >= UNSAFE
        overlap = -np.floor(np.minimum(self.worst, 0.0) / _OVERLAP_STEP)
        k1 = np.where(unsafe, -self.viol.astype(float), np.where(held, overlap, total))
        k2 = np.where(held, total, np.where(unsafe, -self.worst, 0.0))
        return k2, k1, self.tier


_STANCE_FIELDS = tuple(f.name for f in fields(Stances))


def early_reward(
    problem: Problem,
    prog: np.ndarray,
    cx: np.ndarray,
    cy: np.ndarray,
    far: np.ndarray | None = None,
) -> np.ndarray:
    """What a step earns (subtracted from its stage cost) under ``Weights.early`` [m]: ``early``
    times the gain made so far, the path progress ``prog`` [m] since the root less the detour
    field's value at the walking centre ``(cx, cy)`` [m] (any shape, all alike; ``far``: that
    value, when the caller has it)."""
    w = problem.weights
    gain = prog - problem.progress0
    if problem.route is not None:
        if far is None:
            far = problem.route.detour(np.column_stack((cx, cy)))
        gain = gain - w.detour * far
    return w.early * gain


def stage_cost(
    w: Weights,
    err: np.ndarray,
    psi: np.ndarray,
    turn_cost: np.ndarray,
    side_cost: np.ndarray,
    length_change: np.ndarray,
) -> np.ndarray:
    """A step's stage cost [m] (:class:`Weights`), any shape: cross-track ``err`` [m] and
    heading error ``psi`` [rad] at its walking centre, the command's turn and side costs
    (:class:`Moves`) and its length change [m]."""
    # (no tracking term at all without its weight: the detour search's route has no path
    # heading where its field is flat, nan there)
    track = w.track * (err * err + w.heading * psi * psi) if w.track else 0.0
    return track + turn_cost + side_cost + w.length_change * length_change**2


def step_tier(unsafe: np.ndarray, decays: np.ndarray) -> np.ndarray:
    """The tier a step alone gives its sequence (a sequence's tier is the worst of its
    steps'): :data:`UNSAFE` if not safe, else :data:`SAFE` if its barriers do not decay, else
    :data:`DECAYING`."""
    return np.where(unsafe, UNSAFE, np.where(decays, DECAYING, SAFE))


@dataclass(frozen=True)
class Moves:
    """The terms of a step with each command of a lattice that do not depend on the stance
    (computed once per lattice and map: the search gathers them by command instead of
    recomputing them for every stance). ``terms`` (9, L): forward advance [m], heading change
    (gain x dphi) [rad], heading bias [rad], lateral offset from a left / right stance [m],
    step length [m], turn cost and side cost [m] (:class:`Weights`), and the commanded
    ``dphi`` [rad] (what the walker's ``settle_steps`` rule remembers)."""

    terms: np.ndarray

    @staticmethod
    def of(cmds: Lattice, fmap: FootstepMap, w: Weights) -> Moves:
        """The terms of ``cmds`` on ``fmap`` with the weights ``w`` (kept on the lattice)."""
        cache = cmds.__dict__.setdefault("_moves", {})
        out = cache.get((fmap, w))
        if out is None:
            out = cache[(fmap, w)] = Moves._build(cmds, fmap, w)
        return out

    @staticmethod
    def _build(cmds: Lattice, fmap: FootstepMap, w: Weights) -> Moves:
        place = cmds.in_place
        fwd = fmap.step_length + fmap.length_gain * (cmds.length - fmap.nominal_length)
        rows = [
            np.where(place, 0.0, fwd),
            fmap.heading_gain * cmds.dphi,
            np.where(place, 0.0, fmap.heading_bias),
        ]
        for stance in ("left", "right"):  # the swing foot is the other one
            base = -fmap.step_width if stance == "left" else fmap.step_width
            lateral = cmds.signed_side(other_side(stance))
            rows.append(base + fmap.side_gain * np.where(place, 0.0, lateral))
        rows.append(np.where(place, 0.0, cmds.length))
        rows.append(w.turn * np.abs(cmds.dphi))
        rows.append(w.side * cmds.side**2)  # (the sign of the offset squares away)
        rows.append(cmds.dphi)
        return Moves(np.array(rows, float).reshape(9, len(cmds)))


def root(
    problem: Problem,
    stance: tuple[float, float, float],
    other: tuple[float, float, float],
    length: float,
    turns: np.ndarray,
) -> Stances:
    """The one-sequence batch at the current stance (``(x, y, heading)``), with the other
    foot where it stands, the previous step's ``length`` [m] and the commanded ``turns``
    (S,) [rad] of the steps before, latest first (``StepLimits.settle_steps`` of them)."""
    t, cov, cap = problem.table, problem.cover, problem.cap
    a = [np.array([v], float) for v in (*stance, *other)]
    bar = sole_values(a[0], a[1], a[2], t, t.centres[0], problem.grow_sole[0], cov, cap)
    obar = sole_values(a[3], a[4], a[5], t, t.centres[0], problem.grow_sole[0], cov, cap)
    return Stances(
        *a,
        length=np.array([float(length)]),
        turns=np.asarray(turns, dtype=float).reshape(1, problem.limits.settle_steps),
        bar=bar,
        other_bar=obar,
        cost=np.zeros(1),
        progress=np.array([problem.progress0]),
        tier=np.zeros(1, int),
        viol=np.full(1, NO_VIOLATION),
        worst=np.full(1, np.inf),
        parent=np.zeros(1, int),
        command=np.zeros(1, int),
    )


def centre_of(fmap: FootstepMap, x, y, h, side: Side) -> np.ndarray:
    """(M, 2) walking centre of stances with stance foot ``side`` (``FootstepMap.centre``)."""
    half = (-0.5 if side == "left" else 0.5) * fmap.step_width
    return np.column_stack((x - half * np.sin(h), y + half * np.cos(h)))


def beyond(problem: Problem, centre: np.ndarray, depth: int) -> np.ndarray:
    """(M,) the cost beyond the horizon [m] of plans ending with their walking centre at
    (M, 2) ``centre`` at depth ``depth``: the detour the static obstacles impose
    (:class:`~controllers.navigation.route.RouteField`), plus how deep the centre stands in
    each moving obstacle's predicted path over the ``hold`` steps after (its centre's segment
    grown by its reach, the robot's half width and the barrier's growth)."""
    out = np.zeros(len(centre))
    if problem.route is not None:
        out += problem.route.detour(centre)
    t = problem.table
    if problem.hold > 0 and t.moving.any():
        k = np.flatnonzero(t.moving)
        a = t.centres[depth, k]
        d = t.centres[min(depth + problem.hold, len(t.centres) - 1), k] - a
        r = t.reach[k] + problem.half_width + problem.grow_sole[depth, k]
        px = centre[:, 0, None] - a[None, :, 0]
        py = centre[:, 1, None] - a[None, :, 1]
        n2 = np.maximum(d[:, 0] ** 2 + d[:, 1] ** 2, 1e-18)[None, :]
        u = np.clip((px * d[None, :, 0] + py * d[None, :, 1]) / n2, 0.0, 1.0)
        gap = np.hypot(px - u * d[None, :, 0], py - u * d[None, :, 1])
        out += np.maximum(r[None, :] - gap, 0.0).sum(axis=1)
    return out


def concat_stances(a: Stances, b: Stances) -> Stances:
    """``a`` then ``b`` as one batch."""
    return Stances(*[np.concatenate((getattr(a, f), getattr(b, f))) for f in _STANCE_FIELDS])
