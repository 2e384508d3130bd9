"""The whole-body clearance's cost on MuJoCo (``stepsafe bench robot``).

The biped walks down a corridor of ``n`` obstacles (``corridor``: 10 lining the walk, every
physics tick within 9-20 cm of one, the worst case; ``scattered``: 10 placed 0.6-1.6 m off the
walk, as in most shipped scenes), the clearance measured at every physics tick
(:class:`robot.clearance.WholeBodyClearance`); its cost is the walk's physics loop minus the
``mj_step`` time of the same walk without obstacles run in lockstep with it (bit-identical
physics), as a ratio to the latter, so the machine's load cancels as far as it can (with no
obstacles the same difference is the measurement's noise floor). Reported
for the exact clearance (the default), for a 2 cm tolerance and for collisions only
(``tolerance = inf``), with the real-time factor of the whole walk and, for reference, every
pair measured at every tick. The cost takes each control tick's fastest of ``repeats`` walks
(the walks are deterministic); the other figures are medians. ``_floor`` measures what any
exact schedule pays where one pair is due at every tick (the corridor's stance foot).
"""

from __future__ import annotations

import math
import statistics
import time

from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle

VARIANTS = {"exact": 0.0, "tolerance_2cm": 0.02, "collisions_only": math.inf}
"""``WholeBodyClearance.tolerance`` of each reported variant [m]"""


def corridor(n: int = 10) -> list[Obstacle]:
    """``n`` obstacles either side of the x axis, 0.42-0.5 m off it, two of them moving."""
    out = []
    for i in range(n):
        side = 1.0 if i % 2 else -1.0
        x = 0.3 + 0.35 * (i // 2)
        motion = ConstantVelocity((0.0, 0.02 * side)) if i in (3, 6) else None
        e = Ellipse((x, side * (0.42 + 0.02 * (i % 3))), (0.18, 0.12), 0.3 * i)
        out.append(Obstacle(e, motion) if motion else Obstacle(e))
    return out


def scattered(n: int = 10) -> list[Obstacle]:
    """``n`` obstacles 0.6-1.6 m either side of the x axis (most ticks: none within 0.3 m)."""
    return [
        Obstacle(
            Ellipse(
                (0.2 + 0.3 * i, (1.0 if i % 2 else -1.0) * (0.8 + 0.2 * (i % 5))),
                (0.25, 0.15),
                0.4 * i,
            )
        )
        for i in range(n)
    ]


def _walk(obstacles: list[Obstacle], steps: int, tolerance: float, brute: bool) -> dict:
    """One walk of ``steps`` straight steps, in lockstep (control tick by control tick, so both
    see the same machine load) with the same biped without obstacles, whose physics is the same
    bit for bit; wall times [s] and counts. The clearance's cost is the measured walk's physics
    loop (``mj_step`` chunks, the schedule, the observations) minus the plain walk's
    ``mj_step``: every overhead it adds is in it."""
    import numpy as np

    from robot.biped import Biped

    biped, plain = Biped(obstacles=obstacles), Biped()
    for b in (biped, plain):
        b.reset()
        b.physics_wall = b.clearance_wall = 0.0
    body = biped.clearance
    if body is not None:
        body.tolerance = tolerance
    ticks, walk_wall, brute_wall, plain_wall, mins = 0, 0.0, 0.0, 0.0, []
    loop, bare = [], []  # per control tick: the measured walk's physics loop, the plain mj_step
    start = time.perf_counter()
    for _ in range(steps):
        if body is not None:
            body.start_swing()
        biped.command(0.0)
        plain.command(0.0)
        while True:
            before = biped.physics_wall + biped.clearance_wall
            td = biped.tick()
            loop.append(biped.physics_wall + biped.clearance_wall - before)
            before, t0 = plain.physics_wall, time.perf_counter()
            plain.tick()
            plain_wall += time.perf_counter() - t0
            bare.append(plain.physics_wall - before)
            ticks += biped.physics_substeps
            if brute and body is not None:  # 1 tick in n_sub, kept out of the walk's time
                t0 = time.perf_counter()
                mins.append(body.measure_all(biped.data.qpos, biped.time)[0])
                brute_wall += time.perf_counter() - t0
            if td is not None or biped.fallen:
                break
        if biped.fallen:
            break
    walk_wall = time.perf_counter() - start - brute_wall - plain_wall
    return {
        "ticks": ticks,
        "physics": plain.physics_wall,
        "clearance": biped.physics_wall + biped.clearance_wall - plain.physics_wall,
        "walk": walk_wall,
        "simulated": biped.time,
        "brute": brute_wall * biped.physics_substeps,
        "calls": body.calls if body is not None else 0,
        "refreshes": body.refreshes if body is not None else 0,
        "speed_violations": body.speed_violations if body is not None else 0,
        "geoms": 0 if body is None else len(body.robot_geoms),
        "measured_geoms": 0 if body is None else len(body.measured_geoms),
        "fallen": biped.fallen,
        "bit_identical": bool(np.array_equal(biped.data.qpos, plain.data.qpos)),
        "loop": np.array(loop),
        "bare": np.array(bare),
        "min": min(mins, default=math.inf),
    }


def _cost(rows: list[dict]) -> float:
    """The clearance's cost as a ratio to bare ``mj_step`` over walks that did the same work:
    each control tick's smallest time over the walks (a load spike only ever adds time), the
    measured loop's minus the plain one's, summed, over the plain one's sum."""
    import numpy as np

    n = min(len(r["loop"]) for r in rows)
    loop = np.min([r["loop"][:n] for r in rows], axis=0).sum()
    bare = np.min([r["bare"][:n] for r in rows], axis=0).sum()
    return float((loop - bare) / bare)


def _floor(states: int = 40, repeats: int = 5) -> float:
    """What any exact schedule costs where one pair is due at every physics tick (a stance foot
    beside an obstacle: the corridor's case), as a ratio to bare ``mj_step``: from each of
    ``states`` physics states of a walk, a control tick stepped one tick at a time with, at
    each, the robot's poses copied into the measuring model, one exact distance and a heap
    update (the least the broad phase does for a due pair), against the same control tick in
    one ``mj_step(nstep=)``; each state's fastest of ``repeats``, summed."""
    import heapq

    import mujoco
    import numpy as np

    from robot.biped import Biped

    biped = Biped(obstacles=corridor(10))
    biped.reset()
    body, m, d = biped.clearance, biped.model, biped.data
    n = biped.physics_substeps
    lo, hi = int(body.robot_geoms.min()), int(body.robot_geoms.max()) + 1
    pair = (int(body.obstacle_geoms[1]), int(body.measured_geoms[-1]))
    to_x, to_r = body.data.geom_xpos[lo:hi], body.data.geom_xmat[lo:hi]
    from_x, from_r = d.geom_xpos[lo:hi], d.geom_xmat[lo:hi]
    size = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_INTEGRATION)
    saved, scratch = [], mujoco.MjData(m)
    for k in range(states):
        biped.command(0.0)
        for _ in range(5 + k % 7):  # spread over the swing
            biped.tick()
        state = np.empty(size)
        mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        saved.append(state)
    one, chunk = 0.0, 0.0
    for state in saved:
        best_one = best_chunk = math.inf
        for _ in range(repeats):
            mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_INTEGRATION)
            due = [(0.0, 0)]
            start = time.perf_counter()
            for _ in range(n):
                mujoco.mj_step(m, d)
                np.copyto(to_x, from_x)
                np.copyto(to_r, from_r)
                value = mujoco.mj_geomDistance(body.model, body.data, *pair, 2.0, None)
                heapq.heappush(due, (value + heapq.heappop(due)[0], 0))
            best_one = min(best_one, time.perf_counter() - start)
            mujoco.mj_setState(m, scratch, state, mujoco.mjtState.mjSTATE_INTEGRATION)
            start = time.perf_counter()
            mujoco.mj_step(m, scratch, nstep=n)
            best_chunk = min(best_chunk, time.perf_counter() - start)
        one += best_one
        chunk += best_chunk
    return float((one - chunk) / chunk)


