"""The explicit plans the horizon planner checks besides its beam: the warm start, holding in
place, the lattice optimum's first command refined, and its backup.

Each is a sequence of ``n + 1`` commands (the horizon's ``n`` and the terminal step in place);
they are handed to :func:`controllers.navigation.search.beam_search` as lattices by depth.
"""

from __future__ import annotations

import numpy as np

from controllers.navigation.lattice import FINE, STOP, Lattice
from controllers.navigation.limits import StepLimits

REFINE = (5, 3)
"""The refinement grid: headings and lengths about the lattice optimum's first command."""


def known_candidates(plan: Lattice | None, n: int) -> tuple[list[Lattice], dict[str, int]]:
    """Sequences known before the search (evaluated alongside it): the previous ``plan``
    shifted by one step and closed by a step in place (``"warm"``: for static obstacles again
    a safe plan, docs/fidelity.md), and holding in place (``"hold"``). Returns them by depth
    and their rows by name."""
    rows: list[Lattice] = []
    names: dict[str, int] = {}
    if plan is not None and len(plan) == n + 1:
        names["warm"] = len(rows)
        rows.append(Lattice.concat(plan.take(np.arange(1, n + 1)), STOP))
    names["hold"] = len(rows)
    rows.append(Lattice.concat(*([STOP] * (n + 1))))
    return by_depth(rows, n), names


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
