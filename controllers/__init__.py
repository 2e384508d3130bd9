"""Discrete-time control Lyapunov and control barrier functions (Agrawal & Sreenath, RSS 2017)."""

from controllers.errors import ParameterError, StepsafeError
from controllers.results import Fallback, Status

__all__ = ["Fallback", "ParameterError", "Status", "StepsafeError"]
