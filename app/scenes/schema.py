"""Validation of scene documents against the pydantic models of :mod:`app.scenes.format`, with
errors as precise as a hand-written validator's, and the JSON Schema of the same models.

Errors name the file, the field path, the value and what was expected, e.g.
``crowd.toml: obstacles[3].semi_axes[1] = -0.2: must be >= 0.01``. Unknown keys are errors.
Of all errors pydantic finds, the one reported is the first a reader meets: at each table the
unknown keys, then the fields in declaration order, a whole array before its items.

Why pydantic (issue 9; it replaced a hand-written engine of schema nodes): the format is
declared as typed models whose bounds come from the library's ``Range`` objects, and pydantic
yields the checks, the located errors and the JSON Schema from them. Engine plus format went
from 567 lines (468 non-blank, non-comment) to 504 (409). pydantic's own messages
(``Input should be greater than 0``, a ``loc`` with the union tag inside it) are not precise
enough, so :func:`_message` turns every error type the models can raise into ``field = value:
expected``, and :func:`validate` picks the first error in reading order. Measured on 1,793
fuzzed documents (tests/test_cli_fuzz.py's generator), the old and the new validator gave the
same first message for all but one: a pair ``[[1.0, 2.0]]`` (one item, itself an array), where
the old one reported the pair's length and pydantic, which checks items before the length,
reports the item's type. The translation reads pydantic's error types and ``loc`` layout, so
the dependency is pinned to the tested minor version.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

from controllers.errors import ParameterError


class SceneError(ParameterError):
    """A scene file is missing, malformed, or violates the schema (the message names the field)."""


def format_value(value: object, limit: int = 60, _depth: int = 0) -> str:
    """A value as TOML would spell it, shortened to ``limit`` characters (and to a few levels
    of nesting, so a deeply nested array cannot exhaust the stack)."""
    if _depth > 8:
        text = "..."
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float):
        text = "nan" if math.isnan(value) else repr(value)
    elif isinstance(value, str):
        text = toml_string(value)
    elif isinstance(value, list | tuple):
        text = "[" + _join((format_value(v, limit, _depth + 1) for v in value), limit) + "]"
    elif isinstance(value, dict):
        items = (f"{k} = {format_value(v, limit, _depth + 1)}" for k, v in value.items())
        text = "{" + _join(items, limit) + "}"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _join(parts: Iterator[str], limit: int) -> str:
    """``", ".join(parts)``, stopping once it is longer than ``limit`` (a huge array)."""
    out, length = [], 0
    for part in parts:
        out.append(part)
        length += len(part) + 2
        if length > limit:
            out.append("...")
            break
    return ", ".join(out)


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string (quotes, backslashes and control characters escaped)."""
    out = ['"']
    for ch in text:
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _kind_name(value: object) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int | float):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


_TYPES = {
    "float_type": "a number",
    "int_type": "an integer",
    "bool_type": "true or false",
    "string_type": "a string",
    "list_type": "an array",
    "model_type": "a table",
    "model_attributes_type": "a table",
    "dict_type": "a table",
}
_BOUNDS = {
    "greater_than": ("gt", ">"),
    "greater_than_equal": ("ge", ">="),
    "less_than": ("lt", "<"),
    "less_than_equal": ("le", "<="),
}


def _strip(annotation: Any) -> tuple[Any, list[Any]]:
    """``annotation`` without ``Annotated`` (and ``X | None``), and the metadata it carried."""
    meta: list[Any] = []
    while True:
        if get_origin(annotation) is Annotated:
            annotation, *more = get_args(annotation)
            meta += [x for m in more for x in (m.metadata if isinstance(m, FieldInfo) else [m])]
        elif get_origin(annotation) in (Union, type(int | None)):
            args = [a for a in get_args(annotation) if a is not type(None)]
            if len(args) != 1:
                return annotation, meta
            annotation = args[0]
        else:
            return annotation, meta


def _variants(annotation: Any) -> dict[str, type[BaseModel]]:
    """Tag -> model of a ``kind``-tagged union (empty for anything else)."""
    annotation, _ = _strip(annotation)
    if get_origin(annotation) not in (Union, type(int | None)):
        return {}
    out = {}
    for arg in get_args(annotation):
        model, _ = _strip(arg)
        out[get_args(model.model_fields["kind"].annotation)[0]] = model
    return out


