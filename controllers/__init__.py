"""Discrete-time control Lyapunov and control barrier functions (Agrawal & Sreenath, RSS 2017).

The navigation planner lives in :mod:`controllers.planner` (not re-exported here: it imports
:mod:`robot.footstep_map`, which imports this package).
"""

from controllers.cbf_clf import CbfClfConfig, CbfClfController, CbfClfProgram, CbfClfResult
from controllers.closed_loop import Trajectory, simulate
from controllers.dcbf import AffineRow, AffineSafeSet, ExponentialCBF, ReciprocalCBF
from controllers.dclf import QuadraticCLF, QuadraticRow, dare_matrix, lyapunov_matrix
from controllers.errors import ParameterError, StepsafeError
from controllers.obstacles import ConstantVelocity, Ellipse, Obstacle, Static, Waypoints
from controllers.paths import FunctionPath, PolylinePath
from controllers.results import Fallback, Status
from controllers.systems import ControlAffineSystem, LinearSystem

__all__ = [
    "AffineRow",
    "AffineSafeSet",
    "CbfClfConfig",
    "CbfClfController",
    "CbfClfProgram",
    "CbfClfResult",
    "ConstantVelocity",
    "ControlAffineSystem",
    "Ellipse",
    "ExponentialCBF",
    "Fallback",
    "FunctionPath",
    "LinearSystem",
    "Obstacle",
    "ParameterError",
    "PolylinePath",
    "QuadraticCLF",
    "QuadraticRow",
    "ReciprocalCBF",
    "Static",
    "Status",
    "StepsafeError",
    "Trajectory",
    "Waypoints",
    "dare_matrix",
    "lyapunov_matrix",
    "simulate",
]
