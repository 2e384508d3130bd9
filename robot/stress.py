"""Adversarial in-limit command sequences on the MuJoCo biped: falls and one-step map errors.

The identification's random and sustained runs (:mod:`robot.step_map`) sample the command box
evenly; a planner does not. It holds side steps on one foot while it turns, spins in place and
restarts, stops and reverses, and sits on the ends of the ranges. Each run here walks one such
pattern (:data:`PATTERNS`) for ``steps`` steps from standing, every command projected onto the
walker's published limits (:func:`nearest_legal`) and then checked by the walker itself:

- ``crab``: one length up to ``side_length`` held, a turn of 0.05 rad to ``side_turn`` held
  (its sign flips on 10 % of the steps), ``max_side`` outward on every swing of one foot;
- ``spin``: 3-11 turns in place at ``max_turn`` one way, then 2-5 steps at up to
  ``restart_change`` with random turns, repeated;
- ``stop_go``: each step's length one of the range's ends, half of it, 0 or
  ``restart_change``, a uniform turn, ``max_side`` on half the steps;
- ``extremes``: each step's turn, length and side from their ends, halves and 0; 10 % in
  place.

``python -m robot.stress [--runs 3000] [--first 0] [--steps 60] [--workers 2]`` prints the
falls (seed, pattern, step) and the map errors' p99, maximum and count above the shipped
bound, per pattern, as JSON. With an earlier version of these patterns session 8 measured 3
falls in 3,000 runs with ``side_length`` 0.10 m and 0 in 3,000 fresh ones with 0.08 m
(``StepLimits.side_length``; README, robot section).
"""

from __future__ import annotations

import argparse
import json
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from controllers.navigation.footstep_map import Side
from controllers.navigation.limits import StepLimits
from robot.biped import Biped

PATTERNS = ("crab", "spin", "stop_go", "extremes")
"""The command patterns; run ``seed`` walks ``PATTERNS[seed % 4]``."""


def nearest_legal(
    lim: StepLimits,
    dphi: float,
    length: float,
    side: float,
    *,
    swing: Side,
    previous: float,
    step: int,
    turns: list[float],
) -> tuple[float, float, float]:
    """The command ``(dphi [rad], length [m], side [m])`` nearest the wish that
    ``lim.check`` accepts for the step whose swing foot is ``swing`` after one of
    ``previous`` [m], ``step`` steps from standing, after ``turns`` (most recent first):
    the length moved towards the previous one and capped by the settle rule, then the turn
    clipped to the length's limit, then the side step clipped outwards, or dropped where a
    rule forbids one (its turn then clipped to ``side_turn``)."""
    length = lim.reachable(previous, min(max(length, lim.min_length), lim.max_length))
    length = min(length, lim.longest_after(turns))
    bound = lim.turn_limit(length)
    dphi = min(max(dphi, -bound), bound)
    outward = 1.0 if swing == "left" else -1.0
    side = outward * min(max(side * outward, 0.0), lim.max_side)
    if not lim.side_allowed(length, previous, step):
        side = 0.0
    if side:
        dphi = min(max(dphi, -lim.side_turn), lim.side_turn)
    return float(dphi), float(length), float(side)


class _Pattern:
    """The wished command of each step of one run (before :func:`nearest_legal`)."""

    def __init__(self, name: str, rng: np.random.Generator, lim: StepLimits) -> None:
        self.name, self.rng, self.lim = name, rng, lim
        self.length = rng.uniform(0.0, lim.side_length)
        self.turn = rng.choice((-1.0, 1.0)) * rng.uniform(0.05, lim.side_turn)
        self.crab_foot = "left" if rng.uniform() < 0.5 else "right"
        self.phase, self.spins, self.way = 0, int(rng.integers(3, 12)), rng.choice((-1.0, 1.0))
        self.walks = int(rng.integers(2, 6))

    def wish(self, swing: Side) -> tuple[float, float, float, bool]:
        """``(dphi, length, side, in_place)`` for the next step (side: outward magnitude)."""
        rng, lim = self.rng, self.lim
        if self.name == "crab":
            if rng.uniform() < 0.1:
                self.turn = -self.turn
            side = lim.max_side if swing == self.crab_foot else 0.0
            return self.turn, self.length, side, False
        if self.name == "spin":
            self.phase += 1
            if self.phase > self.spins + self.walks:
                self.phase, self.way = 1, rng.choice((-1.0, 1.0))
                self.spins, self.walks = int(rng.integers(3, 12)), int(rng.integers(2, 6))
            if self.phase <= self.spins:
                return self.way * lim.max_turn, 0.0, 0.0, True
            return self.way * rng.uniform(0.0, lim.max_turn), lim.restart_change, 0.0, False
        if self.name == "stop_go":
            lengths = (lim.min_length, lim.min_length / 2, 0.0, lim.max_length / 2)
            lengths += (lim.restart_change, lim.max_length)
            side = lim.max_side if rng.uniform() < 0.5 else 0.0
            return rng.uniform(-lim.max_turn, lim.max_turn), rng.choice(lengths), side, False
        turns = (-lim.max_turn, -lim.max_turn / 2, 0.0, lim.max_turn / 2, lim.max_turn)
        lengths = (lim.min_length, 0.0, lim.side_length / 2, lim.side_length, lim.max_length)
        sides = (0.0, lim.max_side / 2, lim.max_side)
        in_place = rng.uniform() < 0.1
        return rng.choice(turns), rng.choice(lengths), rng.choice(sides), in_place


