"""``stepsafe bench planner``'s comparison section: ``decide`` in both planner modes against the
linearized MPC-DCBF baseline (:mod:`controllers.navigation.linear_mpc`), on the same situations.

Situations: a stance foot among K = 1, 10, 100 random elliptic obstacles near a sinusoidal path
(half of them with an obstacle right at the next step), static, or moving at 0.05-0.25 m/s
roughly towards the robot; every stance starts clear (the barrier disc outside every
obstacle). On each, the best of ``repeat`` timed calls (each from a fresh or reset planner,
so every repeat gives the same answer) of:

- ``decide`` with ``mode="paper"`` and with ``mode="horizon"`` (``horizon = N``; skipped, and
  reported as ``null``, while ``PlannerConfig`` has no ``mode`` field);
- the baseline of the same horizon N: cvxpy DPP + Clarabel (``mpc_cvxpy``) and the condensed
  QP through clarabel directly (``mpc_clarabel``), both linearized about the nominal straight
  rollout (what a first call has), and ``mpc_cvxpy_relinearized``: a second solve about the
  first's solution at the same stance (one more sequential-QP step, what a receding horizon
  with a previous plan has), on the situations where the first solve found a solution.

Every answer is measured on the footstep map (:func:`controllers.navigation.map_check.
check_on_map`): the planned footsteps (the committed sequence; one step for the paper mode)
rolled out, each sole's exact signed distance at its step's time and the true D-CBF condition
with ``h = dist - footprint radius``, ``gamma = 0.3``. Reported per method: median and p99
[us], ``unsafe_fraction`` (a sole overlaps or the D-CBF fails, over all situations),
``first_unsafe_fraction`` (the same for the committed first step only), ``collision_fraction``,
``dcbf_violation_fraction``, ``infeasible_fraction`` (no solution: infeasible or a solver
failure; the planner then applies a fallback, the baseline has no step) and the status counts;
per case the ratios baseline / horizon of the medians and p99s.
"""

from __future__ import annotations

import math
import time
from collections import Counter

KS = (1, 10, 100)
MOTIONS = ("static", "moving")
MPC_METHODS = ("mpc_cvxpy", "mpc_clarabel", "mpc_cvxpy_relinearized")


def horizon_available() -> bool:
    """Whether the planner has the horizon mode (``PlannerConfig.mode`` and ``.horizon``)."""
    from controllers.navigation.config import PlannerConfig

    fields = PlannerConfig.__dataclass_fields__
    return "mode" in fields and "horizon" in fields


def default_horizon() -> int:
    """The horizon planner's default N, or 4 (the issue's smallest) before it exists."""
    from controllers.navigation.config import PlannerConfig

    if horizon_available():
        default = PlannerConfig.__dataclass_fields__["horizon"].default
        if isinstance(default, int):
            return default
    return 4


def _situations(k: int, n: int, moving: bool, rng) -> list:
    """``n`` pairs ``(stance step, obstacles)`` with ``k`` obstacles each."""
    from controllers.navigation.distance import signed_distance
    from controllers.navigation.footstep_map import Footstep
    from controllers.navigation.linear_mpc_qp import MpcConfig
    from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle, Static
    from robot.identified import walker_map

    fmap, radius = walker_map(), MpcConfig().radius
    half = 0.75 * math.sqrt(k) + 1.0  # keeps the obstacle density about constant
    out = []
    while len(out) < n:
        step = Footstep(0.0, float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.5, 0.5)), "left")
        centres = rng.uniform(-half, half, (k, 2))
        centres[:, 0] += 0.6 * half  # most of them ahead of the robot
        if rng.uniform() < 0.5:  # half the situations have an obstacle right at the next step
            centres[0] = fmap.centre(fmap.next(step, 0.0)) + rng.uniform(-0.5, 0.5, 2)
        axes = rng.uniform(0.05, 0.3, (k, 2))
        yaw = rng.uniform(-3.0, 3.0, k)
        if signed_distance(step.position, centres, axes, yaw).min() - radius < 0.0:
            continue  # the stance must start clear
        obstacles = []
        for c, ab, psi in zip(centres, axes, yaw, strict=True):
            motion = Static()
            if moving:  # roughly towards the robot, up to ~0.7x its top speed (0.37 m/s)
                aim = math.atan2(step.y - c[1], step.x - c[0]) + rng.uniform(-0.8, 0.8)
                speed = rng.uniform(0.05, 0.25)
                motion = ConstantVelocity((speed * math.cos(aim), speed * math.sin(aim)))
            obstacles.append(Obstacle(Ellipse(tuple(c), tuple(ab), float(psi)), motion))
        out.append((step, tuple(obstacles)))
    return out


