"""The explicit plans the horizon planner checks besides its beam: the warm start, holding in
place, the lattice optimum's first command refined, and its backup.

Each is a sequence of ``n + 1`` commands (the horizon's ``n`` and the terminal step in place);
they are handed to :func:`controllers.navigation.search.beam_search` as lattices by depth.
"""

from __future__ import annotations

import numpy as np

from controllers.navigation.footstep_map import Side, other_side
from controllers.navigation.lattice import FINE, STOP, Lattice
from controllers.navigation.limits import StepLimits

REFINE = (5, 3)
"""The refinement grid: headings and lengths about the lattice optimum's first command."""


def known_candidates(
    plan: Lattice | None, n: int, escapes: list[Lattice] | None = None
) -> tuple[list[Lattice], dict[str, int]]:
    """Sequences known before the search (evaluated alongside it): the previous ``plan``
    shifted by one step and closed by a step in place (``"warm"``: for static obstacles again
    a safe plan, docs/fidelity.md), holding in place (``"hold"``) and the ``escapes``
    (:func:`escape_candidates`, ``"escape"`` the first of them). Returns them by depth and
    their rows by name."""
    rows: list[Lattice] = []
    names: dict[str, int] = {}
    if plan is not None and len(plan) == n + 1:
        names["warm"] = len(rows)
        rows.append(Lattice.concat(plan.take(np.arange(1, n + 1)), STOP))
    names["hold"] = len(rows)
    rows.append(Lattice.concat(*([STOP] * (n + 1))))
    if escapes:
        names["escape"] = len(rows)
        rows += escapes
    return by_depth(rows, n), names


def escape_candidates(
    limits: StepLimits, n: int, previous: float, dphi_max: float, swing: Side
) -> list[Lattice]:
    """Ways out of a moving obstacle's path, ``n`` steps each and a terminal step in place,
    from a stance after a step of length ``previous`` [m] whose next swing foot is ``swing``:
    side steps towards either side (slowing to a stop first, a side step of ``max_side`` each
    time that side's foot swings), turning away to either side by ``dphi_max`` [rad] for three
    steps and walking on at ``full_turn_length``, and backing off at ``min_length``, each
    length approached within the walker's length change (``StepLimits.reachable``). The
    beam's lattice holds these too, but its pruning ranks by path progress and keeps few that
    leave the path; a command the walker refuses from this stance makes its sequence refused
    when evaluated."""
    turn, walk = min(dphi_max, limits.max_turn), limits.full_turn_length
    out = []
    for toward in ("left", "right"):
        cmds, prev, foot = [], previous, swing
        for _ in range(n):
            if abs(prev) > 1e-12:  # slow to a stop first
                prev = limits.reachable(prev, 0.0)
                cmds.append((0.0, prev, 0.0, prev == 0.0))
            elif foot == toward:
                cmds.append((0.0, 0.0, limits.max_side, False))
            else:
                cmds.append((0.0, 0.0, 0.0, True))
            foot = other_side(foot)
        out.append(cmds)
    for sign in (1.0, -1.0):
        cmds, prev = [], previous
        for j in range(n):
            prev = limits.reachable(prev, walk)
            cmds.append((sign * turn if j < 3 else 0.0, prev, 0.0, False))
        out.append(cmds)
    cmds, prev = [], previous
    for _ in range(n):
        prev = limits.reachable(prev, limits.min_length)
        cmds.append((0.0, prev, 0.0, False))
    out.append(cmds)
    return [Lattice.concat(Lattice.of(c), STOP) for c in out]


def refinements(
    best: Lattice, n: int, fine: Lattice, limits: StepLimits, dphi_max: float
) -> tuple[list[Lattice], dict[str, int]]:
    """Sequences checked after the search: the lattice optimum ``best``'s first command
    refined (headings and lengths between its neighbours on the ``fine`` lattice, the rest of
    the plan fixed, within ``|dphi| <= dphi_max`` [rad]; each re-verified on the map by the
    search) and its backup (``"backup"``:
    the first command, then steps in place)."""
    rows: list[Lattice] = []
    first = best.take(np.array([0]))
    rest = best.take(np.arange(1, len(best)))
    dstep = float(np.diff(np.unique(fine.dphi)).min(initial=0.1))
    lstep = 0.5 * limits.max_length / FINE.forward
    for dd in np.linspace(-0.5, 0.5, REFINE[0]) * dstep:
        for dl in np.linspace(-0.5, 0.5, REFINE[1]) * lstep:
            if (dd == 0.0 and dl == 0.0) or (first.in_place[0] and dl != 0.0):
                continue
            ln = first.length + (0.0 if first.in_place[0] else dl)
            if abs(float(first.dphi[0]) + dd) > dphi_max + 1e-12:
                continue  # the planner's box (eq. 30's |dphi| <= dphi_max) holds too
            cmd = Lattice(first.dphi + dd, ln, first.side, first.in_place)
            rows.append(Lattice.concat(cmd, rest))
    names = {"backup": len(rows)}
    rows.append(Lattice.concat(first, *([STOP] * n)))
    return by_depth(rows, n), names


def by_depth(rows: list[Lattice], n: int) -> list[Lattice]:
    """``n + 1`` lattices, the ``j``-th holding step ``j`` of every row."""
    fields = ("dphi", "length", "side", "in_place")
    return [
        Lattice(*(np.array([getattr(r, f)[j] for r in rows]) for f in fields)) for j in range(n + 1)
    ]
