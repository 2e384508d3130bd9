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
the walker refuses.
:func:`beam_search` expands every stance by every admissible command of the depth's lattice
and keeps the best ``beam`` (by tier, then partial cost, then, among unsafe ones, the latest
violation; one per bin of centre, heading and length when it has to prune); the last stance is
followed by a step in place (the terminal condition: the plan ends in a stance it can hold).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from controllers.angles import wrap
from controllers.navigation.cover import sole_values, swing_values
from controllers.navigation.footstep_map import FootstepMap, Side, other_side
from controllers.navigation.lattice import STOP, Lattice, admissible, admissible_pairs
from controllers.navigation.search_data import (
    DECAYING,
    NO_VIOLATION,
    REFUSED,
    SAFE,
    UNSAFE,
    Problem,
    Stances,
    Weights,
    beyond,
    centre_of,
    concat_stances,
    hold_check,
    root,
)

_BIN = (0.03, 0.03, 0.05, 0.04)  # state bins: centre x, y [m], heading [rad], length [m]


def advance(
    problem: Problem,
    parents: Stances,
    side: Side,
    pidx: np.ndarray,
    cmds: Lattice,
    depth: int,
    ok: np.ndarray | None = None,
) -> Stances:
    """Each ``parents[pidx[c]]`` (stance foot ``side``) a step further with command ``c`` of
    ``cmds`` (C,) at depth ``depth`` (1 = the first step); ``ok`` (C,) bool marks the commands
    the walker takes (False: :data:`REFUSED`)."""
    fmap, w, t = problem.fmap, problem.weights, problem.table
    p = parents.take(pidx)
    swing = other_side(side)
    base = -fmap.step_width if side == "left" else fmap.step_width
    lateral = cmds.signed_side(swing)
    fwd = fmap.step_length + fmap.length_gain * (cmds.length - fmap.nominal_length)
    fwd = np.where(cmds.in_place, 0.0, fwd)
    phi = p.h + fmap.heading_gain * cmds.dphi + np.where(cmds.in_place, 0.0, fmap.heading_bias)
    oy_ = base + fmap.side_gain * np.where(cmds.in_place, 0.0, lateral)
    c, s = np.cos(phi), np.sin(phi)
    x = p.x + c * fwd - s * oy_
    y = p.y + s * fwd + c * oy_
    centre = centre_of(fmap, x, y, phi, swing)
    prog, err, path_heading = problem.path.project(centre, near=p.progress)
    psi = wrap(phi - (path_heading - np.arctan2(err, w.lookahead)))
    length = np.where(cmds.in_place, 0.0, cmds.length)
    stage = (
        w.track * (err * err + w.heading * psi * psi)
        + w.turn * np.abs(cmds.dphi)
        + w.side * lateral**2
        + w.length_change * (length - p.length) ** 2
    )
    if w.early > 0.0 and depth <= problem.depth:  # progress sooner is better (Weights)
        gain = prog - problem.progress0
        if problem.route is not None:
            gain = gain - w.detour * problem.route.detour(centre)
        stage = stage - w.early * gain
    if depth == problem.depth + 1 and w.detour > 0.0:
        stage = stage + w.detour * beyond(problem, centre, depth)
    bar = sole_values(
        x, y, phi, t, t.centres[depth], problem.grow_sole[depth], problem.cover, problem.cap
    )
    clear = swing_values(
        (p.ox, p.oy, p.oh), (x, y, phi), t, t.mids[depth], problem.grow_swing[depth], problem.cover
    )
    safety = np.minimum(bar.min(axis=1, initial=np.inf), clear)
    if problem.body is not None:  # the trunk and legs between the feet (body_cover.py)
        body = problem.body.values(
            (p.x, p.y),
            (p.ox, p.oy),
            (x, y),
            t,
            depth,
            problem.grow_sole[depth],
            problem.grow_swing[depth],
        )
        safety = np.minimum(safety, body)
    decays = np.all(bar >= (1.0 - problem.gamma) * p.other_bar, axis=1)
    tier = p.tier.copy()
    unsafe = safety < 0.0
    viol = np.where(unsafe & (p.viol == NO_VIOLATION), depth, p.viol)
    tier = np.where(
        unsafe, np.maximum(tier, UNSAFE), np.where(decays, tier, np.maximum(tier, SAFE))
    )
    if ok is not None:
        tier = np.where(ok, tier, REFUSED)
    return Stances(
        x=x,
        y=y,
        h=phi,
        ox=p.x,
        oy=p.y,
        oh=p.h,
        length=length,
        bar=bar,
        other_bar=p.bar,
        cost=p.cost + stage,
        progress=prog,
        tier=tier,
        viol=viol,
        worst=np.minimum(p.worst, safety),
        parent=pidx,
        command=np.arange(len(pidx)),
    )


