"""The receding-horizon search: a beam over the input lattice, vectorized over beam x lattice.

A :class:`Stances` batch holds M partial sequences, each at its stance after ``j`` steps: the
stance foot and the other foot (the previous footstep), the last step length, both feet's
barriers (K,) (:func:`controllers.navigation.cover.sole_values`, capped), the stage cost so far
and the progress of the walking centre. :func:`advance` takes each one a step further with a
command; a step is

- **safe** when the new sole's barrier ``B_i >= 0`` and its swing from the previous footstep of
  the same foot is clear (:func:`~controllers.navigation.cover.swing_values`) for every
  obstacle ``i``;
- **decaying** when ``B_i(x_{j+1}) >= (1 - gamma) B_i(x_{j-1})`` for every ``i``: the discrete
  barrier condition of eq. 30, taken per foot (each foot's successive placements; the two feet
  alternate sides, so a barrier over alternating feet would jump by the step width every
  step and forbid walking close past an obstacle).

Every sequence has a tier (:data:`DECAYING` ... :data:`REFUSED`): every step safe and decaying;
safe; safe, but its last stance, held, is in a moving obstacle's way (``viol``: the held step
that is hit); a step not safe (``viol`` is its depth, ``worst`` the smallest value); a command
the walker refuses. A step's safety (its soles', swing's and body's least value) counts only
below 0 (``worst`` ranks only unsafe and held-unsafe plans, by its negative part): a value at
or above 0 may be any such value (the swing's and body's are skipped where certainly positive,
and obstacles far from a layer's feet are not checked), so only the soles' capped barriers
(``bar``, for the decay) are the same floats everywhere.
:func:`beam_search` expands every stance by every admissible command of the depth's lattice
and keeps the best ``beam`` (by tier, then partial cost, then, among unsafe ones, the latest
violation; one per bin of centre, heading and length when it has to prune); the last stance is
followed by a step in place (the terminal condition: the plan ends in a stance it can hold),
and the body is checked over holding it: each foot stepping in place on the spot, the trunk
swaying towards the other (the terminal step itself may move its foot, catching up with the
stance foot). Without these a plan shifted by one step and closed by a stop, whose new steps
are those, was found unsafe by 0.7-1.6 mm where every step of the plan it came from was safe
(``tests/test_horizon.py``, the warm start), and the previous plan is what the recursive
feasibility argument keeps.

Cost: a search is NumPy calls on arrays of a few hundred stances, so what it costs is the
number of calls per layer. A command's stance-free terms are computed once per lattice
(:class:`~controllers.navigation.search_data.Moves`) and gathered; explicit sequences skip the
beam and are evaluated over all depths at once (:mod:`~controllers.navigation.
search_sequences`); the last layer's held stances are checked only as far as a row can still
rank first (:func:`~controllers.navigation.search_hold.hold_best`). Every shortcut gives the
same floats as the plain computation (``tests/test_horizon_kernels.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.angles import wrap
from controllers.navigation.cover import sole_values, swing_values
from controllers.navigation.footstep_map import Side, other_side
from controllers.navigation.horizon_growth import LAYER_BROAD
from controllers.navigation.lattice import STOP, Lattice, admissible
from controllers.navigation.search_data import (
    DECAYING,
    NO_VIOLATION,
    REFUSED,
    SAFE,
    Moves,
    Problem,
    Stances,
    Weights,
    beyond,
    early_reward,
    root,
    stage_cost,
    step_tier,
)
from controllers.navigation.search_hold import hold_best
from controllers.navigation.search_obstacles import body_values, layer_keep
from controllers.navigation.search_sequences import evaluate_layers

_BIN = (0.03, 0.03, 0.05, 0.04)  # state bins: centre x, y [m], heading [rad], length [m]


def advance(
    problem: Problem,
    parents: Stances,
    side: Side,
    pidx: np.ndarray,
    moves: np.ndarray,
    depth: int,
    command: np.ndarray,
    ok: np.ndarray | None = None,
) -> tuple[Stances, np.ndarray, np.ndarray, np.ndarray | None]:
    """Each ``parents[pidx[c]]`` (stance foot ``side``) a step further with the command whose
    :class:`Moves` terms are ``moves[:, c]`` ((9, C)) at depth ``depth`` (1 = the first step);
    ``command`` (C,) the commands' indices in their lattice, ``ok`` (C,) bool marks the commands
    the walker takes (False: :data:`REFUSED`). Returns the new stances, their walking
    centres' ``x``, ``y`` (C,) [m] and, before the horizon's last step, their cost to go (C,)
    [m] the beam's pruning ranks by (the route field's detour there, weighted, and the cost of
    facing away from the path, :meth:`~controllers.navigation.search_data.Problem.facing`;
    else None)."""
    fmap, w, t = problem.fmap, problem.weights, problem.table
    fwd, turn, bias = moves[0], moves[1], moves[2]
    oy_ = moves[3] if side == "left" else moves[4]
    length, turn_cost, side_cost = moves[5], moves[6], moves[7]
    px, py, ph = parents.x[pidx], parents.y[pidx], parents.h[pidx]
    phi = ph + turn + bias
    c, s = np.cos(phi), np.sin(phi)
    x = px + c * fwd - s * oy_
    y = py + s * fwd + c * oy_
    half = (0.5 if side == "left" else -0.5) * fmap.step_width  # (centre_of, swing foot)
    cx, cy = x - half * s, y + half * c
    prog, err, path_heading = problem.path.project_xy(cx, cy, near=parents.progress[pidx])
    psi = wrap(phi - (path_heading - np.arctan2(err, w.lookahead)))
    p_length = parents.length[pidx]
    stage = stage_cost(w, err, psi, turn_cost, side_cost, length - p_length)
    # the route field's detour at the centres, once: the early reward reads it, and the beam's
    # pruning ranks by it (the cost to go)
    far = None
    if problem.route is not None and (
        (w.early > 0.0 and depth <= problem.depth) or (w.detour > 0.0 and depth < problem.depth)
    ):
        far = problem.route.detour(np.column_stack((cx, cy)))
    if w.early > 0.0 and depth <= problem.depth:  # progress sooner is better (Weights)
        stage = stage - early_reward(problem, prog, cx, cy, far)
    if depth == problem.depth + 1:  # the cost beyond the horizon
        stage = stage + problem.facing(phi, path_heading, prog)
        if w.detour > 0.0:
            stage = stage + w.detour * beyond(problem, np.column_stack((cx, cy)), depth)
    ahead = None  # the cost to go the beam's pruning ranks by
    if depth < problem.depth:
        ahead = problem.facing(phi, path_heading, prog)
        if far is not None and w.detour > 0.0:
            ahead = ahead + w.detour * far
    ox, oy = parents.ox[pidx], parents.oy[pidx]
    feet = (  # every foot of the layer: new, stance and previous (the parents' all)
        (np.concatenate((x, parents.x, parents.ox)), np.concatenate((y, parents.y, parents.oy)))
        if len(t) >= LAYER_BROAD
        else None
    )
    keep = layer_keep(problem, np.array([depth]), feet, [((x, y), (px, py), (ox, oy))])
    if keep is not None and not keep.any():  # nothing near: what the checks read then
        bar, safety = np.full((len(x), len(t)), problem.cap), np.full(len(x), problem.cap)
    else:
        bar, safety = _layer_checks(problem, depth, keep, (x, y, phi), (px, py), parents, pidx)
    p_viol, p_tier = parents.viol[pidx], parents.tier[pidx]
    decays = np.all(bar >= (1.0 - problem.gamma) * parents.other_bar[pidx], axis=1)
    unsafe = safety < 0.0
    viol = np.where(unsafe & (p_viol == NO_VIOLATION), depth, p_viol)
    tier = np.maximum(p_tier, step_tier(unsafe, decays))
    if ok is not None:
        tier = np.where(ok, tier, REFUSED)
    out = Stances(
        x=x,
        y=y,
        h=phi,
        ox=px,
        oy=py,
        oh=ph,
        length=length,
        turns=np.column_stack((moves[8], parents.turns[pidx, :-1]))
        if parents.turns.shape[1]
        else parents.turns[pidx],
        bar=bar,
        other_bar=parents.bar[pidx],
        cost=parents.cost[pidx] + stage,
        progress=prog,
        tier=tier,
        viol=viol,
        worst=np.minimum(parents.worst[pidx], safety),
        parent=pidx,
        command=command,
    )
    return out, cx, cy, ahead


def _layer_checks(
    problem: Problem,
    depth: int,
    keep: np.ndarray | None,
    new: tuple[np.ndarray, np.ndarray, np.ndarray],
    stance: tuple[np.ndarray, np.ndarray],
    parents: Stances,
    pidx: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`advance`'s checks of the ``new`` footsteps ``(x, y, heading)`` (M,) at depth
    ``depth`` from the ``stance`` feet against the obstacles ``keep`` (None: all): the soles'
    capped barriers (M, K) [m] (the cap where not kept) and each step's safety (M,) [m], the
    least of its sole, swing and body values."""
    t = problem.table
    (x, y, phi), (px, py) = new, stance
    ox, oy = parents.ox[pidx], parents.oy[pidx]
    sub = t if keep is None else t.subset(keep)
    grow_sole, grow_swing = problem.grow_sole[depth], problem.grow_swing[depth]
    if keep is not None:
        grow_sole, grow_swing = grow_sole[keep], grow_swing[keep]
    bar = sole_values(x, y, phi, sub, sub.centres[depth], grow_sole, problem.cover, problem.cap)
    if keep is not None:  # (the obstacles dropped read the cap: far beyond it)
        full = np.full((len(x), len(t)), problem.cap)
        full[:, keep] = bar
        bar = full
    clear = swing_values(
        (ox, oy, parents.oh[pidx]),
        (x, y, phi),
        sub,
        sub.mids[depth],
        grow_swing,
        problem.cover,
        skip_above=0.0,  # (a step's safety counts only below 0)
    )
    safety = np.minimum(bar.min(axis=1, initial=np.inf), clear)
    if problem.body is not None:  # the trunk and legs between the feet (body_cover.py)
        stance_pose = (px, py, parents.h[pidx])
        body = body_values(problem, stance_pose, (ox, oy, parents.oh[pidx]), new, depth, keep)
        safety = np.minimum(safety, body)
        if depth == problem.depth + 1:  # the stance held: each foot's step in place on it
            for a, b in ((new, stance_pose), (stance_pose, new)):
                safety = np.minimum(safety, body_values(problem, a, b, b, depth, keep))
    return bar, safety


