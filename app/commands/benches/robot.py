"""``stepsafe bench robot``: endurance, heading tracking, footstep-map error, speed and pushes.

Walks the closed-loop biped for ``--minutes`` simulated minutes under random step commands
``(dphi, l, s)`` within the limits it publishes (robot.step_map.random_step_commands: stops,
both ends of the length range, reversals, side steps; fixed seed) and reports falls, the heading
error at touchdown (RMS, max), the footstep map's one-step prediction error (mean, p99, max) per
input region and how many steps exceeded the stored bound, the forward speed walked (over two
steps), and speed: the real-time factor of the whole robot stack and its cost as a ratio to bare
``mj_step`` measured in the same run (a standing robot stepped with constant controls) and to the
``mj_step`` time inside the walk itself (walking contacts cost more than standing ones, so both
are reported). It then walks 20 steps at each end of every range (fastest, backward, turning,
side steps) and reports the speed held, and measures late commands: the same random run with
each command issued from 0 s to one control tick before the swing foot lifts (``GaitConfig.
double_support`` after the touchdown) and still accepted: the map error it causes is why
``StepLimits.command_deadline`` is where it is. Then it
pushes the pelvis (0.2 s, ``data.xfrc_applied``) sideways and forwards with growing impulses and
reports the largest one survived in both directions of each axis.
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
    from robot.step_map import (
        random_step_commands,
        region_summary,
        step_prediction_errors,
        stride_speed,
    )

    biped = Biped(tracker=tracker)
    steps = max(4, round(minutes * 60.0 / biped.gait.config.step_time))
    commands = random_step_commands(steps, seed, biped.limits)
    biped.reset()
    # Bare physics is always the standing servo robot, so both trackers share one baseline.
    standing = biped if tracker == "servo" else Biped()
    standing.reset()
    m, bare = standing.model, mujoco.MjData(standing.model)
    bare.qpos[:], bare.ctrl[:] = standing.data.qpos, standing.data.ctrl
    mujoco.mj_forward(m, bare)
    n_bare = round(biped.gait.config.step_time / m.opt.timestep)
    biped.physics_wall = 0.0
    tds, errors, falls = [biped.last_touchdown], [], 0
    pred, pred_cmds, speeds = [], [], []
    wall = bare_wall = 0.0
    n_iter = 0
    for k, (dphi, length, side) in enumerate(commands):
        n_iter += 1
        start = time.perf_counter()
        td = biped.walk_step(float(dphi), length=float(length), side=float(side))
        wall += time.perf_counter() - start
        start = time.perf_counter()
        mujoco.mj_step(m, bare, nstep=n_bare)
        bare_wall += time.perf_counter() - start
        if td is None:  # count it, stand up again and carry on (the commands restart too)
            falls += 1
            biped.reset(biped.last_touchdown.x, biped.last_touchdown.y)
            break
        prev = tds[-1]
        tds.append(td)
        if k >= 3:  # the first steps start from standing
            speeds.append(stride_speed(tds[-3], td)[0])
        errors.append(biped.stride.error)
        if k >= 2:  # the first steps start from standing
            u = (float(dphi), float(length), float(side))
            pred.append(step_prediction_errors(biped.footstep_map, [prev, td], np.array([u]))[0])
            pred_cmds.append(u)
    sim = biped.time
    heading = np.array(errors[4:])
    pred, speeds = np.array(pred), np.array(speeds)
    return {
        "steps": len(tds) - 1,
        "steps_planned": int(steps),
        "simulated_s": float(sim),
        "falls": falls,
        "limits": {k: getattr(biped.limits, k) for k in biped.limits.__dataclass_fields__},
        "heading_error_rms_rad": float(np.sqrt(np.mean(heading**2))),
        "heading_error_max_rad": float(np.max(np.abs(heading))),
        "footstep_error_m": region_summary(pred, np.array(pred_cmds), biped.limits),
        "footstep_error_bound_m": biped.footstep_map.error_bound,
        "steps_above_bound": int(np.sum(pred > biped.footstep_map.error_bound)),
        # over two steps (same foot to same foot), see stride_speed
        "forward_speed_m_s": {
            "min": float(speeds.min()),
            "p1": float(np.percentile(speeds, 1)),
            "p99": float(np.percentile(speeds, 99)),
            "max": float(speeds.max()),
        },
        "stack_wall_s": wall,
        "physics_in_stack_wall_s": biped.physics_wall,
        # bare physics for the same simulated time, interleaved with the walk
        "bare_physics_wall_s": bare_wall * sim / (n_iter * n_bare * m.opt.timestep),
    }


def _walk_range(commands: list[tuple[float, float | None, float, bool]]) -> dict:
    """Walk ``commands`` ``(dphi, length, side, in_place)`` from standing; the speeds
    (:func:`robot.step_map.stride_speed`, turn rate [rad/s]) from the sixth touchdown to the
    last of the same foot, and the footstep map's mean and max one-step error there [m]."""
    import numpy as np

    from robot.biped import Biped
    from robot.step_map import stride_speed

    biped = Biped()
    biped.reset()
    tds, errors = [biped.last_touchdown], []
    fmap = biped.footstep_map
    for dphi, length, side, in_place in commands:
        td = biped.walk_step(dphi, length=length, side=side, in_place=in_place)
        if td is None:
            return {"fell": True, "steps": len(tds) - 1}
        if len(tds) > 6:
            step = tds[-1].footstep
            if in_place:
                nxt = fmap.turn_in_place(step, dphi)
            else:
                nxt = fmap.next(step, 0.0 if dphi is None else dphi, length=length, side=side)
            errors.append(float(np.linalg.norm(nxt.position - td.footstep.position)))
        tds.append(td)
    a = tds[6]
    b = tds[-1] if (len(tds) - 7) % 2 == 0 else tds[-2]
    forward, left = stride_speed(a, b)
    return {
        "fell": False,
        "steps": len(commands),
        "forward_m_s": forward,
        "left_m_s": left,
        "turn_rad_s": (b.heading - a.heading) / (b.time - a.time),
        "map_error_mean_m": float(np.mean(errors)),
        "map_error_max_m": float(np.max(errors)),
    }


