"""The base of the typed message classes, and the error a message that does not decode raises.

A generated class (`messages.py`) is a dataclass with a `_spec`: field name → type descriptor.
`from_json` checks a decoded JSON value against it and names the first field that is wrong,
as a dotted path (`body.content.structures`); `to_json` gives back plain JSON values.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar


class DecodeError(ValueError):
    """A message that does not have the shape of its type: `field` is the dotted path."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"field `{field}`: {reason}" if field else reason)
        self.field = field
        self.reason = reason


def _name(kind: Any) -> str:
    return kind if isinstance(kind, str) else kind.__name__


def decode(kind: Any, value: Any, path: str) -> Any:
    """`value` as `kind`: "int", "float", "bool", "str", "any", a Message class,
    ("list", k), ("optional", k), ("map", k) or ("enum", values...)."""
    if isinstance(kind, tuple):
        tag = kind[0]
        if tag == "optional":
            return None if value is None else decode(kind[1], value, path)
        if tag == "list":
            if not isinstance(value, list):
                raise DecodeError(path, f"expected a list, found {type(value).__name__}")
            return [decode(kind[1], v, f"{path}[{i}]") for i, v in enumerate(value)]
        if tag == "map":
            if not isinstance(value, dict):
                raise DecodeError(path, f"expected an object, found {type(value).__name__}")
            return {k: decode(kind[1], v, f"{path}.{k}") for k, v in value.items()}
        if tag == "enum":
            if value not in kind[1:]:
                raise DecodeError(path, f"expected one of {list(kind[1:])}, found {value!r}")
            return value
    if isinstance(kind, type) and issubclass(kind, Message):
        return kind.from_json(value, path)
    checks = {"int": int, "float": (int, float), "bool": bool, "str": str}
    if kind == "any":
        return value
    wanted = checks[kind]
    if isinstance(value, bool) and kind != "bool" or not isinstance(value, wanted):
        raise DecodeError(path, f"expected {_name(kind)}, found {type(value).__name__}")
    return float(value) if kind == "float" else value


def encode(value: Any) -> Any:
    """Plain JSON values of a decoded value."""
    if isinstance(value, Message):
        return value.to_json()
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, dict):
        return {k: encode(v) for k, v in value.items()}
    return value


class Message:
    """A typed lida message body (or part of one)."""

    _spec: ClassVar[dict[str, Any]] = {}
    _required: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def from_json(cls, value: Any, path: str = "") -> "Message":
        """Decodes `value` (parsed JSON), or raises `DecodeError` naming the field."""
        if not isinstance(value, dict):
            raise DecodeError(path, f"expected a {cls.__name__} object, found {type(value).__name__}")
        fields = {}
        for name, kind in cls._spec.items():
            where = f"{path}.{name}" if path else name
            if name not in value:
                if name in cls._required:
                    raise DecodeError(where, "missing")
                continue
            fields[name] = decode(kind, value[name], where)
        message = cls(**fields)
        message._given = frozenset(fields)  # a `null` it was given is written back as `null`
        return message

    def to_json(self) -> dict[str, Any]:
        """The message as plain JSON values, without the optional fields left unset."""
        out = {}
        given = getattr(self, "_given", frozenset())
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is not None or f.name in self._required or f.name in given:
                out[f.name] = encode(v)
        return out
