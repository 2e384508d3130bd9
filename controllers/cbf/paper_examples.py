"""The paper's examples of Section III-B: the linear system (18) and the nonlinear system (19).

Both share the safe set ``h(x) = x_1 - 1.5 >= 0`` (H = [1, 0], F = -1.5).
"""

from __future__ import annotations

import numpy as np

from controllers.cbf.dcbf import AffineSafeSet
from controllers.cbf.systems import ControlAffineSystem, LinearSystem

A_18 = np.array([[1.0, 2.0], [2.0, 2.0]])
D_18 = np.array([[1.0], [2.0]])
H_18 = np.array([1.0, 0.0])
F_18 = -1.5


def system_18() -> LinearSystem:
    """Eq. (18): ``x+ = A x + D u`` with ``A = [[1, 2], [2, 2]]``, ``D = [1, 2]^T``."""
    return LinearSystem(A_18, D_18)


def _f_19(x: np.ndarray) -> np.ndarray:
    x1, x2 = x
    return np.array([np.sin(x1) + x1 + 2.0 * x2, np.sin(x2) + 2.0 * x1 + 2.0 * x2])


def _jacobian_19(x: np.ndarray) -> np.ndarray:
    x1, x2 = x
    return np.array([[np.cos(x1) + 1.0, 2.0], [2.0, np.cos(x2) + 2.0]])


def system_19() -> ControlAffineSystem:
    """Eq. (19) as printed: ``x1+ = sin x1 + x1 + 2 x2 + u``, ``x2+ = sin x2 + 2 x1 + 2 x2 + 2 u``.

    Its Jacobian at the origin is ``A_18 + I`` = [[2, 2], [2, 3]], not ``A_18`` as the paper says
    (docs/fidelity.md); g = D_18 is constant, so the CBF-CLF program stays a convex QCQP.
    """
    return ControlAffineSystem(f=_f_19, g=lambda x: D_18, n=2, m=1, jacobian_f=_jacobian_19)


def safe_set_18() -> AffineSafeSet:
    """``h(x) = H x + F = x_1 - 1.5`` (eq. 18)."""
    return AffineSafeSet(H_18, F_18)
