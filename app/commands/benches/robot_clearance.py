"""The whole-body clearance's cost on MuJoCo (``stepsafe bench robot``): 10 obstacles lining a
corridor the biped walks down, the clearance measured at every physics tick
(:class:`robot.clearance.WholeBodyClearance`), timed against the ``mj_step`` calls of the same
walk; and, for reference, every pair measured at every tick without the broad phase."""

from __future__ import annotations

import time

import numpy as np

from controllers.navigation.obstacles import ConstantVelocity, Ellipse, Obstacle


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


def clearance_cost(steps: int = 16, n: int = 10) -> dict:
    """Walk ``steps`` steps down :func:`corridor`; the clearance's wall time over mj_step's."""
    import mujoco

    from robot.biped import Biped

    obstacles = corridor(n)
    biped = Biped(obstacles=obstacles)
    biped.reset()
    biped.physics_wall = biped.clearance_wall = 0.0
    body = biped.clearance
    ticks = brute_wall = 0.0
    mins = []
    for _ in range(steps):
        body.start_swing()
        biped.command(0.0)
        while True:
            td = biped.tick()
            ticks += biped.physics_substeps
            start = time.perf_counter()
            mins.append(body.measure_all(biped.data.qpos, biped.time)[0])  # 1 tick in n_sub
            brute_wall += time.perf_counter() - start
            if td is not None or biped.fallen:
                break
        if biped.fallen:
            break
    physics = biped.physics_wall
    return {
        "obstacles": n,
        "robot_geoms": len(body.robot_geoms),
        "physics_ticks": int(ticks),
        "fallen": bool(biped.fallen),
        "clearance_over_mj_step": biped.clearance_wall / physics,
        "calls_per_tick": body.calls / ticks,
        "mj_step_us": 1e6 * physics / ticks,
        "clearance_us_per_tick": 1e6 * biped.clearance_wall / ticks,
        "all_pairs_over_mj_step": brute_wall * biped.physics_substeps / physics,
        "min_clearance_m": float(np.min(mins)),
        "steps": steps,
        "mujoco": mujoco.__version__,
    }
