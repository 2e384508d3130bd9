"""Identification of the footstep map over the step commands ``(dphi, l, s)`` (eqs. 25-26).

The closed loop walks command sequences within the published :class:`StepLimits`
(controllers.navigation.limits) of two kinds (:data:`SEQUENCES`): random ones (a new length
every step: stops, the ends of the length range, reversals and side steps included) and
sustained ones (each end of the ranges held for 6-14 steps, with turns, reversals and stops;
a gait settled at one length behaves unlike one passing through it). Then

* ``heading_gain``: central differences of the closed loop in ``dphi`` at snapshots of the
  random run (each at that step's own length and side command);
* ``heading_bias``: the mean realized heading change less ``heading_gain * dphi``;
* ``step_length``, ``length_gain`` (forward advance = step_length + length_gain (l - l_nom)),
  ``step_width`` and ``side_gain`` (lateral = step_width + side_gain * s, mirrored per side):
  least squares over both runs in the frame of the new heading;
* ``error_bound``: over the fitting runs and the held-out validation seeds of both kinds (the
  errors reported per kind and input region, :func:`regions`), the larger of the largest
  one-step error and the error level a fresh step exceeds with probability
  :data:`EXCEEDANCE` under the exponential tail fitted above the errors' 99th percentile
  (:func:`tail_bound`; under 1,000 errors, a quick identification, the largest); the planner
  uses this one bound, over all regions.

Why not the plain maximum: the largest error is a rare event (about 1 step in 10^4 above
33 mm; a stance foot yaw-slipping on a long step after a turn, the start-up at the longest
step, a push correction after turning backward steps), so a maximum over finitely many runs
is exceeded by a fresh run about as often as that run is long relative to them (of 9,600
fresh steps, 3 exceeded the 35.7 mm maximum of 10,400). Above 22 mm the errors of seeds 0-24
fall off exponentially (a generalized Pareto fit over 20,000 steps: shape -0.02 .. +0.09 at
thresholds 22-27 mm, scale 3.1-3.3 mm), which gives the margin. Fresh seeds 25-48 showed that
this is not a bound either: two slip episodes (a stance foot yaw-slipping on 0.12-0.145 m steps
after consecutive 0.2-0.3 rad turns) put 4 of 19,200 steps at 59-67 mm, and over all 39,200
steps the fitted shape is +0.15 .. +0.32, a heavy tail (README, robot section). With the
settle rule one of those 19,200 steps was still above the 47.4 mm bound set on seeds 1-24
(55.5 mm, a 0.109 m step after three same-way turns), so the bound is now set on seeds 1-48
(:data:`VALIDATION_SEEDS`; that step's 55.5 mm is the largest of their 39,200 errors, the
exponential tail's level 46.5 mm), and seeds 49-72, chosen as the fresh set before they were
walked, stay fresh: none of their 19,200 steps above it (largest 44.7 mm). Under
exchangeability a maximum over n steps holds on m fresh ones with probability n / (n + m)
(2/3 here), so a later fresh set may again find one above it. Session 8 lowered
``StepLimits.side_length`` to 0.08 m (robot.stress) and re-identified: the bound is 53.8 mm
(the largest of the 39,200 errors, a step longer than 0.10 m), and the fresh seeds' largest
46.7 mm. Session 9 doubled the feet's torsional friction (robot/biped.xml: the sweeps' rare
falls were yaw slips) and re-identified: the bound is 45.4 mm (a step in place), the fresh
seeds' largest 42.5 mm.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from controllers.errors import check
from controllers.navigation.footstep_map import FootstepMap
from controllers.navigation.limits import StepLimits
from robot.biped import Biped, Touchdown

#: Lengths closer to 0 than this count as "in place" in the error regions [m].
IN_PLACE = 0.005

#: Per-step probability [-] that a fresh step's error exceeds the bound (:func:`tail_bound`)
#: if the tail were exponential: 9,600 fresh steps would stay within it with probability 0.953,
#: 19,200 with 0.908. They did not: 4 of 19,200 fresh steps (seeds 25-48) exceeded it under
#: the rules before the settle rule, 1 with it (the bound is now the largest error).
EXCEEDANCE = 5e-6

#: The held-out seeds the bound is set on (besides the fit's seed 0): 1-24 until session 7,
#: when seeds 25-48, fresh until then, had one step above that bound (55.5 mm); seeds 49-72
#: stay fresh (``python -m robot.fresh_seeds``).
VALIDATION_SEEDS = tuple(range(1, 49))

#: The errors' quantile [-] above which the exponential tail is fitted (:func:`tail_bound`).
TAIL_QUANTILE = 0.99


def random_step_commands(
    steps: int, seed: int, limits: StepLimits, *, turn: float | None = None
) -> np.ndarray:
    """(steps, 3) commands ``(dphi [rad], length [m], side [m])`` within ``limits``.

    Each step's length is 0 (a stop), either end of the range or uniform (10/10/10/70 %),
    drawn within ``max_length_change`` of the previous one (``restart_change`` to or from 0;
    the robot starts from standing, length 0); ``dphi`` is uniform within ``turn`` (default
    ``max_turn``: the map is identified over every published turn) and the length's turn
    limit and, after turns, capped at the longest the settle rule allows
    (``StepLimits.longest_after``); 30 % of the steps up to ``side_length`` (after one up to
    it) side-step outwards by up to ``max_side`` (the first swing foot is the right one; the
    first ``first_side_step`` steps take none), their ``dphi`` uniform within ``side_turn``.
    """
    turn = limits.max_turn if turn is None else turn
    rng = np.random.default_rng(seed)
    out = np.zeros((steps, 3))
    previous = 0.0
    lo, hi = limits.min_length, limits.max_length
    for k in range(steps):
        r = rng.uniform()
        target = 0.0 if r < 0.1 else lo if r < 0.2 else hi if r < 0.3 else rng.uniform(lo, hi)
        dl = limits.max_length_change
        restart = max(dl, limits.restart_change)  # to or from length 0
        if target == 0.0 and abs(previous) <= restart:
            length = 0.0
        else:
            dl = restart if previous == 0.0 else dl
            length = min(previous + dl, max(previous - dl, target))
        length = min(length, limits.longest_after(out[k - 1 :: -1, 0] if k else ()))
        bound = min(turn, limits.turn_limit(length))
        dphi = rng.uniform(-bound, bound)
        outward = -1.0 if k % 2 == 0 else 1.0  # right swing first: side <= 0
        side = outward * rng.uniform(0.0, limits.max_side) if rng.uniform() < 0.3 else 0.0
        side = side if limits.side_allowed(length, previous, k) else 0.0
        if side and bound > limits.side_turn:
            dphi *= limits.side_turn / bound  # uniform within side_turn instead
        out[k] = (dphi, length, side)
        previous = length
    return out


def sustained_step_commands(
    steps: int, seed: int, limits: StepLimits, *, turn: float | None = None
) -> np.ndarray:
    """(steps, 3) commands ``(dphi, length, side)`` that hold each target for 6-14 steps.

    The random sequences of :func:`random_step_commands` rarely hold a long step, and the gait
    needs several steps at one length to settle into it (at 0.15-0.165 m per 0.45 s the
    settled gait slipped into a +-0.2 rad yaw wobble the random runs never showed). Each
    segment's target is the longest step (40 %), the most backward one (20 %), a stop
    (15 %), side steps at a uniform length up to ``side_length`` (15 %) or a uniform length
    (10 %), reached within ``max_length_change`` a step (``restart_change`` to or from 0)
    and then held; so the segments also give reversals (longest to most backward) and
    stop-and-go. ``dphi`` each step: an end of the turn range (40 %, random sign), 0 (20 %)
    or uniform (40 %), within ``turn`` (default ``max_turn``) and the length's turn limit
    (``side_turn`` on side steps). Side steps go outwards by ``max_side`` (half of them) or a
    uniform fraction of it; the first swing foot is the right one; the first steps
    (``first_side_step``) take none.
    """
    turn = limits.max_turn if turn is None else turn
    rng = np.random.default_rng(seed)
    out = np.zeros((steps, 3))
    lo, hi = limits.min_length, limits.max_length
    previous, k = 0.0, 0
    while k < steps:
        kind = rng.choice(5, p=[0.4, 0.2, 0.15, 0.15, 0.1])
        target = (
            hi,
            lo,
            0.0,
            rng.uniform(0.0, limits.side_length),
            rng.uniform(lo, hi),
        )[kind]
        hold, held = int(rng.integers(6, 15)), 0
        while held < hold and k < steps:
            dl = limits.max_length_change
            if previous == 0.0 or target == 0.0:
                dl = max(dl, limits.restart_change)
            if target == 0.0 and abs(previous) > dl:  # slow down first, then stop
                length = previous - math.copysign(limits.max_length_change, previous)
            else:
                length = min(previous + dl, max(previous - dl, target))
            length = min(length, limits.longest_after(out[k - 1 :: -1, 0] if k else ()))
            length = 0.0 if abs(length) < 1e-12 else length
            held += abs(length - target) < 1e-12
            side = 0.0
            if kind == 3 and limits.side_allowed(length, previous, k):
                outward = -1.0 if k % 2 == 0 else 1.0  # right swing first: side <= 0
                side = outward * limits.max_side * (1.0 if rng.uniform() < 0.5 else rng.uniform())
            bound = min(turn, limits.turn_limit(length), limits.side_turn if side else turn)
            mode = rng.uniform()
            if mode < 0.4:
                dphi = bound * rng.choice((-1.0, 1.0))
            else:
                dphi = 0.0 if mode < 0.6 else rng.uniform(-bound, bound)
            out[k] = (dphi, length, side)
            previous, k = length, k + 1
    return out


def run_step_commands(biped: Biped, commands: np.ndarray) -> list[Touchdown]:
    """Touchdowns (len(commands) + 1, from the current stance) under ``commands`` (N, 3)."""
    tds = [biped.last_touchdown]
    for dphi, length, side in commands:
        td = biped.walk_step(float(dphi), length=float(length), side=float(side))
        if td is None:
            raise RuntimeError(f"the robot fell at step {len(tds)}")
        tds.append(td)
    return tds


def step_prediction_errors(
    fmap: FootstepMap, tds: list[Touchdown], commands: np.ndarray
) -> np.ndarray:
    """(N,) distances [m] between each simulated footstep and the map's one-step prediction."""
    errs = [
        np.linalg.norm(
            fmap.next(a.footstep, float(u[0]), length=float(u[1]), side=float(u[2])).position
            - b.footstep.position
        )
        for a, b, u in zip(tds[:-1], tds[1:], commands, strict=True)
    ]
    return np.array(errs)