class _Tally:
    """Times and on-map outcomes of one method on one case."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self.checks: list = []  # MapCheck, or None without a plan
        self.first: list = []
        self.statuses: Counter = Counter()

    def add(self, seconds: float, status: str, check, first) -> None:
        self.times.append(seconds)
        self.statuses[str(status)] += 1
        self.checks.append(check)
        self.first.append(first)

    def summary(self) -> dict:
        import numpy as np

        t = np.asarray(self.times) * 1e6
        n = len(self.times)

        def share(pred) -> float:
            return sum(1 for c in self.checks if c is not None and pred(c)) / n

        no_plan = self.statuses["infeasible"] + self.statuses["solver_failure"]
        return {
            "median_us": float(np.median(t)),
            "p99_us": float(np.percentile(t, 99)),
            "unsafe_fraction": share(lambda c: c.unsafe),
            "first_unsafe_fraction": sum(1 for c in self.first if c is not None and c.unsafe) / n,
            "collision_fraction": share(lambda c: c.collides),
            "dcbf_violation_fraction": share(lambda c: c.dcbf_violated),
            "infeasible_fraction": no_plan / n,
            "statuses": dict(sorted(self.statuses.items())),
        }


def _case(situations, horizon: int, mpcs: dict, repeat: int) -> dict:
    """Every method on the situations of one (K, motion) case."""
    from controllers.navigation.config import PlannerConfig
    from controllers.navigation.limits import StepLimits
    from controllers.navigation.linear_mpc_qp import MpcConfig
    from controllers.navigation.map_check import MapCheck, check_on_map
    from controllers.navigation.paths import FunctionPath
    from controllers.navigation.planner import NavigationPlanner
    from controllers.results import Status
    from robot.identified import walker_map

    fmap, limits = walker_map(), StepLimits()
    path = FunctionPath("sine", amplitude=0.5, x_start=-50.0, x_end=50.0)
    cfg = MpcConfig(horizon=horizon)
    modes = {"paper": {}}
    if horizon_available():
        modes = {"paper": {"mode": "paper"}, "horizon": {"mode": "horizon", "horizon": horizon}}
    tallies = {name: _Tally() for name in (*modes, *MPC_METHODS)}

    def measure(step, obstacles, feet):
        full = check_on_map(
            obstacles, step, feet, 0.0, fmap.step_time, radius=cfg.radius, gamma=cfg.gamma
        )
        return full, MapCheck(full.sole[:1], full.dcbf[:1])

    def record(name, step, obstacles, plan, seconds):
        checks = (None, None)
        if plan.status == Status.OPTIMAL:
            checks = measure(step, obstacles, list(plan.footsteps))
        tallies[name].add(seconds, plan.status, *checks)

    def best_plan(mpc, step, reference=None):
        """Best of ``repeat`` calls from a reset planner (each makes the same plan)."""
        seconds = math.inf
        for _ in range(repeat):
            mpc.reset()
            plan = mpc.plan(step, 0.0, reference=reference)
            seconds = min(seconds, plan.solve_time)
        return plan, seconds

    for i, (step, obstacles) in enumerate(situations):
        for name, fields in modes.items():
            seconds = math.inf
            for r in range(repeat + (i == 0)):  # a fresh planner each time: the same decision
                planner = NavigationPlanner(
                    PlannerConfig(**fields),
                    footstep_map=fmap,
                    path=path,
                    obstacles=obstacles,
                    limits=limits,
                )
                t0 = time.perf_counter()
                dec = planner.decide(step, 0.0)
                if r or i:  # the very first call is a warm-up outside the timing
                    seconds = min(seconds, time.perf_counter() - t0)
            feet = list(dec.plan) if dec.plan else [dec.next_step]
            tallies[name].add(seconds, dec.status, *measure(step, obstacles, feet))
        for backend, mpc in mpcs.items():
            mpc.set_path(path)
            mpc.set_obstacles(obstacles)
            if i == 0:  # compile (cvxpy) and first solve outside the timing
                mpc.plan(step, 0.0)
            cold, seconds = best_plan(mpc, step)
            record(f"mpc_{backend}", step, obstacles, cold, seconds)
            if backend == "cvxpy" and cold.status == Status.OPTIMAL:
                warm, seconds = best_plan(mpc, step, cold.commands)
                record("mpc_cvxpy_relinearized", step, obstacles, warm, seconds)
    out = {name: t.summary() if t.times else None for name, t in tallies.items()}
    out.setdefault("horizon", None)
    for name in MPC_METHODS:
        if out[name] is None:
            continue
        base = out.get("horizon")
        out[name]["ratio_to_horizon"] = (
            None
            if base is None
            else {
                "median": out[name]["median_us"] / base["median_us"],
                "p99": out[name]["p99_us"] / base["p99_us"],
            }
        )
        out[name]["ratio_to_paper"] = out[name]["median_us"] / out["paper"]["median_us"]
    return out


def measure(situations_per_case: int, horizon: int, seed: int, repeat: int = 1) -> dict:
    """The section's result (see the module docstring); JSON-ready."""
    import numpy as np

    from controllers.navigation.linear_mpc import LinearMpcDcbf
    from controllers.navigation.linear_mpc_qp import MpcConfig
    from controllers.navigation.paths import FunctionPath
    from robot.identified import walker_map

    rng = np.random.default_rng(seed + 1)  # apart from the first section's scenes
    path = FunctionPath("line")
    mpcs = {
        backend: LinearMpcDcbf(
            footstep_map=walker_map(),
            path=path,
            config=MpcConfig(horizon=horizon),
            backend=backend,
        )
        for backend in ("cvxpy", "clarabel")
    }
    by: dict = {}
    for motion in MOTIONS:
        for k in KS:
            situations = _situations(k, situations_per_case, motion == "moving", rng)
            by[f"{motion}_k{k}"] = _case(situations, horizon, mpcs, repeat)
    ratios = [
        case["mpc_cvxpy"]["ratio_to_horizon"]["median"]
        for case in by.values()
        if case["mpc_cvxpy"]["ratio_to_horizon"] is not None
    ]
    return {
        "horizon": horizon,
        "horizon_mode_available": horizon_available(),
        "situations_per_case": situations_per_case,
        "repeat": repeat,
        "by_case": by,
        "targets": {
            "horizon_10x_faster_than_mpc_cvxpy": (min(ratios) >= 10.0) if ratios else None,
        },
    }


