"""Identification from the closed-loop simulation: stride model (eq. 23) and footstep map (26).

* :func:`linearize_stride_map`: ``a = d e_{k+1}/d e_k`` by rotating the whole MuJoCo state about
  the stance sole by +-eps (a physical heading perturbation), ``b = d e_{k+1}/d beta_k`` by
  forcing the landing-yaw offset to +-eps; both central differences of one simulated step from
  a saved state (mj_getState/mj_setState; rollouts are deterministic). The period-two offset of
  the landed foot's yaw (left vs right) is the fixed point ``x*`` of eq. 24 per side.
* the footstep map over the step commands ``(dphi, l, s)``: robot.step_map.
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np

from robot.biped import Biped, Touchdown
from robot.identified import Identified
from robot.step_map import identify_step_map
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


def identify(*, steps: int = 400, eps: float = 0.02) -> Identified:
    """Run the whole identification (stride model, then the footstep map over the step
    commands under it, robot.step_map)."""
    # Independent of any previously shipped file, and with the push correction off while its
    # zero (the nominal capture-point error) is measured.
    probe = Biped(stride_model=StrideModel(), stride=StrideConfig(foothold_gain=0, state_blend=0))
    stride = identify_stride_model(probe, eps=eps)
    a_xi, b_xi = linearize_capture_point_map(probe)
    biped = Biped(stride_model=stride)
    fmap, record = identify_step_map(biped, steps=steps)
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