def stride_speed(a: Touchdown, b: Touchdown) -> tuple[float, float]:
    """Forward and leftward speed [m/s] from touchdown ``a`` to ``b`` of the same foot (an even
    number of steps, so the left/right offsets cancel), in the mean heading's frame."""
    heading = (a.heading + b.heading) / 2
    c, s = math.cos(heading), math.sin(heading)
    dx, dy, dt = b.x - a.x, b.y - a.y, b.time - a.time
    return (c * dx + s * dy) / dt, (-s * dx + c * dy) / dt


def regions(commands: np.ndarray, limits: StepLimits) -> dict[str, np.ndarray]:
    """Boolean masks (N,) of the input regions the error is reported for: by length
    (backward < 0, in place, slow up to ``full_turn_length``, fast beyond) and side steps."""
    length, side = commands[:, 1], commands[:, 2]
    return {
        "backward": length < -IN_PLACE,
        "in_place": np.abs(length) <= IN_PLACE,
        "slow": (length > IN_PLACE) & (length <= limits.full_turn_length + 1e-9),
        "fast": length > limits.full_turn_length + 1e-9,
        "side_step": side != 0.0,
        "no_side_step": side == 0.0,
    }


def error_summary(errors: np.ndarray) -> dict[str, float]:
    """Count, mean, 99th percentile and max of prediction errors [m]."""
    if errors.size == 0:
        return {"n": 0}
    return {
        "n": int(errors.size),
        "mean": float(np.mean(errors)),
        "p99": float(np.percentile(errors, 99)),
        "max": float(np.max(errors)),
    }