@dataclass(frozen=True)
class Result:
    """The best sequence found: ``commands`` (one per step, the terminal stop last),
    ``stances`` (the batch at each depth, the root first) and ``best`` (the index of the
    sequence in the last batch), plus whether a barrier pruned a cheaper partial sequence."""

    layers: tuple[tuple[Stances, Lattice], ...]
    best: int
    constrained: bool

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


def _prune(st: Stances, fmap: FootstepMap, side: Side, beam: int, progress0: float) -> Stances:
    """The best ``beam`` of ``st`` (all of them if no more), one per state bin."""
    order = _order(st, progress0)
    if len(st) <= beam:
        return st.take(order)
    centre = centre_of(fmap, st.x, st.y, st.h, side)
    q = np.column_stack(
        (centre[:, 0] / _BIN[0], centre[:, 1] / _BIN[1], st.h / _BIN[2], st.length / _BIN[3])
    )
    key = np.floor(q[order]).astype(np.int64)
    packed = (
        (key[:, 0] & 0xFFFF)
        | ((key[:, 1] & 0xFFFF) << 16)
        | ((key[:, 2] & 0xFFF) << 32)
        | ((key[:, 3] & 0xFF) << 44)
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

    ``extra``: explicit sequences evaluated alongside in the same batches (``extra[j]`` (S,)
    the commands of step ``j + 1``, ``depth + 1`` of them, the terminal stop last); an
    inadmissible command makes its sequence :data:`REFUSED`. Returns the beam's result and theirs.
    """
    layers: list[tuple[Stances, Lattice]] = [(start, STOP)]
    parents, constrained = start, False
    n_extra = len(extra[0]) if extra else 0
    ride = start.take(np.zeros(n_extra, int))
    ride_layers: list[tuple[Stances, Lattice]] = [(start, STOP)]
    bad = np.zeros(n_extra, bool)
    for depth in range(1, problem.depth + 2):
        last = depth == problem.depth + 1
        # no side step before the walker's first_side_step from standing
        first = problem.step_index + depth - 1 < problem.limits.first_side_step
        if last:  # terminal: a step in place from every last stance (a stance it holds)
            lat = STOP
            ok_beam = admissible(STOP, parents.length, problem.limits)[:, 0]
            pidx, cidx = np.arange(len(parents)), np.zeros(len(parents), int)
        else:
            lat = lattices[0] if depth == 1 else lattices[1]
            mask = admissible(lat, parents.length, problem.limits, first=first)
            pidx, cidx = np.nonzero(mask)
            ok_beam = None
        cmds = lat.take(cidx)
        if n_extra:
            more = extra[depth - 1]  # type: ignore[index]
            bad |= ~admissible_pairs(more, ride.length, problem.limits, first=first)
            both = concat_stances(parents, ride)
            ok = np.concatenate((np.ones(len(cidx), bool) if ok_beam is None else ok_beam, ~bad))
            pidx_all = np.concatenate((pidx, len(parents) + np.arange(n_extra)))
            out = advance(problem, both, side, pidx_all, Lattice.concat(cmds, more), depth, ok=ok)
            kids = out.take(np.arange(len(cidx)))
            ride = out.take(len(cidx) + np.arange(n_extra))
            ride = replace(ride, parent=np.arange(n_extra) if depth > 1 else np.zeros(n_extra, int))
            ride_layers.append((replace(ride, command=np.arange(n_extra)), more))
        else:
            kids = advance(problem, parents, side, pidx, cmds, depth, ok=ok_beam)
        kids = replace(kids, command=cidx)
        if last:
            kids = hold_check(problem, kids, depth)
            if n_extra:
                ride = hold_check(problem, ride, depth)
                ride_layers[-1] = (replace(ride, command=np.arange(n_extra)), ride_layers[-1][1])
        if len(kids) and not last:
            total = kids.cost - (kids.progress - problem.progress0)
            free = kids.tier == DECAYING
            if free.any() and total.min() < total[free].min() - 1e-9:
                constrained = True
        side = other_side(side)
        if depth < problem.depth:
            kids = _prune(kids, problem.fmap, side, beam, problem.progress0)
        layers.append((kids, lat))
        parents = kids
    best = int(_order(parents, problem.progress0)[0]) if len(parents) else -1
    result = Result(tuple(layers), best, constrained)
    if not n_extra:
        return result, None
    ride_best = int(_order(ride, problem.progress0)[0])
    return result, Result(tuple(ride_layers), ride_best, False)


def evaluate(problem: Problem, start: Stances, side: Side, sequences: list[Lattice]) -> Result:
    """Explicit sequences only (see :func:`beam_search`'s ``extra``)."""
    _, out = beam_search(problem, start, side, (STOP, STOP), 0, extra=sequences)
    assert out is not None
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
    "root",
    "total_cost",
]
