"""``stepsafe bench robot``: endurance, heading tracking, footstep-map error, speed and pushes.

Walks the closed-loop biped for ``--minutes`` simulated minutes under random heading changes in
[-0.3, 0.3] rad/step (fixed seed) and reports falls, the heading error at touchdown (RMS, max),
the footstep map's one-step prediction error (mean, p99, max), and speed: the real-time factor
of the whole robot stack and its cost as a ratio to bare ``mj_step`` measured in the same run
(a standing robot stepped with constant controls) and to the ``mj_step`` time inside the walk
itself (walking contacts cost more than standing ones, so both are reported).
Then it pushes the pelvis (0.2 s, ``data.xfrc_applied``) sideways and forwards with growing
impulses and reports the largest one survived in both directions of each axis.
``--tracker io`` runs all of it with the computed-torque mode (``Biped(tracker="io")``); bare
physics stays the standing servo robot, so the two trackers' ratios share one baseline.
"""

from __future__ import annotations

import argparse
import json
import math
import time

PUSH_IMPULSES = (4.0, 8.0, 12.0, 16.0, 20.0, 24.0, 28.0, 32.0)  # [N s]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--minutes", type=float, default=10.0, help="simulated minutes")
    parser.add_argument(
        "--seed", type=int, default=100, help="seed of the commands (identification uses 0-3)"
    )
    parser.add_argument("--no-push", action="store_true", help="skip the push test")
    parser.add_argument(
        "--tracker",
        choices=("servo", "io"),
        default="servo",
        help="low-level mode: position servos or computed torque (Biped(tracker=...))",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _endurance(minutes: float, seed: int, tracker: str = "servo") -> dict:
    """Walk under random commands; time the stack and, interleaved after every footstep, as
    many bare ``mj_step`` calls of a standing copy of the robot (so both see the same load)."""
    import mujoco
    import numpy as np

    from robot.biped import Biped
    from robot.identify import error_summary, prediction_errors

    biped = Biped(tracker=tracker)
    steps = max(4, round(minutes * 60.0 / biped.gait.config.step_time))
    dphis = np.random.default_rng(seed).uniform(-0.3, 0.3, steps)
    biped.reset()
    # Bare physics is always the standing servo robot, so both trackers share one baseline.
    standing = biped if tracker == "servo" else Biped()
    standing.reset()
    m, bare = standing.model, mujoco.MjData(standing.model)
    bare.qpos[:], bare.ctrl[:] = standing.data.qpos, standing.data.ctrl
    mujoco.mj_forward(m, bare)
    n_bare = round(biped.gait.config.step_time / m.opt.timestep)
    biped.physics_wall = 0.0
    tds, used, errors, falls = [biped.last_touchdown], [], [], 0
    wall = bare_wall = 0.0
    for dphi in dphis:
        start = time.perf_counter()
        td = biped.walk_step(float(dphi))
        wall += time.perf_counter() - start
        start = time.perf_counter()
        mujoco.mj_step(m, bare, nstep=n_bare)
        bare_wall += time.perf_counter() - start
        if td is None:  # count it, stand up again and carry on
            falls += 1
            biped.reset(biped.last_touchdown.x, biped.last_touchdown.y)
            tds, used = [biped.last_touchdown], []
            continue
        tds.append(td)
        used.append(dphi)
        errors.append(biped.stride.error)
    sim = biped.time if falls == 0 else steps * biped.gait.config.step_time
    heading = np.array(errors[4:])
    pred = prediction_errors(biped.footstep_map, tds[2:], np.array(used[2:]))
    return {
        "steps": int(steps),
        "simulated_s": float(sim),
        "falls": falls,
        "heading_error_rms_rad": float(np.sqrt(np.mean(heading**2))),
        "heading_error_max_rad": float(np.max(np.abs(heading))),
        "footstep_error_m": error_summary(pred),
        "footstep_error_bound_m": biped.footstep_map.error_bound,
        "stack_wall_s": wall,
        "physics_in_stack_wall_s": biped.physics_wall,
        # bare physics for the same simulated time, interleaved with the walk
        "bare_physics_wall_s": bare_wall * sim / (steps * n_bare * m.opt.timestep),
    }


def _survives(direction: tuple[float, float], impulse: float, tracker: str = "servo") -> bool:
    from robot.biped import Biped

    biped = Biped(tracker=tracker)
    biped.reset()
    for _ in range(6):
        biped.walk_step(0.0)
    # push in the middle of single support, 0.2 s long
    for _ in range(round((0.1 + 0.1) / biped.gait.config.control_dt)):
        biped.tick()
    force = impulse / 0.2
    heading = biped.last_touchdown.heading
    c, s = math.cos(heading), math.sin(heading)
    fx, fy = direction
    biped.push((force * (c * fx - s * fy), force * (s * fx + c * fy), 0.0), 0.2)
    for _ in range(12):
        if biped.walk_step(0.0) is None:
            return False
    return not biped.fallen


def _pushes(tracker: str = "servo") -> dict:
    out = {}
    for name, dirs in (("lateral", ((0.0, 1.0), (0.0, -1.0))), ("forward", ((1.0, 0.0),))):
        best = 0.0
        for impulse in PUSH_IMPULSES:
            if all(_survives(d, impulse, tracker) for d in dirs):
                best = impulse
            else:
                break
        out[f"{name}_survived_Ns"] = best
    return out


def run(args: argparse.Namespace) -> int:
    from controllers.errors import check

    check(args.minutes > 0, "--minutes", args.minutes, "must be > 0")
    result = _endurance(args.minutes, args.seed, args.tracker)
    result["tracker"] = args.tracker
    bare = result["bare_physics_wall_s"]
    result["realtime_factor"] = result["simulated_s"] / result["stack_wall_s"]
    result["bare_realtime_factor"] = result["simulated_s"] / bare
    result["stack_over_bare"] = result["stack_wall_s"] / bare
    # the same trajectory's own physics: mj_step timed inside the stack
    result["stack_over_own_physics"] = result["stack_wall_s"] / result["physics_in_stack_wall_s"]
    if not args.no_push:
        result["push"] = _pushes(args.tracker)
    if args.tracker == "servo":
        from app.commands.benches.robot_clearance import clearance_cost

        result["clearance"] = clearance_cost()
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    fe = result["footstep_error_m"]
    print(
        f"tracker {result['tracker']}: walked {result['simulated_s']:.0f} s "
        f"({result['steps']} steps): falls {result['falls']}"
    )
    print(
        f"heading error at touchdown: rms {result['heading_error_rms_rad']:.4f} rad, "
        f"max {result['heading_error_max_rad']:.4f} rad"
    )
    print(
        f"footstep map error: mean {1000 * fe['mean']:.1f} mm, p99 {1000 * fe['p99']:.1f} mm, "
        f"max {1000 * fe['max']:.1f} mm "
        f"(stored bound {1000 * result['footstep_error_bound_m']:.1f} mm)"
    )
    print(
        f"speed: stack {result['realtime_factor']:.1f}x real time, bare mj_step "
        f"{result['bare_realtime_factor']:.1f}x (standing); stack / bare = "
        f"{result['stack_over_bare']:.2f}, stack / its own mj_step time = "
        f"{result['stack_over_own_physics']:.2f}"
    )
    if "clearance" in result:
        c = result["clearance"]
        print(
            f"whole-body clearance ({c['obstacles']} obstacles x {c['robot_geoms']} geoms, every "
            f"physics tick): {100 * c['clearance_over_mj_step']:.0f} % of mj_step "
            f"({c['clearance_us_per_tick']:.1f} vs {c['mj_step_us']:.1f} us a tick, "
            f"{c['calls_per_tick']:.2f} mj_geomDistance calls a tick); every pair every tick "
            f"would cost {100 * c['all_pairs_over_mj_step']:.0f} %"
        )
    if "push" in result:
        p = result["push"]
        print(
            f"pushes (0.2 s at the pelvis): survives {p['lateral_survived_Ns']:.0f} N s sideways, "
            f"{p['forward_survived_Ns']:.0f} N s forward"
        )
    return 0
