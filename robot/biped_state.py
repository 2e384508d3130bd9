"""Save and restore a :class:`robot.biped.Biped` exactly, for finite differences of the
simulation (the stride model's identification, eqs. 23-24, and the footstep map's).

A snapshot holds the MuJoCo integration state, the gait's and the stride controller's state and
the biped's own fields a rollout changes; rollouts from a restored snapshot are bit-identical
(tested).
"""

from __future__ import annotations

import mujoco
import numpy as np


class BipedState:
    """Mixin of :class:`robot.biped.Biped`: :meth:`get_state` / :meth:`set_state`."""

    # The Biped's own fields a rollout changes (besides MuJoCo, gait, stride and io state).
    _STATE = (
        "_command",
        "_in_place",
        "_length",
        "_side",
        "_side_step",
        "_desired_next",
        "fallen",
        "step_index",
        "_heading",
        "_foot_shift",
    )

    def get_state(self) -> tuple:
        """Everything a rollout changes: MuJoCo state and the controllers' state."""
        m, d = self.model, self.data
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        buf = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, buf, spec)
        return (
            buf,
            self.gait.get_state(),
            self.stride.state(),
            tuple(getattr(self, name) for name in self._STATE),
            self.last_touchdown,
            self._push_until,
            (self._q_ref.copy(), None if self.io is None else self.io.get_state()),
        )

    def set_state(self, state: tuple) -> None:
        """Restore a :meth:`get_state` snapshot (bit-identical rollouts follow)."""
        m, d = self.model, self.data
        buf, gait, stride, misc, last, push, (q_ref, io) = state
        mujoco.mj_setState(m, d, buf, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, d)
        self.gait.set_state(gait)
        self.stride.set_state(stride)
        for name, value in zip(self._STATE, misc, strict=True):
            setattr(self, name, value)
        self.last_touchdown = last
        self._push_until = push
        self._q_ref = q_ref.copy()
        if self.io is not None:
            self.io.set_state(io)