def _ranges(n: int = 20) -> dict:
    """20 steps at each end of every command range (ramped within ``max_length_change``)."""
    from robot.biped import Biped

    lim = Biped().limits
    fast, back = lim.max_length, lim.min_length
    first = lim.first_side_step
    side = [
        (0.0, 0.0, -lim.max_side if k % 2 == 0 and k >= first else 0.0, False) for k in range(n)
    ]
    ramp, step = [], 0.0  # from standing within max_length_change
    while step < fast:
        step = min(fast, step + lim.max_length_change)
        ramp.append((0.0, step, 0.0, False))
    return {
        "fastest": _walk_range(ramp + [(0.0, fast, 0.0, False)] * n),
        "fastest_turning": _walk_range(ramp + [(lim.fast_turn, fast, 0.0, False)] * n),
        "backward": _walk_range([(0.0, back, 0.0, False)] * n),
        "in_place": _walk_range([(0.0, 0.0, 0.0, False)] * n),
        "max_turn": _walk_range([(lim.max_turn, None, 0.0, False)] * n),
        "turn_in_place": _walk_range([(lim.max_turn, None, 0.0, True)] * n),
        "side_steps_right": _walk_range(side),
        "side_steps_left": _walk_range(
            [(0.0, 0.0, 0.0, False)] + [(0.0, 0.0, -s, False) for _, _, s, _ in side]
        ),
    }


