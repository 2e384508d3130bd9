"""Schema nodes, from which both a validator and a JSON Schema come (no drift between them).

A schema is a tree of nodes (:class:`Num`, :class:`Int`, :class:`Str`, :class:`Bool`,
:class:`Arr`, :class:`Table`, :class:`Tagged`). :func:`validate` walks a parsed TOML document
against it and returns a normalized copy with defaults filled in; :func:`json_schema` turns the
same tree into a JSON Schema (draft 2020-12). Because both read one tree they cannot drift.

Errors name the file, the field path, the value and what was expected, e.g.
``crowd.toml: obstacles[3].semi_axes[1] = -0.2: must be > 0``. Unknown keys are errors.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from controllers.errors import ParameterError
from controllers.ranges import Range


class SceneError(ParameterError):
    """A scene file is missing, malformed, or violates the schema (the message names the field)."""


class _Missing:
    def __repr__(self) -> str:
        return "MISSING"


MISSING: Any = _Missing()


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


class _Errors:
    """Collects the first error with its field path (validation stops at the first)."""

    def __init__(self, source: str) -> None:
        self.source = source

    def value(self, path: str, value: object, expected: str) -> SceneError:
        return SceneError(f"{self.source}: {path or '<root>'} = {format_value(value)}: {expected}")

    def key(self, path: str, message: str) -> SceneError:
        return SceneError(f"{self.source}: {path or '<root>'}: {message}")


@dataclass(frozen=True)
class Node:
    """Base of schema nodes: a description (with unit) and an optional default."""

    doc: str = ""
    default: Any = MISSING

    def check(self, value: Any, path: str, err: _Errors) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError

    def schema(self) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _common(self, out: dict[str, Any]) -> dict[str, Any]:
        if self.doc:
            out["description"] = self.doc
        if self.default is not MISSING and self.default is not None:
            out["default"] = self.default
        return out


@dataclass(frozen=True)
class Num(Node):
    """A finite real number; TOML integers are accepted and become floats."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None

    def check(self, value: Any, path: str, err: _Errors) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise err.value(path, value, f"must be a number, not {_kind_name(value)}")
        x = float(value)
        if not math.isfinite(x):
            raise err.value(path, value, "must be a finite number")
        problem = Range(gt=self.gt, ge=self.ge, lt=self.lt, le=self.le).problem(x)
        if problem is not None:
            raise err.value(path, value, problem)
        return x

    def schema(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "number"}
        for key, bound in (
            ("exclusiveMinimum", self.gt),
            ("minimum", self.ge),
            ("exclusiveMaximum", self.lt),
            ("maximum", self.le),
        ):
            if bound is not None:
                out[key] = bound
        return self._common(out)


@dataclass(frozen=True)
class Int(Node):
    """An integer (booleans and floats are rejected)."""

    ge: int | None = None
    le: int | None = None

    def check(self, value: Any, path: str, err: _Errors) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise err.value(path, value, f"must be an integer, not {_kind_name(value)}")
        if self.ge is not None and value < self.ge:
            raise err.value(path, value, f"must be >= {self.ge}")
        if self.le is not None and value > self.le:
            raise err.value(path, value, f"must be <= {self.le}")
        return value

    def schema(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "integer"}
        if self.ge is not None:
            out["minimum"] = self.ge
        if self.le is not None:
            out["maximum"] = self.le
        return self._common(out)


@dataclass(frozen=True)
class Str(Node):
    """A string, optionally one of ``choices``."""

    choices: tuple[str, ...] | None = None
    max_length: int = 10_000

    def check(self, value: Any, path: str, err: _Errors) -> str:
        if not isinstance(value, str):
            raise err.value(path, value, f"must be a string, not {_kind_name(value)}")
        if self.choices is not None and value not in self.choices:
            names = ", ".join(toml_string(c) for c in self.choices)
            raise err.value(path, value, f"must be one of {names}")
        if len(value) > self.max_length:
            raise err.value(path, value, f"must be at most {self.max_length} characters")
        return value

    def schema(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "string", "maxLength": self.max_length}
        if self.choices is not None:
            out["enum"] = list(self.choices)
        return self._common(out)


@dataclass(frozen=True)
class Bool(Node):
    def check(self, value: Any, path: str, err: _Errors) -> bool:
        if not isinstance(value, bool):
            raise err.value(path, value, f"must be true or false, not {_kind_name(value)}")
        return value

    def schema(self) -> dict[str, Any]:
        return self._common({"type": "boolean"})


