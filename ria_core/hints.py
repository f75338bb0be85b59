"""Whether a value suits a dataclass field's type hint, and how to say what it must be.

The one checker of field values: :class:`ria_core.method.config.Config` checks its knobs with
it, :class:`ria_core.method.methods.MethodSpec` its switches, and the command line each option
(``ria train --model.z-dim``), so that a value is refused by the same rule, in the same words,
wherever it comes from. A leaf module: it imports nothing of the package.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
import types
import typing
from typing import Any


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def field_value(cls: type, name: str, value: Any, prefix: str = "") -> Any:
    """``value`` as the field ``name`` of the dataclass ``cls`` holds it (a list becomes a tuple
    where the field is a tuple), or ValueError saying what kind of value the field takes.
    ``prefix`` is the field's place in a nested config (``"model."``), for the message."""
    hint = _hints(cls).get(name)
    if hint is None:
        return value
    if isinstance(value, list) and accepts(tuple(value), hint):
        value = tuple(value)
    if not accepts(value, hint):
        kind = describe(hint)
        if dataclasses.is_dataclass(hint):
            kind += f" or a dict of its fields (on the command line: --{prefix}{name}.FIELD)"
        raise ValueError(f"{prefix}{name} must be {kind}, got {value!r}")
    return value


def check_fields(obj: Any, prefix: str = "") -> None:
    """ValueError naming the first field of the dataclass ``obj`` (nested dataclasses too)
    whose value is not of the field's kind."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        field_value(type(obj), f.name, value, prefix)
        if dataclasses.is_dataclass(value):
            check_fields(value, f"{prefix}{f.name}.")


def accepts(value: Any, hint: Any) -> bool:
    """Whether ``value`` is of the kind ``hint`` says (a bool is not a number here, and a float
    must be finite); hints of kinds not listed below accept anything."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is Any:
        return True
    if origin in (typing.Union, types.UnionType):
        return any(accepts(value, h) for h in args)
    if origin is typing.Literal:
        return any(type(value) is type(a) and value == a for a in args)
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if hint is float:
        return (
            isinstance(value, numbers.Real)
            and not isinstance(value, bool)
            and math.isfinite(float(value))
        )
    if origin is tuple:
        if not isinstance(value, tuple):
            return False
        if len(args) == 2 and args[1] is Ellipsis:
            return all(accepts(v, args[0]) for v in value)
        return len(value) == len(args) and all(
            accepts(v, a) for v, a in zip(value, args, strict=True)
        )
    if isinstance(hint, type):
        return isinstance(value, hint)
    return True


def describe(hint: Any) -> str:
    """What a value of ``hint`` looks like, in words (JSON spelling, as the command line reads
    values as JSON): ``a whole number or null (None)``, ``one of 'late', 'input', None``."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        literals = [a for a in args if typing.get_origin(a) is typing.Literal]
        if literals and all(a in literals or a is type(None) for a in args):
            allowed = [v for a in literals for v in typing.get_args(a)]
            allowed += [None] if type(None) in args else []
            return "one of " + ", ".join(repr(a) for a in allowed)
        return " or ".join(describe(h) for h in args)
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin is tuple:
        inner = describe(args[0]).removeprefix("a ").removeprefix("an ")
        return f"a list of {inner}s" if len(args) == 2 and args[1] is Ellipsis else str(hint)
    names = {
        type(None): "null (None)",
        bool: "true or false",
        int: "a whole number",
        float: "a finite number",
        str: "a string",
    }
    if hint in names:
        return names[hint]
    return f"a {hint.__name__}" if isinstance(hint, type) else str(hint)