def region_summary(errors: np.ndarray, commands: np.ndarray, limits: StepLimits) -> dict[str, dict]:
    """:func:`error_summary` of ``errors`` (N,) overall and per region of ``commands`` (N, 3)."""
    out = {"all": error_summary(errors)}
    for name, mask in regions(commands, limits).items():
        out[name] = error_summary(errors[mask])
    return out


def tail_bound(
    errors: np.ndarray, *, exceedance: float = EXCEEDANCE, quantile: float = TAIL_QUANTILE
) -> dict[str, float]:
    """The error bound [m] from one-step errors (N,) [m] (module docstring).

    Above the threshold ``u`` (the ``quantile`` of ``errors``) the excesses are taken as
    exponential with scale ``sigma`` (their mean), so an error exceeds ``b >= u`` with
    probability ``rate * exp(-(b - u) / sigma)``, ``rate`` the fraction above ``u``; the bound
    is that ``level`` ``b`` where it is ``exceedance``, or the largest error if larger.
    Returns ``bound``, ``level``, ``max``, ``threshold``, ``scale`` [m], ``rate``,
    ``exceedance`` [-] and ``n``.
    """
    errors = np.asarray(errors, dtype=float)
    check(errors.size >= 1000, "tail_bound.errors", errors.size, "must be >= 1000 errors")
    check(0 < exceedance < 1, "tail_bound.exceedance", exceedance, "must be in (0, 1)")
    check(0.5 <= quantile < 1, "tail_bound.quantile", quantile, "must be in [0.5, 1)")
    u = float(np.quantile(errors, quantile))
    excess = errors[errors > u] - u
    rate = excess.size / errors.size
    sigma = float(excess.mean()) if excess.size else 0.0
    level = u + sigma * math.log(rate / exceedance) if rate > exceedance else u
    return {
        "bound": max(float(errors.max()), level),
        "level": level,
        "max": float(errors.max()),
        "threshold": u,
        "scale": sigma,
        "rate": rate,
        "exceedance": exceedance,
        "n": int(errors.size),
    }


