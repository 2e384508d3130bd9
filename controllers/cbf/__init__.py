"""The discrete-time CLF/CBF library of Sections II-III: systems, D-CLF, D-CBFs, program
(14)/(17), its solvers and the paper's examples."""

from controllers.cbf.closed_loop import Trajectory, simulate
from controllers.cbf.dcbf import AffineRow, AffineSafeSet, ExponentialCBF, ReciprocalCBF
from controllers.cbf.dclf import QuadraticCLF, QuadraticRow, dare_matrix, lyapunov_matrix
from controllers.cbf.problem import CbfClfProgram
from controllers.cbf.program import CbfClfConfig, CbfClfController, CbfClfResult
from controllers.cbf.systems import ControlAffineSystem, LinearSystem
from controllers.errors import ParameterError, StepsafeError
from controllers.results import Fallback, Status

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