@dataclass(frozen=True)
class Result:
    """The best sequence found: ``commands`` (one per step, the terminal stop last),
    ``stances`` (the batch at each depth, the root first) and ``best`` (the index of the
    sequence in the last batch), plus whether a barrier pruned a cheaper partial sequence and
    whether the decay demoted a safe step anywhere in the search (a stance of tier
    :data:`SAFE`): if not, the search with the decay off (``gamma = 1``) is this one."""

    layers: tuple[tuple[Stances, Lattice], ...]
    best: int
    constrained: bool
    demoted: bool = True

    @property
    def final(self) -> Stances:
        return self.layers[-1][0]

    def path(self, index: int | None = None) -> tuple[list[int], list[Stances]]:
        """Per depth, the index of the chosen sequence's stance in that batch (root first)."""
        i = self.best if index is None else index
        out = []
        for stances, _ in reversed(self.layers):
            out.append(i)
            i = int(stances.parent[i])
        return out[::-1], [s for s, _ in self.layers]

    def commands(self, index: int | None = None) -> Lattice:
        """The chosen sequence's commands, first step first (the terminal stop last)."""
        idx, _ = self.path(index)
        picks = [
            lat.take(np.array([int(st.command[i])]))
            for (st, lat), i in zip(self.layers[1:], idx[1:], strict=True)
        ]
        return Lattice.concat(*picks)

    def stances(self, index: int | None = None) -> list[tuple[float, float, float]]:
        """The chosen sequence's stance poses ``(x, y, heading)`` after each step."""
        idx, layers = self.path(index)
        return [
            (float(s.x[i]), float(s.y[i]), float(s.h[i]))
            for s, i in zip(layers[1:], idx[1:], strict=True)
        ]