def clearance_cost(steps: int = 16, repeats: int = 3) -> dict:
    """The clearance's cost over bare ``mj_step`` (:func:`_cost` of ``repeats`` walks) and the
    walk's real-time factor, for 0 and 10 obstacles (both layouts) and every
    :data:`VARIANTS` tolerance (the rest: medians of ``repeats``)."""
    import mujoco

    def med(rows: list[dict], f) -> float:
        return statistics.median(f(r) for r in rows)

    out: dict = {"steps": steps, "repeats": repeats, "mujoco": mujoco.__version__}
    none = [_walk([], steps, 0.0, False) for _ in range(repeats)]
    out["no_obstacles"] = {  # two plain walks in lockstep: the difference is the noise floor
        "clearance_over_mj_step": _cost(none),
        "realtime_factor": med(none, lambda r: r["simulated"] / r["walk"]),
        "mj_step_us": med(none, lambda r: 1e6 * r["physics"] / r["ticks"]),
    }
    for layout, make in (("corridor", corridor), ("scattered", scattered)):
        obstacles = make(10)
        per = {}
        for name, tol in VARIANTS.items():
            rows = [_walk(obstacles, steps, tol, name == "exact") for _ in range(repeats)]
            per[name] = {
                "clearance_over_mj_step": _cost(rows),
                "calls_per_tick": med(rows, lambda r: r["calls"] / r["ticks"]),
                "refreshes_per_tick": med(rows, lambda r: r["refreshes"] / r["ticks"]),
                "speed_violations": max(r["speed_violations"] for r in rows),
                "realtime_factor": med(rows, lambda r: r["simulated"] / r["walk"]),
                "clearance_us_per_tick": med(rows, lambda r: 1e6 * r["clearance"] / r["ticks"]),
                "mj_step_us": med(rows, lambda r: 1e6 * r["physics"] / r["ticks"]),
            }
            if name == "exact":
                per["all_pairs_over_mj_step"] = med(rows, lambda r: r["brute"] / r["physics"])
                per["min_clearance_m"] = rows[0]["min"]
                per["robot_geoms"] = rows[0]["geoms"]
                per["measured_geoms"] = rows[0]["measured_geoms"]
                per["physics_ticks"] = rows[0]["ticks"]
                per["fallen"] = any(r["fallen"] for r in rows)
                per["bit_identical"] = all(r["bit_identical"] for r in rows)
        out[layout] = {"obstacles": len(obstacles), **per}
    out["one_pair_every_tick_over_mj_step"] = _floor()
    return out
