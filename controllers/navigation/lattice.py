"""The receding-horizon planner's input lattice: step commands ``(dphi, length, side,
in_place)`` on a grid within the walker's :class:`~controllers.navigation.limits.StepLimits`.

A command is a heading change ``dphi`` [rad], a step length [m] (negative: a short step back),
a side offset [m] of the landing foot and whether the step is in place (length 0, the foot
lands beside the stance foot, turning by ``dphi``: ``FootstepMap.turn_in_place``). The side
offset is stored as a magnitude ``>= 0`` and applied towards the swing foot (left positive, so
``-side`` when the right foot swings): the legs never cross.

:func:`build_lattice` gives every command of a grid that the limits accept after *some*
previous step (the static rules: length range, turn limit at that length, side limits); what
depends on the stance (the length change from the previous step, no side step after a long
one, the settle rule on the turns before, none on the first steps) is the mask
:func:`admissible`, vectorized over stances. Together they accept exactly what
:meth:`StepLimits.check` accepts (``tests/test_lattice.py`` checks every pair).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.errors import check
from controllers.navigation.limits import StepLimits

_TOL = 1e-9  # the tolerance StepLimits.check grants every limit


@dataclass(frozen=True)
class Lattice:
    """Step commands, (L,) arrays each.

    Attributes:
        dphi: heading change [rad].
        length: step length [m] (0 for in-place steps).
        side: side offset magnitude [m] (``>= 0``; applied towards the swing foot).
        in_place: step in place (turning by ``dphi``).
    """

    dphi: np.ndarray
    length: np.ndarray
    side: np.ndarray
    in_place: np.ndarray

    def __len__(self) -> int:
        return len(self.dphi)

    def signed_side(self, swing: str) -> np.ndarray:
        """(L,) side offset [m] towards the ``swing`` foot (left positive)."""
        return self.side if swing == "left" else -self.side

    def rows(self, lo: int, hi: int) -> Lattice:
        """The commands ``lo:hi`` (views)."""
        return Lattice(self.dphi[lo:hi], self.length[lo:hi], self.side[lo:hi], self.in_place[lo:hi])

    def take(self, index: np.ndarray) -> Lattice:
        """The commands at ``index`` (any integer array)."""
        return Lattice(self.dphi[index], self.length[index], self.side[index], self.in_place[index])

    def static_mask(self, limits: StepLimits, first: bool) -> np.ndarray:
        """:func:`static_ok`, kept per ``(limits, first)`` (a lattice is built once)."""
        cache = self.__dict__.setdefault("_static", {})
        out = cache.get((limits, first))
        if out is None:
            out = cache[(limits, first)] = static_ok(self, limits, first=first)
        return out

    @staticmethod
    def of(commands: list[tuple[float, float, float, bool]]) -> Lattice:
        """A lattice from ``(dphi, length, side magnitude, in_place)`` tuples."""
        if not commands:
            z = np.zeros(0)
            return Lattice(z, z, z, np.zeros(0, bool))
        d, ln, s, p = zip(*commands, strict=True)
        return Lattice(
            np.array(d, float), np.array(ln, float), np.array(s, float), np.array(p, bool)
        )

    @staticmethod
    def concat(*parts: Lattice) -> Lattice:
        return Lattice(*(np.concatenate([getattr(p, f) for p in parts]) for f in _FIELDS))


_FIELDS = ("dphi", "length", "side", "in_place")


@dataclass(frozen=True)
class LatticeSpec:
    """How fine a lattice is.

    Attributes:
        turns: heading changes per step length (odd: 0 included), spread over the turn limit.
        forward: forward step lengths, evenly up to ``max_length`` [-].
        backward: backward step lengths, evenly down to ``min_length`` [-].
        sides: side offsets (0 included), evenly up to ``max_side`` [-].
        in_place_turns: in-place turns (odd: 0 included).
    """

    turns: int
    forward: int
    backward: int
    sides: int
    in_place_turns: int

    def __post_init__(self) -> None:
        for name in ("turns", "in_place_turns"):
            n = getattr(self, name)
            check(n >= 1 and n % 2 == 1, f"LatticeSpec.{name}", n, "must be odd and >= 1")
        for name in ("forward", "backward", "sides"):
            n = getattr(self, name)
            check(n >= 0, f"LatticeSpec.{name}", n, "must be >= 0")


FINE = LatticeSpec(turns=9, forward=8, backward=2, sides=3, in_place_turns=9)
"""The first step's lattice (~250 commands with the shipped biped's limits)."""
COARSE = LatticeSpec(turns=5, forward=3, backward=1, sides=2, in_place_turns=3)
"""The later steps' lattice (~33 commands)."""


