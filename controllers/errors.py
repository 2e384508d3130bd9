"""The exception tree every stepsafe package raises from.

The CLI turns any :class:`StepsafeError` into one line on stderr and exit code 2, so the
message must stand on its own: name the parameter (or file and field), the value, and what
was expected.
"""

from __future__ import annotations


class StepsafeError(Exception):
    """Base of every error stepsafe raises on purpose."""


class ParameterError(StepsafeError, ValueError):
    """A parameter is out of range, of the wrong shape, or inconsistent with another.

    Raised at construction time, never mid-solve.
    """


def check(condition: bool, name: str, value: object, expected: str) -> None:
    """Raise :class:`ParameterError` as ``"{name} = {value}: {expected}"`` unless ``condition``."""
    if not condition:
        raise ParameterError(f"{name} = {value!r}: {expected}")
