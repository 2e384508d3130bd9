"""Identification from the closed-loop simulation: stride model (eq. 23) and footstep map (26).

* :func:`linearize_stride_map`: ``a = d e_{k+1}/d e_k`` by rotating the whole MuJoCo state about
  the stance sole by +-eps (a physical heading perturbation), ``b = d e_{k+1}/d beta_k`` by
  forcing the landing-yaw offset to +-eps; both central differences of one simulated step from
  a saved state (mj_getState/mj_setState; rollouts are deterministic). The period-two offset of
  the landed foot's yaw (left vs right) is the fixed point ``x*`` of eq. 24 per side.
* :func:`identify_footstep_map`: ``heading_gain`` by central differences of the closed loop in
  the commanded ``dphi``; ``heading_bias``, ``step_length``, ``step_width`` and ``step_time`` by
  least-squares fits over a run under random commands; ``error_bound`` is the largest distance
  between predicted and simulated footsteps over that run and a second, independent one.
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np

from controllers.navigation.footstep_map import FootstepMap
from robot.biped import Biped, Touchdown
from robot.identified import Identified
from robot.stride import StrideConfig, StrideModel


def _rotate_state(biped: Biped, angle: float, centre: np.ndarray) -> None:
    """Rotate the robot's physical state by ``angle`` [rad] about the vertical through
    ``centre`` (2,) [m]: base position, orientation and linear velocity (world frame)."""
    d = biped.data
    c, s = math.cos(angle), math.sin(angle)
    rel = d.qpos[:2] - centre
    d.qpos[0] = centre[0] + c * rel[0] - s * rel[1]
    d.qpos[1] = centre[1] + s * rel[0] + c * rel[1]
    w, x, y, z = d.qpos[3:7]
    hw, hz = math.cos(angle / 2), math.sin(angle / 2)  # q_rot = (hw, 0, 0, hz); q' = q_rot q
    d.qpos[3:7] = (hw * w - hz * z, hw * x - hz * y, hw * y + hz * x, hw * z + hz * w)
    vx, vy = d.qvel[0], d.qvel[1]
    d.qvel[0], d.qvel[1] = c * vx - s * vy, s * vx + c * vy  # angular qvel[3:6] is local
    mujoco.mj_forward(biped.model, d)


def _one_step_error(biped: Biped, state: tuple, *, beta: float, rotate: float) -> float:
    """e_{k+1} after one step of the open-loop map P(x_k, beta_k) from ``state``."""
    biped.set_state(state)
    biped.stride.forced_beta = beta
    if rotate:
        td = biped.last_touchdown
        _rotate_state(biped, rotate, np.array([td.x, td.y]))
    biped.command(0.0)  # recommit footstep k+1 with the forced beta (still double support)
    td = biped.walk_step(0.0)
    if td is None:
        raise RuntimeError("the robot fell during a finite-difference rollout")
    return biped.stride.error


def side_offset(biped: Biped, *, steps: int = 16, warmup: int = 6) -> float:
    """Half the left-minus-right landing-yaw difference of the open-loop periodic gait [rad].

    With a linear heading drift plus +-o alternating, ``e_k - (e_{k-1} + e_{k+1}) / 2`` is
    ``2 o`` on left touchdowns and ``-2 o`` on right ones.
    """
    biped.reset()
    biped.stride.forced_beta = 0.0
    yaws, signs = [], []
    for _ in range(warmup + steps):
        td = biped.walk_step(0.0)
        yaws.append(td.yaw)
        signs.append(1.0 if td.side == "left" else -1.0)
    e = np.unwrap(np.array(yaws[warmup - 1 :]))
    second = e[1:-1] - 0.5 * (e[:-2] + e[2:])
    return float(np.mean(np.array(signs[warmup:-1]) * second) / 2.0)


def linearize_stride_map(
    biped: Biped, *, eps: float = 0.02, warmup: int = 8, points: int = 6
) -> tuple[float, float, float]:
    """Central differences ``(a, b, c)`` of ``e_{k+1} = a e_k + b beta_k + c`` (eq. 23).

    Taken about each of ``points`` consecutive touchdowns (both feet) after ``warmup``
    straight closed-loop steps and averaged: one step's difference varies by ~0.03 with the
    contact events, the average by less. Leaves the biped mid-walk (``reset`` it after).
    """
    biped.reset()
    for _ in range(warmup):
        biped.walk_step(0.0)
    rows = []
    for _ in range(points):
        state = biped.get_state()
        e_k = biped.stride.error

        def one(beta: float, rotate: float, state: tuple = state) -> float:
            return _one_step_error(biped, state, beta=beta, rotate=rotate)

        b = (one(eps, 0.0) - one(-eps, 0.0)) / (2 * eps)
        a = (one(0.0, eps) - one(0.0, -eps)) / (2 * eps)
        c = one(0.0, 0.0) - a * e_k
        rows.append((a, b, c))
        biped.set_state(state)
        biped.walk_step(0.0)
    a, b, c = np.mean(np.array(rows), axis=0)
    return float(a), float(b), float(c)


def capture_offset(biped: Biped, *, steps: int = 60, seed: int = 3) -> tuple[float, float]:
    """Mean capture-point error at touchdown of the undisturbed closed loop under random
    commands (the push correction's zero), (x, y) [m]; skips the first 4 steps."""
    biped.reset()
    errors = []
    for dphi in random_commands(steps, seed):
        td = biped.walk_step(float(dphi))
        if td is None:
            raise RuntimeError("the robot fell while measuring the capture-point offset")
        errors.append(biped.capture_point_error(td)[0])
    mean = np.mean(np.array(errors[4:]), axis=0)
    return float(mean[0]), float(mean[1])


def identify_stride_model(biped: Biped, *, eps: float = 0.02) -> StrideModel:
    """The stride model (eq. 23) with the per-side fixed point and the nominal capture-point
    error, from the simulation. ``biped`` should have the push correction off (it is measured
    here); see :func:`identify`."""
    offset = side_offset(biped)
    biped.stride.model = replace(biped.stride.model, side_offset=offset)
    a, b, c = linearize_stride_map(biped, eps=eps)
    biped.stride.model = replace(biped.stride.model, a=a, b=b, c=c)
    capture = capture_offset(biped)
    biped.stride.model = replace(biped.stride.model, capture_offset=capture)
    return StrideModel(
        a=a,
        b=b,
        c=c,
        side_offset=offset,
        capture_offset=capture,
        source=f"central differences eps={eps}",
    )


def run_commands(biped: Biped, dphis: np.ndarray) -> list[Touchdown]:
    """Touchdowns (len(dphis) + 1, starting with the initial stance) under the commands."""
    tds = [biped.last_touchdown]
    for dphi in dphis:
        td = biped.walk_step(float(dphi))
        if td is None:
            raise RuntimeError(f"the robot fell at step {len(tds)}")
        tds.append(td)
    return tds


def random_commands(steps: int, seed: int, *, bound: float = 0.3) -> np.ndarray:
    """(steps,) heading changes uniform in [-bound, bound] [rad] from a fixed seed."""
    return np.random.default_rng(seed).uniform(-bound, bound, steps)


def prediction_errors(fmap: FootstepMap, tds: list[Touchdown], dphis: np.ndarray) -> np.ndarray:
    """(N,) distances [m] between each simulated footstep and the map's one-step prediction."""
    errs = [
        np.linalg.norm(fmap.next(a.footstep, float(u)).position - b.footstep.position)
        for a, b, u in zip(tds[:-1], tds[1:], dphis, strict=True)
    ]
    return np.array(errs)


def error_summary(errors: np.ndarray) -> dict[str, float]:
    """Mean, 99th percentile and max of prediction errors [m]."""
    return {
        "mean": float(np.mean(errors)),
        "p99": float(np.percentile(errors, 99)),
        "max": float(np.max(errors)),
    }


def heading_gain(biped: Biped, tds_states: list[tuple], *, eps: float = 0.05) -> float:
    """Mean central difference d(heading_{k+1}) / d(dphi_k) of the closed loop [-]."""
    gains = []
    for state in tds_states:
        out = []
        for sign in (1.0, -1.0):
            biped.set_state(state)
            td = biped.walk_step(sign * eps)
            out.append(td.heading)
        gains.append((out[0] - out[1]) / (2 * eps))
    return float(np.mean(gains))


def identify_footstep_map(
    biped: Biped,
    *,
    steps: int = 200,
    seed: int = 0,
    validation_seeds: tuple[int, ...] = (1, 2, 3),
    fd_points: int = 8,
) -> tuple[FootstepMap, dict]:
    """Fit the footstep map (eq. 26) to the closed loop under random commands."""
    dphis = random_commands(steps, seed)
    biped.reset()
    tds = [biped.last_touchdown]
    snapshots = []
    every = max(1, steps // fd_points)
    for k, dphi in enumerate(dphis):
        if k % every == every // 2 and len(snapshots) < fd_points:
            biped.command(float(dphi))
            snapshots.append((biped.get_state(), k))
        tds.extend(run_commands(biped, dphis[k : k + 1])[1:])
    gain = heading_gain(biped, [s for s, _ in snapshots])
    skip = 2  # the first steps start from standing
    head = np.array([td.heading for td in tds])
    bias = float(np.mean(head[skip + 1 :] - head[skip:-1] - gain * dphis[skip:]))
    local = []
    for a, b in zip(tds[skip:-1], tds[skip + 1 :], strict=True):
        c, s = math.cos(b.heading), math.sin(b.heading)
        dx, dy = b.x - a.x, b.y - a.y
        lateral = -s * dx + c * dy
        local.append((c * dx + s * dy, lateral if a.side == "right" else -lateral))
    local = np.array(local)
    times = np.array([td.time for td in tds[skip:]])
    fmap = FootstepMap(
        step_length=float(np.mean(local[:, 0])),
        step_width=float(np.mean(local[:, 1])),
        heading_gain=gain,
        heading_bias=bias,
        step_time=float(np.mean(np.diff(times))),
        source="identified",
    )
    # The errors include the start-up steps (the planner uses those too), over the fitting run
    # and independent validation runs.
    fit_err = prediction_errors(fmap, tds, dphis)
    val_err = []
    for vseed in validation_seeds:
        val_dphis = random_commands(steps, vseed)
        biped.reset()
        val_err.append(prediction_errors(fmap, run_commands(biped, val_dphis), val_dphis))
    val_err = np.concatenate(val_err) if val_err else fit_err
    bound = float(max(fit_err.max(), val_err.max()))
    record = {
        "steps": steps,
        "seed": seed,
        "validation_seeds": list(validation_seeds),
        "dphi_range": 0.3,
        "fd_points": len(snapshots),
        "fit_error": error_summary(fit_err),
        "validation_error": error_summary(val_err),
    }
    source = (
        f"identified: {steps} random steps seed {seed}, validated on seeds {list(validation_seeds)}"
    )
    return fmap.with_(error_bound=bound, source=source), record


def identify(*, steps: int = 200, eps: float = 0.02) -> Identified:
    """Run the whole identification (stride model, then the footstep map under it)."""
    # Independent of any previously shipped file, and with the push correction off while its
    # zero (the nominal capture-point error) is measured.
    probe = Biped(stride_model=StrideModel(), stride=StrideConfig(foothold_gain=0, state_blend=0))
    stride = identify_stride_model(probe, eps=eps)
    a_xi, b_xi = linearize_capture_point_map(probe)
    biped = Biped(stride_model=stride)
    fmap, record = identify_footstep_map(biped, steps=steps)
    record["capture_point_A"] = a_xi.tolist()
    record["capture_point_B"] = b_xi.tolist()
    record["capture_point_A_spectral_radius"] = float(np.max(np.abs(np.linalg.eigvals(a_xi))))
    record["stride_eps"] = eps
    record["dlqr_gain"] = biped.stride.K.ravel().tolist()
    record["closed_loop_spectral_radius"] = biped.stride.spectral_radius
    return Identified(fmap, stride, record)


def linearize_capture_point_map(
    biped: Biped, *, eps_v: float = 0.05, eps_p: float = 0.02, warmup: int = 8, points: int = 4
) -> tuple[np.ndarray, np.ndarray]:
    """The CoM rows the stride model leaves out: ``d xi_{k+1} = A_xi d xi_k + B_xi d p_k``.

    ``xi`` is the capture-point error at touchdown (``Biped.capture_point_error``, stance
    heading frame, y mirrored on right touchdowns) [m]; it is perturbed by a velocity kick of
    the whole robot, ``d xi = d v / omega`` (central differences, +-``eps_v`` [m/s]), and ``d p``
    is a shift of footstep k+1 (+-``eps_p`` [m]). Averaged over ``points`` touchdowns with the
    heading loop and push correction off. Returns ``A_xi`` (2, 2) and ``B_xi`` (2, 2) [-]:
    a spectral radius of ``A_xi`` well below 1 means the servo-tracked gait damps CoM errors
    within a step by itself, which is why the stride controller's state is the heading only.
    """
    biped.reset()
    for _ in range(warmup):
        biped.walk_step(0.0)
    omega = math.sqrt(9.81 / biped.gait.preview.config.com_height)
    jacobians = []
    for _ in range(points):
        state = biped.get_state()

        def xi_next(kick: tuple[float, float], shift: tuple[float, float], state=state):
            biped.set_state(state)
            biped.stride.forced_beta = 0.0
            td = biped.last_touchdown
            c, s = math.cos(td.heading), math.sin(td.heading)
            mirror = 1.0 if td.side == "left" else -1.0
            kx, ky = kick[0], kick[1] * mirror
            biped.data.qvel[0] += c * kx - s * ky
            biped.data.qvel[1] += s * kx + c * ky
            px, py = shift[0], shift[1] * mirror
            biped.shift_next_footstep(c * px - s * py, s * px + c * py)
            biped.command(0.0)
            td = biped.walk_step(0.0)
            if td is None:
                raise RuntimeError("the robot fell during a finite-difference rollout")
            return biped.capture_point_error(td)[0]

        J = np.zeros((2, 4))
        probes = (
            ((eps_v, 0.0), (0.0, 0.0), 2 * eps_v / omega),
            ((0.0, eps_v), (0.0, 0.0), 2 * eps_v / omega),
            ((0.0, 0.0), (eps_p, 0.0), 2 * eps_p),
            ((0.0, 0.0), (0.0, eps_p), 2 * eps_p),
        )
        for j, (kick, shift, scale) in enumerate(probes):
            minus = (-kick[0], -kick[1]), (-shift[0], -shift[1])
            J[:, j] = (xi_next(kick, shift) - xi_next(*minus)) / scale
        jacobians.append(J)
        biped.set_state(state)
        biped.stride.forced_beta = None
        biped.walk_step(0.0)
    J = np.mean(np.array(jacobians), axis=0)
    return J[:, :2], J[:, 2:]