def build_lattice(limits: StepLimits, dphi_max: float, spec: LatticeSpec) -> Lattice:
    """Every command of the ``spec`` grid within ``limits`` and ``|dphi| <= dphi_max`` [rad].

    Forward lengths are :func:`forward_lengths`, backward ones ``min_length * i / backward``;
    at each length the turns spread evenly over ``min(dphi_max, turn_limit(length))`` and the
    side offsets over ``[0, max_side]`` where ``|length| <= side_length`` (none elsewhere), on
    straight steps only.
    In-place steps turn over ``[-dphi_max, dphi_max]`` (at most ``max_turn``).
    """
    check(math.isfinite(dphi_max) and dphi_max > 0, "dphi_max", dphi_max, "must be > 0")
    lengths = forward_lengths(limits, spec.forward)
    if limits.min_length < 0:
        lengths += [limits.min_length * i / spec.backward for i in range(1, spec.backward + 1)]
    cmds: list[tuple[float, float, float, bool]] = []
    for length in lengths:
        turn = min(dphi_max, limits.turn_limit(length))
        sides = [0.0]
        if spec.sides > 1 and abs(length) <= limits.side_length + _TOL:
            sides = [limits.max_side * i / (spec.sides - 1) for i in range(spec.sides)]
        for dphi in _spread(turn, spec.turns):
            # side steps straight only: on the MuJoCo biped a side step with a turn, then a
            # long turning step, fell (crowd, step 15) though each was within the limits
            cmds += [(dphi, length, s, False) for s in sides if s == 0.0 or dphi == 0.0]
    turn = min(dphi_max, limits.max_turn)
    cmds += [(dphi, 0.0, 0.0, True) for dphi in _spread(turn, spec.in_place_turns)]
    return Lattice.of(cmds)


def forward_lengths(limits: StepLimits, n: int) -> list[float]:
    """``n`` forward step lengths [m], increasing: a chain down from ``max_length`` in steps of
    a little less than ``max_length_change`` (so that a robot at full length can slow to a
    length it may stop from: every plan ends in a step in place), then the midpoints of the
    widest gaps (0 included as an end)."""
    if n <= 0:
        return []
    d = 0.95 * min(limits.max_length_change, limits.restart_change)
    out = [limits.max_length]
    while len(out) < n and out[-1] - d > 0.5 * d:
        out.append(out[-1] - d)
    while len(out) < n:
        ends = sorted([0.0, *out])
        gaps = np.diff(ends)
        i = int(np.argmax(gaps))
        out.append(0.5 * (ends[i] + ends[i + 1]))
    return sorted(out)


def _spread(turn: float, n: int) -> list[float]:
    """``n`` values evenly over ``[-turn, turn]``, 0 exactly in the middle."""
    if n == 1:
        return [0.0]
    half = n // 2
    return [turn * i / half for i in range(-half, half + 1)]


STOP = Lattice.of([(0.0, 0.0, 0.0, True)])
"""Step in place holding the heading (the horizon's terminal step, the blocked hold)."""


