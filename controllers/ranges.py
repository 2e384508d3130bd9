"""Parameter ranges, declared once next to the dataclass that owns the parameter.

A :class:`Range` is an interval of finite reals with open or closed ends. The dataclass checks
its fields with :meth:`Range.check`; the scene format (``app.scenes.format``) builds its schema
nodes from the same objects (:meth:`Range.bounds`), and the web GUI takes its slider and number
limits from :attr:`Range.lower` / :attr:`Range.upper`. So a bound is stated in one place and the
file format, the JSON Schema, the GUI and the library agree on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controllers.errors import ParameterError


@dataclass(frozen=True)
class Range:
    """The finite reals ``x`` with ``x > gt``, ``x >= ge``, ``x < lt`` and ``x <= le`` (each
    bound optional; at most one lower and one upper)."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None

    def __post_init__(self) -> None:
        if self.gt is not None and self.ge is not None:
            raise ParameterError(f"Range(gt={self.gt}, ge={self.ge}): at most one lower bound")
        if self.lt is not None and self.le is not None:
            raise ParameterError(f"Range(lt={self.lt}, le={self.le}): at most one upper bound")

    @property
    def lower(self) -> float | None:
        """The lower bound (open or closed), or None."""
        return self.ge if self.ge is not None else self.gt

    @property
    def upper(self) -> float | None:
        """The upper bound (open or closed), or None."""
        return self.le if self.le is not None else self.lt

    def bounds(self) -> dict[str, float]:
        """The bounds that are set, as keyword arguments (``{"gt": 0.0, "le": 1.0}``)."""
        names = ("gt", "ge", "lt", "le")
        return {k: getattr(self, k) for k in names if getattr(self, k) is not None}

    def describe(self) -> str:
        """What a value must be: ``"must be in (0, 1]"``, ``"must be >= 0.01"``, ..."""
        lo, hi = self.lower, self.upper
        if lo is not None and hi is not None:
            left, right = "(" if self.gt is not None else "[", ")" if self.lt is not None else "]"
            return f"must be in {left}{lo:g}, {hi:g}{right}"
        words = ((">", self.gt), (">=", self.ge), ("<", self.lt), ("<=", self.le))
        return next((f"must be {w} {b:g}" for w, b in words if b is not None), "must be finite")

    def contains(self, x: float) -> bool:
        """Whether ``x`` is a finite number within the bounds."""
        return (
            math.isfinite(x)
            and (self.gt is None or x > self.gt)
            and (self.ge is None or x >= self.ge)
            and (self.lt is None or x < self.lt)
            and (self.le is None or x <= self.le)
        )

    def problem(self, x: float) -> str | None:
        """What is wrong with ``x`` (``"must be finite"`` or :meth:`describe`), or None."""
        if not math.isfinite(x):
            return "must be finite"
        return None if self.contains(x) else self.describe()

    def check(self, name: str, value: float) -> None:
        """Raise :class:`ParameterError` ``"{name} = {value}: must be ..."`` unless in range."""
        try:
            problem = self.problem(float(value))
        except (TypeError, ValueError):
            problem = "must be a number"
        if problem is not None:
            raise ParameterError(f"{name} = {value!r}: {problem}")
