"""Discrete-time control Lyapunov and control barrier functions (Agrawal & Sreenath, RSS 2017)."""

from controllers.cbf_clf import CbfClfConfig, CbfClfController, CbfClfProgram, CbfClfResult
from controllers.closed_loop import Trajectory, simulate
from controllers.dcbf import AffineRow, AffineSafeSet, ExponentialCBF, ReciprocalCBF
from controllers.dclf import QuadraticCLF, QuadraticRow, dare_matrix, lyapunov_matrix
from controllers.errors import ParameterError, StepsafeError
from controllers.results import Fallback, Status
from controllers.systems import ControlAffineSystem, LinearSystem

__all__ = [
    "AffineRow",
    "AffineSafeSet",
    "CbfClfConfig",
    "CbfClfController",
    "CbfClfProgram",
    "CbfClfResult",
    "ControlAffineSystem",
    "ExponentialCBF",
    "Fallback",
    "LinearSystem",
    "ParameterError",
    "QuadraticCLF",
    "QuadraticRow",
    "ReciprocalCBF",
    "Status",
    "StepsafeError",
    "Trajectory",
    "dare_matrix",
    "lyapunov_matrix",
    "simulate",
]