class _Step:
    """Where one ``loc`` of a pydantic error lands: its field path, the declared annotation
    and metadata there, the enclosing model and field, and a sort key in reading order."""

    def __init__(self, root: type[BaseModel], loc: tuple[Any, ...]) -> None:
        self.path, self.key, self.model, self.field = "", [], root, None
        annotation, self.meta = root, []
        parts = list(loc)
        while parts:
            part = parts.pop(0)
            annotation, _ = _strip(annotation)
            if isinstance(part, int):
                self.path += f"[{part}]"
                self.key.append(part)
                annotation = get_args(annotation)[0]
                self.meta = []
                continue
            self.model = annotation
            self.field = annotation.model_fields.get(part)
            self.path += f".{part}" if self.path else part
            if self.field is None:  # an unknown key: reported before the known ones
                self.key.append(-1)
                break
            self.key.append(list(annotation.model_fields).index(part))
            annotation, self.meta = self.field.annotation, list(self.field.metadata)
            tags = _variants(annotation)
            if tags and parts and parts[0] in tags:
                annotation = tags[parts.pop(0)]
        self.annotation, more = _strip(annotation)
        self.meta += more

    def lengths(self) -> tuple[int, int | None]:
        """The (min, max) number of items declared here (annotated_types ``MinLen``/``MaxLen``)."""
        lo = [m.min_length for m in self.meta if hasattr(m, "min_length")]
        hi = [m.max_length for m in self.meta if hasattr(m, "max_length")]
        return (lo[0] if lo else 0), (hi[0] if hi else None)


def _message(root: type[BaseModel], error: Any, source: str) -> SceneError:
    kind, ctx, value = error["type"], error.get("ctx", {}), error["input"]
    at = _Step(root, error["loc"])
    where = at.path or "<root>"

    def bad(expected: str) -> SceneError:
        return SceneError(f"{source}: {where} = {format_value(value)}: {expected}")

    def key(message: str) -> SceneError:
        return SceneError(f"{source}: {where}: {message}")

    def one_of(names: Any) -> str:
        return "must be one of " + ", ".join(toml_string(n) for n in names)

    if kind == "literal_error" and isinstance(value, str):
        return bad(one_of(get_args(at.annotation)))
    if kind in _TYPES or kind == "literal_error":
        wanted = _TYPES.get(kind, "a string")
        return bad(f"must be {wanted}, not {_kind_name(value)}")
    if kind == "finite_number":
        return bad("must be a finite number")
    if kind in _BOUNDS:
        name, word = _BOUNDS[kind]
        return bad(f"must be {word} {ctx[name]:g}")
    if kind in ("too_short", "too_long"):
        lo, hi = at.lengths()
        if lo == hi:
            return bad(f"must have exactly {lo} items")
        return bad(
            f"must have at least {lo} items"
            if kind == "too_short"
            else f"must have at most {hi} items"
        )
    if kind == "string_too_long":
        return bad(f"must be at most {ctx['max_length']} characters")
    if kind == "extra_forbidden":
        return key(f"unknown key (allowed: {', '.join(at.model.model_fields)})")
    if kind == "missing":
        return key(f"missing required key ({at.field.description or 'see the schema'})")
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        where += ".kind"
        names = one_of(_variants(at.field.annotation))
        if kind == "union_tag_not_found":
            return key(f"missing required key ({names})")
        value = value["kind"]
        return bad(names)
    if kind == "value_error":
        return key(str(ctx["error"]))
    return bad(error["msg"])  # pragma: no cover - a pydantic error type not raised here


def validate(document: Any, model: type[BaseModel], *, source: str) -> dict[str, Any]:
    """Check ``document`` against ``model``; return it as a dict with defaults filled in
    (keys left unset with no default, e.g. ``duration``, are absent).

    Raises:
        SceneError: the first violation in reading order, as ``"{source}: {field} = {value}:
        {expected}"``.
    """
    try:
        return model.model_validate(document).model_dump(exclude_none=True)
    except ValidationError as exc:
        errors = exc.errors(include_url=False)
    first = min(errors, key=lambda e: _Step(model, e["loc"]).key)
    raise _message(model, first, source) from None


def json_schema(model: type[BaseModel], *, title: str) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of ``model``, with every ``$ref`` inlined and no
    pydantic titles or ``null`` alternatives (a TOML file cannot hold null)."""
    raw = model.model_json_schema()
    defs = raw.pop("$defs", {})

    def clean(node: Any) -> Any:
        if isinstance(node, list):
            return [clean(n) for n in node]
        if not isinstance(node, dict):
            return node
        if "$ref" in node:
            return clean(
                {
                    **defs[node["$ref"].rsplit("/", 1)[-1]],
                    **{k: v for k, v in node.items() if k != "$ref"},
                }
            )
        any_of = [n for n in node.get("anyOf", []) if n != {"type": "null"}]
        if len(any_of) == 1:
            node = {**{k: v for k, v in node.items() if k != "anyOf"}, **any_of[0]}
        out = {k: clean(v) for k, v in node.items() if k not in ("title", "discriminator")}
        if out.get("default", 0) is None:
            del out["default"]
        return out

    out = {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title}
    out.update(clean(raw))
    return out