@dataclass(frozen=True)
class Arr(Node):
    """An array of ``items``; ``min_items``/``max_items`` bound its length."""

    items: Node = field(default_factory=Num)
    min_items: int = 0
    max_items: int | None = None

    def check(self, value: Any, path: str, err: _Errors) -> list[Any]:
        if not isinstance(value, list):
            raise err.value(path, value, f"must be an array, not {_kind_name(value)}")
        n = len(value)
        if self.max_items is not None and self.max_items == self.min_items and n != self.min_items:
            raise err.value(path, value, f"must have exactly {self.min_items} items")
        if n < self.min_items:
            raise err.value(path, value, f"must have at least {self.min_items} items")
        if self.max_items is not None and n > self.max_items:
            raise err.value(path, value, f"must have at most {self.max_items} items")
        return [self.items.check(v, f"{path}[{i}]", err) for i, v in enumerate(value)]

    def schema(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": "array", "items": self.items.schema()}
        if self.min_items:
            out["minItems"] = self.min_items
        if self.max_items is not None:
            out["maxItems"] = self.max_items
        return self._common(out)


def Vec2(doc: str = "", default: Any = MISSING, **bounds: float) -> Arr:  # noqa: N802
    """A pair ``[x, y]`` of finite numbers, each within ``bounds``."""
    return Arr(doc=doc, default=default, items=Num(**bounds), min_items=2, max_items=2)


@dataclass(frozen=True)
class Table(Node):
    """A table with known keys. A field with no default is required; default ``None`` is
    optional and absent from the result. ``one_of`` lists groups of keys of which exactly one
    must be present."""

    fields: dict[str, Node] = field(default_factory=dict)
    one_of: tuple[tuple[str, ...], ...] = ()

    def check(self, value: Any, path: str, err: _Errors) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise err.value(path, value, f"must be a table, not {_kind_name(value)}")
        prefix = f"{path}." if path else ""
        for key in value:
            if key not in self.fields:
                allowed = ", ".join(self.fields)
                raise err.key(f"{prefix}{key}", f"unknown key (allowed: {allowed})")
        for group in self.one_of:
            present = [k for k in group if k in value]
            if len(present) != 1:
                names = " or ".join(group)
                found = f"found {', '.join(present)}" if present else "found neither"
                raise err.key(path, f"exactly one of {names} is required ({found})")
        out: dict[str, Any] = {}
        for key, node in self.fields.items():
            sub = f"{prefix}{key}"
            if key in value:
                out[key] = node.check(value[key], sub, err)
            elif node.default is MISSING and not any(key in g for g in self.one_of):
                raise err.key(sub, f"missing required key ({node.doc or 'see the schema'})")
            elif node.default is not None and node.default is not MISSING:
                out[key] = node.check(_copy(node.default), sub, err)
        return out

    def schema(self) -> dict[str, Any]:
        optional = {k for g in self.one_of for k in g}
        required = [k for k, n in self.fields.items() if n.default is MISSING and k not in optional]
        out: dict[str, Any] = {
            "type": "object",
            "properties": {k: n.schema() for k, n in self.fields.items()},
            "additionalProperties": False,
        }
        if required:
            out["required"] = required
        if self.one_of:
            out["allOf"] = [{"oneOf": [{"required": [k]} for k in g]} for g in self.one_of]
        return self._common(out)


@dataclass(frozen=True)
class Tagged(Node):
    """A table whose ``tag`` key (e.g. ``kind``) picks one of several :class:`Table` variants."""

    tag: str = "kind"
    variants: dict[str, Table] = field(default_factory=dict)

    def check(self, value: Any, path: str, err: _Errors) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise err.value(path, value, f"must be a table, not {_kind_name(value)}")
        prefix = f"{path}." if path else ""
        if self.tag not in value:
            raise err.key(f"{prefix}{self.tag}", "missing required key (" + self._choices() + ")")
        kind = value[self.tag]
        if not isinstance(kind, str) or kind not in self.variants:
            raise err.value(f"{prefix}{self.tag}", kind, self._choices())
        return self._variant(kind).check(value, path, err)

    def _choices(self) -> str:
        return "must be one of " + ", ".join(toml_string(k) for k in self.variants)

    def _variant(self, kind: str) -> Table:
        table = self.variants[kind]
        tag = Str(doc=f"{self.tag} of this variant", choices=(kind,))
        return Table(doc=table.doc, fields={self.tag: tag, **table.fields}, one_of=table.one_of)

    def schema(self) -> dict[str, Any]:
        variants = []
        for kind in self.variants:
            sub = self._variant(kind).schema()
            sub["properties"][self.tag] = {"const": kind}
            sub["required"] = [self.tag, *[k for k in sub.get("required", []) if k != self.tag]]
            variants.append(sub)
        return self._common({"oneOf": variants})

    def fields_of(self, kind: str) -> dict[str, Node]:
        return self._variant(kind).fields


def _copy(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_copy(v) for v in value]
    return value


def validate(document: Any, schema: Node, *, source: str) -> Any:
    """Check ``document`` against ``schema``; return it normalized with defaults filled in.

    Raises:
        SceneError: at the first violation, as ``"{source}: {field} = {value}: {expected}"``.
    """
    return schema.check(document, "", _Errors(source))


def json_schema(schema: Node, *, title: str) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of ``schema``."""
    out = {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title}
    out.update(schema.schema())
    return out