def _heading_gain(biped: Biped, snapshots: list[tuple], *, eps: float = 0.05) -> float:
    """Mean central difference d(heading_{k+1}) / d(dphi_k) of the closed loop [-]."""
    gains = []
    for state, (dphi, length, side) in snapshots:
        room = biped.limits.turn_limit(length) - eps  # both probes within the turn limit
        centre = max(-room, min(room, dphi))
        out = []
        for sign in (1.0, -1.0):
            biped.set_state(state)
            td = biped.walk_step(centre + sign * eps, length=length, side=side)
            out.append(td.heading)
        gains.append((out[0] - out[1]) / (2 * eps))
    return float(np.mean(gains))


def _local(tds: list[Touchdown]) -> np.ndarray:
    """(N, 2) forward and mirrored lateral advance of each step in its new heading frame [m];
    the lateral is positive outwards (away from the stance foot)."""
    rows = []
    for a, b in itertools.pairwise(tds):
        c, s = math.cos(b.heading), math.sin(b.heading)
        dx, dy = b.x - a.x, b.y - a.y
        lateral = -s * dx + c * dy
        rows.append((c * dx + s * dy, lateral if a.side == "right" else -lateral))
    return np.array(rows)


#: The two kinds of command sequence the map is fitted and validated on.
SEQUENCES = {"random": random_step_commands, "sustained": sustained_step_commands}


