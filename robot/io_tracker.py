"""The biped's second low-level mode, ``Biped(tracker="io")``: stance-constrained computed
torque (the paper's Section IV-B input-output linearization) with a joint PD beside it.

Outputs: the 15 actuated joint angles minus their references, ``y = q_a - q_d`` [rad]. ``q_d``
is the servo mode's pattern (ZMP-preview CoM and the swing foot's virtual constraints
``y^d + y^b``, eq. 22, through the exact leg IK) passed through a critically damped
second-order filter (``IoConfig.reference_filter``), which also gives ``qd_d`` and ``qdd_d``.
With the supporting feet held by rigid contact (``J_c qdd = -Jdot_c qd``), the floating-base
dynamics

    M(q) qdd + h(q, qd) = S^T tau + J_c^T f_c                    (h = C qd + G - passive)

are inverted for the torque that makes ``ydd = -Kd yd - Kp y`` (``Kp = omega^2``,
``Kd = 2 zeta omega``): a least-squares problem in ``(qdd, f_c)`` with the 6 unactuated rows
and the contact rows as equalities, and each sole's centre of pressure bounded (violated
bounds become equalities for another pass; a double-support foot whose normal force comes out
negative is released). In single support the inversion is exact as the force weight goes to
0 with the CoP inside its bounds (the default weight trades a little output acceleration for
smaller sole moments); a double support's closed chain cannot give all 15 joint
accelerations, so they are met in least squares. It is solved every physics step (2 ms)
between ``mj_step1`` and ``mj_step2`` from MuJoCo's own ``mj_fullM``, ``qfrc_bias``,
``mj_jacBody`` and ``mj_jacDot``.

The actuators are torque motors (``io_model``) that also carry a joint PD, ``force = tau +
kp (q_d - q) + kv (qd_d - qd)``, which MuJoCo's implicitfast integrator treats implicitly.
What was measured (2 ms step, this robot; see docs/fidelity.md, IV-B): the pure law (PD 0)
rings at the period of two physics steps and falls within 0.1-1 s for every ``omega`` in
5-60 rad/s, because the rigid-contact model sees the whole body's inertia behind a stance
ankle while the real foot rocks on its soft contact with only its own; without the reference
filter the pattern's start (preview CoM accelerating at ~8 m/s^2) and touchdown transients ask
for centres of pressure outside the soles. So the default is a hybrid: computed torque at a
low ``omega`` (10 rad/s) plus a joint PD at a third of the servo mode's stiffness (1000/40).

The soles also bound the yaw moment about their centre, ``|M_z| <= yaw_moment F_z`` with
``yaw_moment`` 0.03 m, the soles' torsional friction until session 9 and half of it since
(0.06 m, robot/biped.xml: a margin; the figures below were measured at 0.03 m; at 0.06 m,
unbounded, the robot held +-0.3 rad/step for 30 steps but fell at +0.2 at step 3,
tests/test_robot_io.py). Unbounded, the rigid
contact hands a turning step's swing-leg reaction to the stance sole as yaw moments of
0.08-0.18 N m per N of normal force; at 0.39 s a step the stance foot spun at up to 5 rad/s and
the robot fell under constant turns of +0.2 (step 16) and +0.3 rad/step (step 7). Bounded, it
holds +-0.1 / 0.2 / 0.3 rad/step for 30 steps and random step commands; at 0.05 m it fell at
-0.2 rad/step (step 12).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.errors import check

N_BASE = 6  # free-joint velocity coordinates
MOMENT_WEIGHT = 1.0 / 0.065**2  # [1/m^2]: a foot moment over the sole's half width (0.065 m)


@dataclass(frozen=True)
class IoConfig:
    """The io mode's gains (defaults: the hybrid that walks, see the module docstring).

    Attributes:
        omega: natural frequency of the computed-torque output loop ``ydd = -Kd yd - Kp y``
            [rad/s] (``Kp = omega^2``, ``Kd = 2 zeta omega``); 0 leaves only feed-forward.
        zeta: its damping ratio [-].
        joint_kp: joint stiffness inside each actuator [N m/rad] (0: a pure torque motor).
        joint_kv: joint damping inside each actuator [N m s/rad]; MuJoCo integrates it
            implicitly, which is what keeps the stance foot's fast rocking mode stable.
        reference_filter: natural frequency of the critically damped second-order filter the
            pattern's joint references pass through [rad/s]; it supplies ``q_d, qd_d, qdd_d``.
            0 uses the raw 100 Hz references with finite-difference derivatives.
        contact_damping: foot-velocity feedback in the contact rows, ``J_c qdd = -Jdot_c qd -
            contact_damping J_c qd`` [1/s].
        force_weight: weight of ``|f_c|^2`` (moments scaled by the sole's half width) against
            the output accelerations' residual [(rad/s^2 / N)^2]. It picks a double support's
            internal force, and in single support it trades output accelerations for smaller
            sole moments: at 1e-9 (a near-exact inversion) the robot fell within 20 steps.
        cop_margin: fraction of each sole's half length and half width the centre of pressure
            may use [-].
        sole_passes: active-set passes that turn violated sole bounds into equalities.
        yaw_moment: largest yaw moment about each sole's centre per newton of its normal force
            [m], a sole bound like the centre of pressure's (0: unbounded); the default is
            half the soles' torsional friction (module docstring).
    """

    omega: float = 10.0
    zeta: float = 1.0
    joint_kp: float = 1000.0
    joint_kv: float = 40.0
    reference_filter: float = 30.0
    contact_damping: float = 20.0
    force_weight: float = 1e-6
    cop_margin: float = 0.8
    sole_passes: int = 3
    yaw_moment: float = 0.03

    def __post_init__(self) -> None:
        # Kd dt < 2 at the 2 ms step keeps the explicit loop stable with a wide margin.
        check(0 <= self.omega <= 150, "IoConfig.omega", self.omega, "must be in [0, 150] rad/s")
        check(0 < self.zeta <= 3, "IoConfig.zeta", self.zeta, "must be in (0, 3]")
        check(self.joint_kp >= 0, "IoConfig.joint_kp", self.joint_kp, "must be >= 0")
        check(self.joint_kv >= 0, "IoConfig.joint_kv", self.joint_kv, "must be >= 0")
        check(
            0 <= self.reference_filter <= 200,
            "IoConfig.reference_filter",
            self.reference_filter,
            "must be in [0, 200] rad/s",
        )
        check(
            0 <= self.contact_damping <= 200,
            "IoConfig.contact_damping",
            self.contact_damping,
            "must be in [0, 200] 1/s",
        )
        check(
            0 < self.force_weight <= 1.0,
            "IoConfig.force_weight",
            self.force_weight,
            "must be in (0, 1]",
        )
        check(0 < self.cop_margin <= 1, "IoConfig.cop_margin", self.cop_margin, "must be in (0, 1]")
        check(
            0 <= self.yaw_moment <= 1,
            "IoConfig.yaw_moment",
            self.yaw_moment,
            "must be in [0, 1] m (0: unbounded)",
        )
        check(
            0 <= self.sole_passes <= 10,
            "IoConfig.sole_passes",
            self.sole_passes,
            "must be in [0, 10]",
        )

    @property
    def kp(self) -> float:
        """``omega^2`` [1/s^2]."""
        return self.omega**2

    @property
    def kd(self) -> float:
        """``2 zeta omega`` [1/s]."""
        return 2.0 * self.zeta * self.omega


def _equality_least_squares(
    weight: np.ndarray, target: np.ndarray, a: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """``argmin_z sum weight (z - target)^2  s.t.  a z = b`` by its KKT system (n,)."""
    n, m = len(weight), len(b)
    kkt = np.zeros((n + m, n + m))
    kkt[np.arange(n), np.arange(n)] = weight
    kkt[:n, n:] = a.T
    kkt[n:, :n] = a
    rhs = np.concatenate((weight * target, b))
    try:
        return np.linalg.solve(kkt, rhs)[:n]
    except np.linalg.LinAlgError:  # redundant active rows (e.g. a foot forced unloaded twice)
        return np.linalg.lstsq(kkt, rhs, rcond=None)[0][:n]


def io_model(path: str, *, kp: float = 0.0, kv: float = 0.0) -> mujoco.MjModel:
    """The MJCF at ``path`` with every position servo turned into a torque motor (gear 1) whose
    force range is the servo's [N m]; nothing else changes (one source of truth).

    ``kp`` [N m/rad] and ``kv`` [N m s/rad] > 0 add a joint PD inside the actuator, ``force =
    ctrl - kp q - kv qd`` (so ``ctrl = tau_ff + kp q_d + kv qd_d``), which MuJoCo's implicitfast
    integrator treats implicitly; 0 gives a pure torque motor.
    """
    spec = mujoco.MjSpec.from_file(path)
    for act in spec.actuators:
        limit = np.array(act.forcerange, dtype=float)
        check(
            limit[1] > limit[0],
            f"actuator {act.name} forcerange",
            limit.tolist(),
            "must be set (the motor's torque limit comes from it)",
        )
        act.set_to_motor()
        if kp > 0 or kv > 0:
            act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            act.biasprm[:3] = (0.0, -kp, -kv)
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        else:
            act.ctrlrange = limit
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = limit
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return spec.compile()


class IoTracker:
    """Computes and applies the torque every physics step (see the module docstring).

    References arrive once per pattern tick (``Biped`` control period ``dt``): ``q_k``, the
    target for the end of the tick. Within the tick the raw reference moves linearly from
    ``q_{k-1}`` to ``q_k``; the filter (``IoConfig.reference_filter``) integrates toward it at
    every physics step and its state is the tracked ``(q_d, qd_d)``, its acceleration ``qdd_d``.
    """

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, config: IoConfig | None = None
    ) -> None:
        self.config = config or IoConfig()
        self.model, self.data = model, data
        nv, nu = model.nv, model.nu
        check(nv == N_BASE + nu, "model.nv", nv, f"must be 6 + nu = {N_BASE + nu}")
        self._dof = np.array([model.jnt_dofadr[model.actuator_trnid[i, 0]] for i in range(nu)])
        check(
            bool(np.all(self._dof == np.arange(N_BASE, nv))),
            "actuator joints",
            self._dof.tolist(),
            "must drive the hinges in qvel order",
        )
        self._qadr = np.array([model.jnt_qposadr[model.actuator_trnid[i, 0]] for i in range(nu)])
        self._low, self._high = model.actuator_forcerange[:, 0], model.actuator_forcerange[:, 1]
        # Each foot body's sole: the site on it and its box geom's half extents (x, y) [m].
        self._sole: dict[int, tuple[int, float, float]] = {}
        for site in range(model.nsite):
            body = int(model.site_bodyid[site])
            boxes = [
                g
                for g in range(model.ngeom)
                if model.geom_bodyid[g] == body and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
            ]
            if boxes:
                half = model.geom_size[boxes[0]]
                self._sole[body] = (site, float(half[0]), float(half[1]))
        self._mass = np.zeros((nv, nv))
        self._jacp, self._jacr = np.zeros((3, nv)), np.zeros((3, nv))
        self._jdp, self._jdr = np.zeros((3, nv)), np.zeros((3, nv))
        self.reset(data.qpos[self._qadr].copy())

    def reset(self, q: np.ndarray) -> None:
        """Hold the reference ``q`` (15,) [rad] at rest."""
        self._q_prev = np.array(q, dtype=float)
        self._v_prev = np.zeros_like(self._q_prev)
        self._qf, self._vf = self._q_prev.copy(), np.zeros_like(self._q_prev)
        self.last_tau = np.zeros_like(self._q_prev)
        self.last_force = np.zeros(0)

    def get_state(self) -> tuple[np.ndarray, ...]:
        return self._q_prev.copy(), self._v_prev.copy(), self._qf.copy(), self._vf.copy()

    def set_state(self, state: tuple[np.ndarray, ...]) -> None:
        self._q_prev, self._v_prev, self._qf, self._vf = (x.copy() for x in state)

    def output_error(self) -> np.ndarray:
        """The tracked outputs ``y = q_a - q_d`` (15,) [rad] against the filtered reference
        (the raw one when the filter is off)."""
        q_d = self._qf if self.config.reference_filter > 0 else self._q_prev
        return self.data.qpos[self._qadr] - q_d

    def track(self, q_target: np.ndarray, dt: float, n_sub: int, support: list[int]) -> float:
        """Step the physics ``n_sub`` times over ``dt`` [s] toward ``q_target`` (15,) [rad] with
        the feet bodies ``support`` held; returns the wall time spent in MuJoCo's step [s]."""
        m, d, cfg = self.model, self.data, self.config
        v = (q_target - self._q_prev) / dt
        acc = (v - self._v_prev) / dt
        h = dt / n_sub
        wall = 0.0
        for i in range(n_sub):
            start = time.perf_counter()
            mujoco.mj_step1(m, d)
            wall += time.perf_counter() - start
            raw = self._q_prev + i * h * v
            if cfg.reference_filter > 0:
                w = cfg.reference_filter
                af = w * w * (raw - self._qf) - 2.0 * w * self._vf
                q_d, qd_d, qdd_d = self._qf, self._vf, af
            else:
                q_d, qd_d, qdd_d = raw, v, acc
            tau = self.torque(q_d, qd_d, qdd_d, support)
            d.ctrl[:] = tau + cfg.joint_kp * q_d + cfg.joint_kv * qd_d
            if cfg.reference_filter > 0:
                self._vf = self._vf + h * af
                self._qf = self._qf + h * self._vf
            start = time.perf_counter()
            mujoco.mj_step2(m, d)
            wall += time.perf_counter() - start
        self._q_prev, self._v_prev = np.array(q_target, dtype=float), v
        return wall

    def _sole_rows(self, support: list[int], nv: int) -> np.ndarray:
        """(4 per foot, nv + 6 per foot) rows ``G`` with ``G z <= 0`` iff every foot's centre of
        pressure lies within ``cop_margin`` of its sole (which also makes its normal force >= 0);
        with ``yaw_moment > 0`` two more per foot bound its yaw moment about the sole centre.

        The wrench ``(F, M)`` on foot i acts at its body origin p (world frame); about the sole
        centre s it is ``M_s = M + (p - s) x F``; in the foot frame R the CoP is
        ``(-M_s,y / F_z, M_s,x / F_z)``.
        """
        d, c, yaw = self.data, self.config.cop_margin, self.config.yaw_moment
        per = 6 if yaw > 0 else 4
        rows = np.zeros((per * len(support), nv + 6 * len(support)))
        for i, body in enumerate(support):
            site, half_x, half_y = self._sole[body]
            rot = d.xmat[body].reshape(3, 3)
            r = d.xpos[body] - d.site_xpos[site]
            cross = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
            fz = np.concatenate((rot[:, 2], np.zeros(3)))  # local normal force
            mx = np.concatenate((rot[:, 0] @ cross, rot[:, 0]))  # local moment about s
            my = np.concatenate((rot[:, 1] @ cross, rot[:, 1]))
            o = nv + 6 * i
            rows[per * i + 0, o : o + 6] = -my - c * half_x * fz
            rows[per * i + 1, o : o + 6] = my - c * half_x * fz
            rows[per * i + 2, o : o + 6] = mx - c * half_y * fz
            rows[per * i + 3, o : o + 6] = -mx - c * half_y * fz
            if yaw > 0:  # |M_s,z| <= yaw F_z
                mz = np.concatenate((rot[:, 2] @ cross, rot[:, 2]))
                rows[per * i + 4, o : o + 6] = mz - yaw * fz
                rows[per * i + 5, o : o + 6] = -mz - yaw * fz
        return rows

    def torque(
        self, q_d: np.ndarray, qd_d: np.ndarray, qdd_d: np.ndarray, support: list[int]
    ) -> np.ndarray:
        """Computed torque (15,) [N m] for references ``q_d`` [rad], ``qd_d`` [rad/s], ``qdd_d``
        [rad/s^2] (15,) with the feet bodies ``support`` in rigid contact.

        Solves  min |qdd_a - a_d|^2 + w |f|^2  s.t.  M_u qdd - J_u^T f = -h_u  (the 6 unactuated
        rows) and  J_c qdd = -Jdot_c qd - c J_c qd,  with ``a_d = qdd_d + Kd (qd_d - qd_a) + Kp
        (q_d - q_a)``; sole bounds a solution breaks become equalities for another pass (at most
        ``sole_passes``), and a foot of a double support whose normal force comes out negative is
        released (its joints become plain outputs). Then ``tau = M_a qdd + h_a - J_a^T f``.
        Needs the position and velocity stages (``mj_step1`` or ``mj_forward``) done.
        """
        cfg, m, d = self.config, self.model, self.data
        mujoco.mj_fullM(m, d, self._mass)
        bias = d.qfrc_bias - d.qfrc_passive
        a_d = qdd_d + cfg.kd * (qd_d - d.qvel[N_BASE:]) + cfg.kp * (q_d - d.qpos[self._qadr])
        support = list(support)
        qdd, f = self._solve(a_d, bias, support)
        if len(support) == 2:
            normal = [
                self._normal_force(body, f[6 * i : 6 * i + 6]) for i, body in enumerate(support)
            ]
            if min(normal) < 0.0:
                support.pop(int(np.argmin(normal)))
                qdd, f = self._solve(a_d, bias, support)
        jc = self._contact_jacobian(support)
        tau = self._mass[N_BASE:] @ qdd + bias[N_BASE:] - jc[:, N_BASE:].T @ f
        self.last_force = f
        self.last_support = support
        self.last_tau = np.clip(tau, self._low, self._high)
        return self.last_tau

    def _normal_force(self, body: int, wrench: np.ndarray) -> float:
        """Normal force [N] of a foot wrench (6,) in its sole frame."""
        return float(self.data.xmat[body].reshape(3, 3)[:, 2] @ wrench[:3])

    def _contact_jacobian(self, support: list[int]) -> np.ndarray:
        """(6 per foot, nv) spatial Jacobians of the feet bodies (origin, world frame)."""
        rows = []
        for body in support:
            mujoco.mj_jacBody(self.model, self.data, self._jacp, self._jacr, body)
            rows.append(np.vstack((self._jacp, self._jacr)))
        return np.vstack(rows) if rows else np.zeros((0, self.model.nv))

    def _solve(
        self, a_d: np.ndarray, bias: np.ndarray, support: list[int]
    ) -> tuple[np.ndarray, np.ndarray]:
        """(qdd (nv,) [rad/s^2 or m/s^2], f (6 per foot,) [N, N m]) of :meth:`torque`."""
        cfg, m, d = self.config, self.model, self.data
        nv, nu = m.nv, m.nu
        qd = d.qvel
        jc = self._contact_jacobian(support)
        rhs = []
        for i, body in enumerate(support):
            mujoco.mj_jacDot(m, d, self._jdp, self._jdr, d.xpos[body], body)
            jdot = np.vstack((self._jdp, self._jdr))
            rhs.append(-jdot @ qd - cfg.contact_damping * (jc[6 * i : 6 * i + 6] @ qd))
        nc = jc.shape[0]
        nz = nv + nc
        cons = np.zeros((N_BASE + nc, nz))
        cons[:N_BASE, :nv] = self._mass[:N_BASE]
        cons[:N_BASE, nv:] = -jc[:, :N_BASE].T
        cons[N_BASE:, :nv] = jc
        cons_rhs = np.concatenate((-bias[:N_BASE], *rhs))
        # Moments cost as much as the forces that would make them over the sole's half width,
        # so double support splits the load by forces (as the soles can) rather than by ankle
        # moments that would tip a foot.
        wrench = np.array([1.0, 1.0, 1.0, MOMENT_WEIGHT, MOMENT_WEIGHT, MOMENT_WEIGHT])
        weight = np.concatenate(
            (np.full(N_BASE, 1e-9), np.ones(nu), cfg.force_weight * np.tile(wrench, nc // 6))
        )
        target = np.zeros(nz)
        target[N_BASE:nv] = a_d
        sole = self._sole_rows(support, nv)  # (4 or 6 per foot, nz): sole @ z <= 0
        active = np.zeros(len(sole), dtype=bool)
        for _ in range(cfg.sole_passes + 1):
            z = _equality_least_squares(
                weight,
                target,
                np.vstack((cons, sole[active])),
                np.concatenate((cons_rhs, np.zeros(int(active.sum())))),
            )
            violated = (sole @ z > 1e-9) & ~active
            if not violated.any():
                break
            active |= violated
        return z[:nv], z[nv:]