def stress_run(seed: int, steps: int = 60, biped: Biped | None = None) -> dict:
    """One run of ``PATTERNS[seed % 4]`` from standing: ``fell`` (the step the robot fell
    at, or None), ``errors`` (one-step map errors [m] of the steps walked) and ``commands``
    (``(dphi, length, side, in_place)`` of each step sent)."""
    biped = Biped() if biped is None else biped
    biped.reset()
    lim, fmap = biped.limits, biped.footstep_map
    rng = np.random.default_rng(seed)
    pattern = _Pattern(PATTERNS[seed % len(PATTERNS)], rng, lim)
    errors, commands = [], []
    for _ in range(steps):
        base = biped.gait.steps[biped.gait.k]
        swing: Side = "right" if base.side == "left" else "left"
        dphi, length, side, in_place = pattern.wish(swing)
        if in_place and abs(base.length) > lim.restart_change:
            in_place = False  # slow down first
        dphi, length, side = nearest_legal(
            lim,
            float(dphi),
            0.0 if in_place else float(length),
            float(side) * (1.0 if swing == "left" else -1.0),
            swing=swing,
            previous=base.length,
            step=biped.gait.k,
            turns=biped.commanded_turns(),
        )
        in_place = in_place and length == 0.0
        before = biped.last_touchdown.footstep
        predicted = fmap.next(before, dphi, length=length, side=side).position
        commands.append((dphi, length, side, in_place))
        td = biped.walk_step(
            dphi, length=None if in_place else length, side=side, in_place=in_place
        )
        if td is None:
            return {
                "seed": seed,
                "pattern": pattern.name,
                "fell": len(commands) - 1,
                "errors": errors,
                "commands": commands,
            }
        errors.append(float(np.hypot(*(td.footstep.position - predicted))))
    return {
        "seed": seed,
        "pattern": pattern.name,
        "fell": None,
        "errors": errors,
        "commands": commands,
    }


def _chunk(seeds: list[int], steps: int) -> list[dict]:
    biped = Biped()
    return [stress_run(s, steps, biped) for s in seeds]


def stress(first: int, runs: int, steps: int, workers: int) -> dict:
    """:func:`stress_run` of seeds ``first .. first + runs - 1`` on ``workers`` processes:
    falls and error summary [m] per pattern and over all, with the shipped bound."""
    seeds = list(range(first, first + runs))
    parts = [seeds[i::workers] for i in range(workers)]
    with ProcessPoolExecutor(workers) as pool:
        results = [r for part in pool.map(_chunk, parts, [steps] * workers) for r in part]
    bound = Biped().footstep_map.error_bound
    out: dict = {"first": first, "runs": runs, "steps": steps, "error_bound": bound}
    for name in (*PATTERNS, "all"):
        rows = [r for r in results if name in ("all", r["pattern"])]
        errors = np.concatenate([r["errors"] for r in rows]) if rows else np.zeros(0)
        out[name] = {
            "runs": len(rows),
            "steps": int(errors.size),
            "falls": [[r["seed"], r["fell"]] for r in rows if r["fell"] is not None],
            "error_p99_m": float(np.percentile(errors, 99)) if errors.size else math.nan,
            "error_max_m": float(errors.max()) if errors.size else math.nan,
            "above_bound": int(np.sum(errors > bound)),
        }
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m robot.stress", description=__doc__)
    parser.add_argument("--runs", type=int, default=3000, help="runs (seeds)")
    parser.add_argument("--first", type=int, default=0, help="first seed")
    parser.add_argument("--steps", type=int, default=60, help="steps per run")
    parser.add_argument("--workers", type=int, default=2, help="processes")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.steps < 1 or not 1 <= args.workers <= 64 or args.first < 0:
        parser.error(
            f"need --runs >= 1, --steps >= 1, --workers in [1, 64] and --first >= 0 (got "
            f"{args.runs}, {args.steps}, {args.workers}, {args.first})"
        )
    print(json.dumps(stress(args.first, args.runs, args.steps, args.workers), indent=2))


if __name__ == "__main__":  # pragma: no cover
    main()