def _order(st: Stances, progress0: float) -> np.ndarray:
    return np.lexsort(st.score(progress0))


def _prune(
    problem: Problem,
    st: Stances,
    cx: np.ndarray,
    cy: np.ndarray,
    beam: int,
    ahead: np.ndarray | None,
) -> Stances:
    """The best ``beam`` of ``st`` (all of them if no more), one per state bin (``cx``, ``cy``
    (M,) the walking centres [m]), ranked as finished plans are: with ``ahead`` (M,) [m] (from
    :func:`advance`: the route field's detour at their walking centre and the cost of facing
    away from the path) as the cost to go, which a finished plan pays at its end
    (:func:`~controllers.navigation.search_data.beyond`, ``Problem.facing``). Without the detour
    a plan that walks back
    along the way round a wall ranks by its lost path progress alone until the last layer,
    and the beam has dropped it by then (the detour search then shuffled in place for good
    in front of a wall with a 20 cm wide way round in the field)."""
    order = np.lexsort(st.score(problem.progress0, ahead))
    if len(st) <= beam:
        return st.take(order)
    key = [
        np.floor((v / b)[order]).astype(np.int64)
        for v, b in zip((cx, cy, st.h, st.length), _BIN, strict=True)
    ]
    packed = (
        (key[0] & 0xFFFF)
        | ((key[1] & 0xFFFF) << 16)
        | ((key[2] & 0xFFF) << 32)
        | ((key[3] & 0xFF) << 44)
    )
    _, first = np.unique(packed, return_index=True)
    keep = order[np.sort(first)][:beam]
    return st.take(keep)