def report(section: dict) -> None:
    """Print the section's figures."""
    n, h = section["situations_per_case"], section["horizon"]
    print(
        f"\nplanner vs linearized MPC-DCBF baseline (N = {h}), {n} situations per case; "
        "on the footstep map"
    )
    if not section["horizon_mode_available"]:
        print("(horizon mode not in this build: its rows and the ratios to it are null)")
    head = f"{'case':<11} {'method':<23} {'median us':>10} {'p99 us':>10}"
    print(f"{head} {'unsafe':>7} {'first':>6} {'sole':>5} {'dcbf':>5} {'infeas':>7} {'x hor.':>7}")
    for case, row in section["by_case"].items():
        for name, r in row.items():
            if r is None:
                print(f"{case:<11} {name:<23} {'n/a':>10}")
                continue
            ratio = r.get("ratio_to_horizon")
            x = f"{ratio['median']:>7.1f}" if ratio else f"{'':>7}"
            print(
                f"{case:<11} {name:<23} {r['median_us']:>10.1f} {r['p99_us']:>10.1f} "
                f"{r['unsafe_fraction']:>7.0%} {r['first_unsafe_fraction']:>6.0%} "
                f"{r['collision_fraction']:>5.0%} {r['dcbf_violation_fraction']:>5.0%} "
                f"{r['infeasible_fraction']:>7.0%} {x}"
            )
    print(
        "unsafe: a sole overlaps (sole) or the true D-CBF fails (dcbf) on some planned step; "
        "first: on the committed step; infeas: no solution (the planner falls back)"
    )
    for name, ok in section["targets"].items():
        print(f"target {name}: {'n/a' if ok is None else 'met' if ok else 'NOT met'}")
