"""Shared by the horizon planner's tests: walk a scene on the step model (the footstep map is
the plant) and check every sole and swing exactly, independently of the planner's cover."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from controllers.errors import ParameterError
from controllers.navigation.config import Decision, PlannerConfig
from controllers.navigation.footprint import sole_distance, swing_distance
from controllers.navigation.footstep_map import Footstep, FootstepMap, other_side
from controllers.navigation.limits import StepLimits
from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle
from controllers.navigation.paths import FunctionPath, PolylinePath
from controllers.navigation.planner import NavigationPlanner

FMAP = FootstepMap()
LIMITS = StepLimits()
START = Footstep(0.0, 0.1, 0.0, "left")


def person(x: float, y: float, vx: float, vy: float, r: float = 0.3) -> Obstacle:
    """A round pedestrian of radius ``r`` [m] at ``(x, y)`` walking at ``(vx, vy)`` [m/s]."""
    return Obstacle(Ellipse((x, y), (r, r)), ConstantVelocity((vx, vy)))


@dataclass
class Walk:
    """What a walk did: the touchdowns (the start first), the decisions, the smallest exact
    sole and swing clearances [m] and the commands the limits refused (should be none)."""

    steps: list[Footstep] = field(default_factory=list)
    decisions: list[Decision] = field(default_factory=list)
    sole: float = math.inf
    swing: float = math.inf
    refused: list[str] = field(default_factory=list)
    reached_end: bool = False
    first_contact: int | None = None  # the decision whose step first touched an obstacle

    @property
    def collided(self) -> bool:
        return self.sole < 0.0 or self.swing < 0.0

    def states(self) -> list[str]:
        return [str(d.state) for d in self.decisions]

    def two_cycles(self, tol: float = 1e-9) -> int:
        """Steps where ``dphi`` flips sign three times running (a +-+- oscillation)."""
        d = [x.dphi for x in self.decisions]
        n = 0
        for k in range(3, len(d)):
            w = d[k - 3 : k + 1]
            if all(abs(v) > tol for v in w) and all(w[i] * w[i + 1] < 0 for i in range(3)):
                n += 1
        return n

    def progress(self) -> float:
        return self.decisions[-1].progress - self.decisions[0].progress


def walk(
    obstacles: list[Obstacle],
    *,
    path: FunctionPath | PolylinePath | None = None,
    start: Footstep = START,
    steps: int = 80,
    config: PlannerConfig | None = None,
    fmap: FootstepMap = FMAP,
) -> Walk:
    """Run the horizon planner on the map for ``steps`` touchdowns (or to the path's end)."""
    path = path or FunctionPath("line", x_end=8.0)
    planner = NavigationPlanner(
        config or PlannerConfig(),
        footstep_map=fmap,
        path=path,
        obstacles=obstacles,
        limits=LIMITS,
    )
    out = Walk(steps=[start])
    step, t = start, 0.0
    other = fmap.next(start, 0.0, stop=True)  # the other foot stands beside the first
    prev_len, index = 0.0, 0  # the step's index from standing (StepLimits.first_side_step)
    turns: list[float] = []  # the commanded turns, latest first (StepLimits.settle_steps)
    for o in obstacles:
        out.sole = min(out.sole, sole_distance(o, start, 0.0), sole_distance(o, other, 0.0))
    for _ in range(steps):
        dec = planner.decide(step, t)
        out.decisions.append(dec)
        if dec.reached_end:
            out.reached_end = True
            break
        length = 0.0 if dec.stop else (fmap.nominal_length if dec.length is None else dec.length)
        try:
            LIMITS.check(
                dec.dphi, length, dec.side, other_side(step.side), prev_len, step=index, turns=turns
            )
        except ParameterError as err:  # recorded: the test fails on it
            out.refused.append(str(err))
        if dec.stop:
            nxt = fmap.turn_in_place(step, dec.dphi)
        else:
            nxt = fmap.next(step, dec.dphi, length=dec.length, side=dec.side)
        assert np.allclose(
            (nxt.x, nxt.y, nxt.heading), (dec.next_step.x, dec.next_step.y, dec.next_step.heading)
        )
        t1 = t + fmap.step_time
        for o in obstacles:
            out.swing = min(out.swing, swing_distance(o, other, nxt, t, t1))
            # the new sole at its touchdown and until it lifts, the stance one until then
            for when in (t1, t1 + fmap.step_time):
                out.sole = min(out.sole, sole_distance(o, nxt, when))
            out.sole = min(out.sole, sole_distance(o, step, t1))
        if out.first_contact is None and out.collided:
            out.first_contact = len(out.decisions) - 1
        other, step, t = step, nxt, t1
        prev_len, index = length, index + 1
        turns.insert(0, dec.dphi)
        out.steps.append(step)
    return out