def admissible(
    lattice: Lattice,
    previous: np.ndarray,
    limits: StepLimits,
    *,
    first: bool = False,
    turns: np.ndarray | None = None,
) -> np.ndarray:
    """(M, L) bool: which commands the walker takes after a step of length ``previous`` (M,)
    [m] (0 after an in-place step; ``first``: the first step from standing, no side step);
    ``turns`` (M, S): the commanded ``dphi`` [rad] of the steps before, most recent first
    (``settle_steps`` of them count; None: straight ones).

    The rules of :meth:`StepLimits.check` on the previous step (:func:`transition_ok`). The
    static rules hold for every command of :func:`build_lattice`; they are checked here
    too, so a hand-made lattice (a refinement) is masked the same way.
    """
    prev = np.asarray(previous, dtype=float)[:, None]
    ok = transition_ok(lattice.length[None, :], lattice.side[None, :], prev, limits)
    if turns is not None:
        ok &= settled(lattice.length[None, :], _worst(turns, limits)[:, None], limits)
    return ok & lattice.static_mask(limits, first)[None, :]


def admissible_pairs(
    lattice: Lattice,
    previous: np.ndarray,
    limits: StepLimits,
    *,
    first: bool = False,
    turns: np.ndarray | None = None,
) -> np.ndarray:
    """(L,) bool: command ``c`` after a step of length ``previous[c]`` and the turns
    ``turns[c]`` ((L, S) or None) (the diagonal of :func:`admissible`)."""
    prev = np.asarray(previous, dtype=float)
    ok = transition_ok(lattice.length, lattice.side, prev, limits)
    if turns is not None:
        ok &= settled(lattice.length, _worst(turns, limits), limits)
    return ok & static_ok(lattice, limits, first=first)


def settled(length: np.ndarray, worst: np.ndarray, limits: StepLimits) -> np.ndarray:
    """Whether a step of ``length`` [m] may follow turns whose largest magnitude over the
    last ``settle_steps`` is ``worst`` [rad] (broadcast): the turn limit at that length
    covers them (:meth:`StepLimits.check`)."""
    return worst <= limits.turn_limits(length) + _TOL


def _worst(turns: np.ndarray, limits: StepLimits) -> np.ndarray:
    """(M,) the largest ``|dphi|`` of each row's last ``settle_steps`` turns ((M, S))."""
    recent = np.abs(np.asarray(turns, dtype=float))[:, : limits.settle_steps]
    return recent.max(axis=1) if recent.shape[1] else np.zeros(len(recent))


def transition_ok(
    length: np.ndarray, side: np.ndarray, previous: np.ndarray, limits: StepLimits
) -> np.ndarray:
    """Whether a step of ``length`` [m] and side offset ``side`` [m] may follow one of
    ``previous`` [m] (broadcast): :func:`length_change_ok`, and a side step only after a step
    of ``|previous| <= side_length``."""
    calm = (np.abs(side) <= _TOL) | (np.abs(previous) <= limits.side_length + _TOL)
    return length_change_ok(length, previous, limits) & calm


def length_change_ok(length: np.ndarray, previous: np.ndarray, limits: StepLimits) -> np.ndarray:
    """Whether a step of ``length`` [m] may follow one of ``previous`` [m] (broadcast)."""
    restart = (np.abs(previous) <= _TOL) | (np.abs(length) <= _TOL)
    allowed = np.where(
        restart, max(limits.max_length_change, limits.restart_change), limits.max_length_change
    )
    return np.abs(length - previous) <= allowed + _TOL


def static_ok(lattice: Lattice, limits: StepLimits, *, first: bool = False) -> np.ndarray:
    """(L,) bool: the rules of :meth:`StepLimits.check` that do not depend on the previous
    step (length range, turn limit, side limits; ``first``: no side step, before the walker's
    ``first_side_step``)."""
    length, side = lattice.length, lattice.side
    turn = limits.turn_limits(length)
    ok = (limits.min_length - _TOL <= length) & (length <= limits.max_length + _TOL)
    ok &= np.abs(lattice.dphi) <= turn + _TOL
    ok &= (side >= -_TOL) & (side <= limits.max_side + _TOL)
    ok &= (side <= _TOL) | (np.abs(length) <= limits.side_length + _TOL)
    ok &= (side <= _TOL) | (np.abs(lattice.dphi) <= limits.side_turn + _TOL)
    if first:
        ok &= side <= _TOL
    return ok