def _late_commands(seed: int, steps: int = 200) -> dict:
    """Each random command issued ``delay`` after its touchdown, accepted for the next
    footstep until just before the swing foot lifts (``double_support``; the shipped deadline is
    ``StepLimits.command_deadline``): falls and the map error against the commanded step."""
    import dataclasses

    from controllers.errors import ParameterError
    from controllers.navigation.limits import StepLimits
    from robot.biped import Biped
    from robot.step_map import error_summary, random_step_commands, step_prediction_errors

    lift = Biped().gait.config.double_support
    biped = Biped(limits=dataclasses.replace(StepLimits(), command_deadline=lift - 1e-3))
    dt = biped.gait.config.control_dt
    commands = random_step_commands(steps, seed, biped.limits)
    out = {}
    ticks = round(lift / dt)  # the tick the swing foot lifts at
    deadline = round(StepLimits().command_deadline / dt)
    for late in sorted({0, deadline // 2, deadline, *range(max(deadline + 1, ticks - 3), ticks)}):
        delay = late * dt
        biped.reset()
        tds, falls, refused = [biped.last_touchdown], 0, 0
        for k, (dphi, length, side) in enumerate(commands):
            if k:
                for _ in range(late):
                    biped.tick()
            try:
                biped.command(float(dphi), length=float(length), side=float(side))
            except ParameterError:  # too late, it is checked against the step after
                refused += 1
            while (td := biped.tick()) is None and not biped.fallen:
                pass
            if td is None:
                falls += 1
                break
            tds.append(td)
        n = len(tds) - 1
        err = step_prediction_errors(biped.footstep_map, tds[2:], commands[2:n])
        out[f"{delay:.2f}s"] = {
            "falls": falls,
            "refused": refused,
            "steps": n,
            "footstep_error_m": error_summary(err),
        }
    return out


def _survives(direction: tuple[float, float], impulse: float, tracker: str = "servo") -> bool:
    from robot.biped import Biped

    biped = Biped(tracker=tracker)
    biped.reset()
    for _ in range(6):
        biped.walk_step(0.0)
    # push in the middle of single support, 0.2 s long
    cfg = biped.gait.config  # 0.1 s into the swing
    for _ in range(round((cfg.double_support + 0.1) / cfg.control_dt)):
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
    result["ranges"] = _ranges()
    result["late_commands"] = _late_commands(args.seed + 1)
    if not args.no_push:
        result["push"] = _pushes(args.tracker)
    if args.tracker == "servo":
        from app.commands.benches.robot_clearance import clearance_cost

        result["clearance"] = clearance_cost()
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(
        f"tracker {result['tracker']}: walked {result['simulated_s']:.0f} s "
        f"({result['steps']} steps): falls {result['falls']}"
    )
    print(
        f"heading error at touchdown: rms {result['heading_error_rms_rad']:.4f} rad, "
        f"max {result['heading_error_max_rad']:.4f} rad"
    )
    print(
        f"footstep map error (stored bound {1000 * result['footstep_error_bound_m']:.1f} mm, "
        f"exceeded by {result['steps_above_bound']} steps):"
    )
    for name, fe in result["footstep_error_m"].items():
        if fe["n"]:
            print(
                f"  {name:>12} ({fe['n']:4d}): mean {1000 * fe['mean']:.1f} mm, "
                f"p99 {1000 * fe['p99']:.1f} mm, max {1000 * fe['max']:.1f} mm"
            )
    sp = result["forward_speed_m_s"]
    print(f"forward speed walked: {sp['min']:+.3f} .. {sp['max']:+.3f} m/s")
    for name, r in result["ranges"].items():
        if r["fell"]:
            print(f"  {name:>16}: FELL at step {r['steps']}")
        else:
            print(
                f"  {name:>16}: forward {r['forward_m_s']:+.3f} m/s, left "
                f"{r['left_m_s']:+.3f} m/s, turn {r['turn_rad_s']:+.3f} rad/s; map error mean "
                f"{1000 * r['map_error_mean_m']:.1f} mm, max {1000 * r['map_error_max_m']:.1f} mm"
            )
    print("late commands (delay after touchdown: falls, map error p99 / max):")
    for delay, r in result["late_commands"].items():
        fe = r["footstep_error_m"]
        print(f"  {delay}: {r['falls']} falls, {1000 * fe['p99']:.1f} / {1000 * fe['max']:.1f} mm")
    print(
        f"speed: stack {result['realtime_factor']:.1f}x real time, bare mj_step "
        f"{result['bare_realtime_factor']:.1f}x (standing); stack / bare = "
        f"{result['stack_over_bare']:.2f}, stack / its own mj_step time = "
        f"{result['stack_over_own_physics']:.2f}"
    )
    if "clearance" in result:
        c = result["clearance"]
        print(
            f"whole-body clearance at every physics tick (% of mj_step, mj_geomDistance calls and "
            f"refreshes a tick; walk real time factor; no obstacles: "
            f"{c['no_obstacles']['realtime_factor']:.0f}x):"
        )
        for layout in ("corridor", "scattered"):
            lay = c[layout]
            cells = ", ".join(
                f"{name} {100 * v['clearance_over_mj_step']:.0f} % ({v['calls_per_tick']:.2f}, "
                f"{v['refreshes_per_tick']:.2f}; {v['realtime_factor']:.0f}x)"
                for name, v in lay.items()
                if isinstance(v, dict)
            )
            print(
                f"  {layout:>9} ({lay['obstacles']} obstacles, {lay['measured_geoms']} of "
                f"{lay['robot_geoms']} geoms): {cells}; every pair every tick "
                f"{100 * lay['all_pairs_over_mj_step']:.0f} %; speed-bound violations "
                f"{lay['exact']['speed_violations']}"
            )
        print(
            f"  one pair due at every tick (the exact floor where a foot stands beside an "
            f"obstacle): {100 * c['one_pair_every_tick_over_mj_step']:.0f} %"
        )
    if "push" in result:
        p = result["push"]
        print(
            f"pushes (0.2 s at the pelvis): survives {p['lateral_survived_Ns']:.0f} N s sideways, "
            f"{p['forward_survived_Ns']:.0f} N s forward"
        )
    return 0
