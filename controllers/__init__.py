"""Discrete-time control Lyapunov and control barrier functions (Agrawal & Sreenath, RSS 2017)."""

from controllers.errors import ParameterError, StepsafeError

__all__ = ["ParameterError", "StepsafeError"]