def validation_errors(
    biped: Biped, fmap: FootstepMap, seeds: tuple[int, ...], steps: int
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per sequence kind (:data:`SEQUENCES`): the one-step errors (N,) [m] of ``fmap`` and the
    commands (N, 3) over runs of ``steps`` steps from standing, one per seed."""
    out = {}
    for kind, make in SEQUENCES.items():
        errs, cmds = [], []
        for seed in seeds:
            commands = make(steps, seed, biped.limits)
            biped.reset()
            errs.append(step_prediction_errors(fmap, run_step_commands(biped, commands), commands))
            cmds.append(commands)
        out[kind] = (np.concatenate(errs), np.concatenate(cmds))
    return out


def identify_step_map(
    biped: Biped,
    *,
    steps: int = 400,
    seed: int = 0,
    validation_seeds: tuple[int, ...] = VALIDATION_SEEDS,
    fd_points: int = 8,
    nominal_length: float | None = None,
) -> tuple[FootstepMap, dict]:
    """Fit the footstep map over ``(dphi, l, s)`` to the closed loop (module docstring): on a
    random and a sustained run (``seed``), validated on both kinds for ``validation_seeds``."""
    limits = biped.limits
    nominal = biped.gait.config.step_length if nominal_length is None else nominal_length
    commands = random_step_commands(steps, seed, limits)
    biped.reset()
    tds = [biped.last_touchdown]
    snapshots = []
    every = max(1, steps // max(1, fd_points))
    for k, (dphi, length, side) in enumerate(commands):
        if k % every == every // 2 and len(snapshots) < fd_points:
            snapshots.append((biped.get_state(), (float(dphi), float(length), float(side))))
        tds.extend(run_step_commands(biped, commands[k : k + 1])[1:])
    gain = _heading_gain(biped, snapshots)
    held = sustained_step_commands(steps, seed, limits)
    biped.reset()
    runs = [(tds, commands), (run_step_commands(biped, held), held)]
    skip = 2  # the first steps start from standing
    turns, local, cmd, outward, times = [], [], [], [], []
    for run_tds, run_cmds in runs:
        head = np.array([td.heading for td in run_tds])
        turns.append(head[skip + 1 :] - head[skip:-1] - gain * run_cmds[skip:, 0])
        local.append(_local(run_tds[skip:]))
        cmd.append(run_cmds[skip:])
        outward.append([1.0 if td.side == "right" else -1.0 for td in run_tds[skip:-1]])
        times.append(np.diff([td.time for td in run_tds[skip:]]))
    bias = float(np.mean(np.concatenate(turns)))
    local, cmd = np.concatenate(local), np.concatenate(cmd)
    outward = np.concatenate(outward)
    fwd_design = np.column_stack([np.ones(len(cmd)), cmd[:, 1] - nominal])
    (length0, length_gain), *_ = np.linalg.lstsq(fwd_design, local[:, 0], rcond=None)
    lat_design = np.column_stack([np.ones(len(cmd)), outward * cmd[:, 2]])
    (width, side_gain), *_ = np.linalg.lstsq(lat_design, local[:, 1], rcond=None)
    fmap = FootstepMap(
        step_length=float(length0),
        step_width=float(width),
        heading_gain=gain,
        heading_bias=bias,
        step_time=float(np.mean(np.concatenate(times))),
        nominal_length=float(nominal),
        length_gain=float(length_gain),
        side_gain=float(side_gain),
        source="identified",
    )
    forward_residual = local[:, 0] - fwd_design @ np.array([length0, length_gain])
    # The errors include the start-up steps (the planner uses those too), over the fitting runs
    # and independent validation runs of both kinds.
    fit = [(step_prediction_errors(fmap, t, c), c) for t, c in runs]
    fit_err = np.concatenate([e for e, _ in fit])
    val = validation_errors(biped, fmap, validation_seeds, steps) if validation_seeds else {}
    errors = np.concatenate([fit_err, *(e for e, _ in val.values())])
    # a quick identification (a test's few steps) has no tail to fit: its largest error
    few = {"bound": float(errors.max()), "max": float(errors.max()), "n": int(errors.size)}
    tail = tail_bound(errors) if errors.size >= 1000 else few
    record = {
        "steps": steps,
        "seed": seed,
        "sequences": list(SEQUENCES),
        "validation_seeds": list(validation_seeds),
        "dphi_range": limits.max_turn,
        "limits": {k: getattr(limits, k) for k in limits.__dataclass_fields__},
        "fd_points": len(snapshots),
        "forward_residual_std": float(np.std(forward_residual)),
        "fit_error": {
            kind: region_summary(e, c, limits) for kind, (e, c) in zip(SEQUENCES, fit, strict=True)
        },
        "validation_error": {kind: region_summary(e, c, limits) for kind, (e, c) in val.items()},
        "error_bound": tail,
    }
    source = (
        f"identified: {steps} random and {steps} sustained (dphi, l, s) steps seed {seed}, "
        f"validated on seeds {list(validation_seeds)} of both"
    )
    return fmap.with_(error_bound=tail["bound"], source=source), record