def beam_search(
    problem: Problem,
    start: Stances,
    side: Side,
    lattices: tuple[Lattice, Lattice],
    beam: int,
    extra: list[Lattice] | None = None,
) -> tuple[Result, Result | None]:
    """The best sequence of ``problem.depth`` commands from ``start`` (stance foot ``side``):
    the first step from ``lattices[0]``, the others from ``lattices[1]``, then a stop.

    ``extra``: explicit sequences evaluated too (:func:`evaluate`: ``extra[j]`` (S,) the
    commands of step ``j + 1``, ``depth + 1`` of them, the terminal stop last); an inadmissible
    command makes its sequence :data:`REFUSED`. Returns the beam's result and theirs (None
    without any).
    """
    fmap, w, lim = problem.fmap, problem.weights, problem.limits
    layers: list[tuple[Stances, Lattice]] = [(start, STOP)]
    parents, constrained, demoted, stance = start, False, False, side
    for depth in range(1, problem.depth + 2):
        last = depth == problem.depth + 1
        # no side step before the walker's first_side_step from standing
        first = problem.step_index + depth - 1 < lim.first_side_step
        if last:  # terminal: a step in place from every last stance (a stance it holds)
            lat = STOP
            ok = admissible(STOP, parents.length, lim, turns=parents.turns)[:, 0]
            pidx, cidx = np.arange(len(parents)), np.zeros(len(parents), int)
        else:
            lat = lattices[0] if depth == 1 else lattices[1]
            mask = admissible(lat, parents.length, lim, first=first, turns=parents.turns)
            pidx, cidx = np.nonzero(mask)
            ok = None
        moves = Moves.of(lat, fmap, w).terms[:, cidx]
        kids, cx, cy, ahead = advance(problem, parents, side, pidx, moves, depth, cidx, ok)
        demoted = demoted or bool(np.any(kids.tier == SAFE))
        if last:
            kids = hold_best(problem, kids, depth)
        elif not constrained and len(kids):
            total = kids.cost - (kids.progress - problem.progress0)
            free = kids.tier == DECAYING
            if free.any() and total.min() < total[free].min() - 1e-9:
                constrained = True
        side = other_side(side)
        if depth < problem.depth:
            kids = _prune(problem, kids, cx, cy, beam, ahead)
        layers.append((kids, lat))
        parents = kids
    best = int(_order(parents, problem.progress0)[0]) if len(parents) else -1
    result = Result(tuple(layers), best, constrained, demoted)
    if not extra or not len(extra[0]):
        return result, None
    return result, evaluate(problem, start, stance, extra)


def evaluate(problem: Problem, start: Stances, side: Side, sequences: list[Lattice]) -> Result:
    """Explicit sequences only (see :func:`beam_search`'s ``extra``;
    :func:`~controllers.navigation.search_sequences.evaluate_layers`): ``best`` is the best
    of them."""
    layers, best = evaluate_layers(problem, start, side, sequences)
    return Result(tuple(layers), best, False)


def evaluate_groups(
    problem: Problem, start: Stances, side: Side, groups: list[list[Lattice]]
) -> list[Result]:
    """:func:`evaluate` of each group of sequences (each by depth, as ``sequences``), all in
    one pass (the same floats as one pass per group: every row is computed on its own)."""
    sizes = [len(g[0]) for g in groups]
    total, depths = sum(sizes), len(groups[0])
    allc = Lattice(  # depth-major, the groups side by side at each depth
        *(
            np.concatenate([getattr(g[j], f) for j in range(depths) for g in groups])
            for f in ("dphi", "length", "side", "in_place")
        )
    )
    joined = [allc.rows(j * total, (j + 1) * total) for j in range(depths)]
    layers, _ = evaluate_layers(problem, start, side, joined)
    out, lo = [], 0
    for n in sizes:
        index = np.arange(n)  # (shared by the part's layers: read only)
        part = [layers[0]] + [
            (st.rows(lo, lo + n, index, parent=j > 0), lat.rows(lo, lo + n))
            for j, (st, lat) in enumerate(layers[1:])
        ]
        final = part[-1][0]
        out.append(Result(tuple(part), int(_order(final, problem.progress0)[0]), False))
        lo += n
    return out


def total_cost(st: Stances, progress0: float) -> np.ndarray:
    """(M,) the cost of finished sequences: stage costs less the progress made [m]."""
    return st.cost - (st.progress - progress0)


__all__ = [
    "NO_VIOLATION",
    "Problem",
    "Result",
    "Stances",
    "Weights",
    "advance",
    "beam_search",
    "evaluate",
    "evaluate_groups",
    "root",
    "total_cost",
]
