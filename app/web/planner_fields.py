"""The planner panel's fields, read off :class:`~controllers.navigation.config.PlannerConfig`.

The panel offers every parameter the planner declares, so a field added to the config (a
planner mode, a horizon, a fixed step length) shows up without a change here: a ``float`` or
``int`` field is a text box (``float | None``: an empty box is ``None``), a ``Literal`` field a
dropdown of its values. The config's own ``__post_init__`` and its ranges
(:data:`~controllers.navigation.config.PLANNER_RANGES`) validate what is typed; this module
only turns text into the field's type and back, naming the field when it cannot.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass
from functools import cache

from controllers.errors import ParameterError
from controllers.navigation.config import PlannerConfig

NONE_TEXT = ""
"""What a ``float | None`` field shows for ``None`` (and what clears it)."""

LABELS = {
    "gamma": "gamma (0, 1]",
    "p": "p (CLF slack weight)",
    "dphi_max": "dphi_max [rad]",
    "margin": "margin [m]",
    "heading_weight": "heading_weight [m^2/rad^2]",
    "lookahead": "lookahead [m]",
    "footprint": "footprint [m]",
    "horizon": "horizon [steps]",
    "speed_uncertainty": "speed_uncertainty [m/s]",
    "step_length": "step_length [m] (empty: nominal)",
}
"""Labels with units for the fields that have them; any other field is labelled by its name
(an optional one with ``(empty: none)``)."""


@dataclass(frozen=True)
class PlannerField:
    """One parameter of the planner as the panel shows it.

    Attributes:
        name: the config's field name.
        label: what the panel calls it.
        kind: ``"float"``, ``"int"`` or ``"choice"``.
        optional: ``None`` is allowed (an empty text box).
        options: a choice's values (empty otherwise).
    """

    name: str
    label: str
    kind: str
    optional: bool = False
    options: tuple[str, ...] = ()

    def format(self, value: object) -> str:
        """``value`` as the field shows it (numbers to 6 significant digits)."""
        if value is None:
            return NONE_TEXT
        if self.kind == "choice":
            return str(value)
        return f"{value:.6g}" if self.kind == "float" else str(int(value))  # type: ignore[arg-type]

    def kind_problem(self, value: object) -> str | None:
        """Why ``value`` (sent by an edit, of any type) is not of this field's kind, or None.
        Its range is the config's to check."""
        if value is None:
            return None if self.optional else "must not be empty"
        if self.kind == "choice":
            return None if isinstance(value, str) else f"expected one of {', '.join(self.options)}"
        if isinstance(value, bool) or not isinstance(value, int | float):
            return "must be a finite number"
        try:
            finite = math.isfinite(float(value))
        except OverflowError:
            finite = False
        if not finite:
            return "must be a finite number"
        if self.kind == "int" and not isinstance(value, int):
            return "must be a whole number"
        return None

    def parse(self, text: str) -> object:
        """The value typed as ``text``; a :class:`~controllers.errors.ParameterError` naming
        the field and the text when it is not of the field's kind. Ranges are the config's to
        check."""
        s = str(text).strip()
        if self.kind == "choice":
            if s not in self.options:
                raise ParameterError(
                    f"{self.label} = {s!r}: expected one of {', '.join(self.options)}"
                )
            return s
        if s == NONE_TEXT and self.optional:
            return None
        try:
            value = float(s)
        except ValueError:
            raise ParameterError(f"{self.label} = {s!r}: not a number") from None
        if not math.isfinite(value):
            raise ParameterError(f"{self.label} = {s!r}: must be a finite number")
        if self.kind == "int":
            if value != int(value):
                raise ParameterError(f"{self.label} = {s!r}: must be a whole number")
            return int(value)
        return value


def _field(name: str, hint: object) -> PlannerField | None:
    """The panel field of a config field annotated ``hint`` (None: not shown, e.g. a bool)."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) is typing.Literal:
        return PlannerField(name, LABELS.get(name, name), "choice", options=tuple(map(str, args)))
    optional = False
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        rest = [a for a in args if a is not type(None)]
        if len(rest) != 1:
            return None
        optional, hint = len(rest) < len(args), rest[0]
    if hint not in (float, int):
        return None
    label = LABELS.get(name, name + (" (empty: none)" if optional else ""))
    return PlannerField(name, label, "float" if hint is float else "int", optional)


@cache
def planner_fields(config_type: type = PlannerConfig) -> tuple[PlannerField, ...]:
    """The fields of ``config_type`` (a :class:`PlannerConfig`), in declaration order."""
    hints = typing.get_type_hints(config_type)
    out = (_field(f.name, hints[f.name]) for f in dataclasses.fields(config_type))
    return tuple(f for f in out if f is not None)


def config_values(config: PlannerConfig) -> dict[str, str]:
    """Every panel field of ``config``, formatted as the panel shows it."""
    return {f.name: f.format(getattr(config, f.name)) for f in planner_fields(type(config))}
