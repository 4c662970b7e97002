"""Settings as documented dataclasses: each field has one type, one default and one
docstring, and from those alone come its parsing, its errors and its command-line flag.

The agent's settings (``rrcc.config.AgentConfig``), a task's motion
(``rrcc.config.Motion``) and a run's options (``rrcc.runs.RunOptions``) are such
dataclasses. ``from_mapping`` builds one from raw values (TOML, JSON or command-line
strings) with errors that name the source, the setting and the value;
``add_flags``/``given_flags`` put every field on an ``argparse`` parser.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import inspect
import math
import types
import typing
from typing import Any, Literal


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """Each field's docstring (the string literal under it in the class body)."""
    body = ast.parse(inspect.getsource(cls)).body[0].body
    docs = {}
    for node, after in zip(body, body[1:]):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            docs[node.target.id] = " ".join(after.value.value.split())
    return docs


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _optional(kind: Any) -> tuple[Any, bool]:
    """(the type without None, whether None is allowed)."""
    if isinstance(kind, types.UnionType) or typing.get_origin(kind) is typing.Union:
        args = [a for a in typing.get_args(kind) if a is not type(None)]
        rest = args[0] if len(args) == 1 else typing.Union[tuple(args)]  # noqa: UP007 (built at run time)
        return rest, len(args) < len(typing.get_args(kind))
    return kind, False


def choices(cls: type, name: str) -> tuple[str, ...] | None:
    """The allowed values of a Literal-typed field, else None."""
    kind, _ = _optional(_hints(cls)[name])
    return typing.get_args(kind) if typing.get_origin(kind) is Literal else None


def _expected(kind: Any, nullable: bool) -> str:
    if typing.get_origin(kind) is Literal:
        text = f"one of {list(typing.get_args(kind))}"
    elif typing.get_origin(kind) is tuple:
        text = "integers" if typing.get_args(kind)[0] is int else "numbers"
    else:
        kind = dict if typing.get_origin(kind) is dict else kind
        text = {int: "an integer", float: "a number", str: "a string", bool: "true or false", dict: "a table"}.get(
            kind, getattr(kind, "__name__", str(kind))
        )
    return text + (" or none" if nullable else "")


def coerce(cls: type, name: str, value: Any, *, source: str, what: str) -> Any:
    """One raw value (from TOML, JSON or a command-line string) as field ``name``'s type.

    Raises ValueError naming ``source``, ``what`` (e.g. "agent setting"), the field
    and the value."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if name not in fields:
        raise ValueError(f"{source}: unknown {what} {name!r}; known: {', '.join(fields)}")
    parse = fields[name].metadata.get("parse")
    kind, nullable = _optional(_hints(cls)[name])
    if parse is not None and isinstance(value, str):
        try:
            return parse(value)
        except ValueError as err:  # the parser says what it expected
            raise ValueError(f"{source}: {what} {name!r}: {err}") from None
    try:
        return _convert(kind, nullable, value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{source}: {what} {name!r}: expected {_expected(kind, nullable)}, found {value!r}") from None


def _convert(kind: Any, nullable: bool, value: Any) -> Any:
    if typing.get_origin(kind) is dict:
        kind = dict
    if nullable and (value is None or (isinstance(value, str) and value.strip().lower() in ("none", "null", ""))):
        return None
    if value is None:
        raise ValueError
    if typing.get_origin(kind) is Literal:
        if value not in typing.get_args(kind):
            raise ValueError
        return value
    if typing.get_origin(kind) is tuple:
        item = typing.get_args(kind)[0]
        if isinstance(value, str):
            value = [v for v in value.replace("x", ",").split(",") if v.strip()]
        elif isinstance(value, (int, float)):
            value = [value]
        return tuple(_convert(item, False, v) for v in value)
    if kind is bool:
        if isinstance(value, str) and value.lower() in ("true", "false"):
            return value.lower() == "true"
        if not isinstance(value, bool):
            raise ValueError
        return value
    if kind is int:
        if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
            raise ValueError
        if isinstance(value, str) and not value.strip().lstrip("+-").isdigit():
            value = float(value)  # "2e4" is an integer too
        if isinstance(value, float) and not value.is_integer():
            raise ValueError
        return int(value)
    if kind is float:
        if isinstance(value, bool):
            raise ValueError
        return float(value)
    if kind is str:
        if not isinstance(value, str):
            raise ValueError
        return value
    if kind is dict:
        if not isinstance(value, dict):
            raise ValueError
        return dict(value)
    raise TypeError(f"no conversion for {kind!r}")


def from_mapping(cls: type, values: dict[str, Any], *, source: str, what: str) -> Any:
    """A validated ``cls`` from raw values; every error names ``source``, the field and the value."""
    kwargs = {name: coerce(cls, name, value, source=source, what=what) for name, value in values.items()}
    try:
        return cls(**kwargs)
    except ValueError as err:
        raise ValueError(f"{source}: {err}") from None
    except TypeError as err:  # a required field is missing
        raise ValueError(f"{source}: {err}") from None


def to_dict(instance: Any) -> dict[str, Any]:
    """Every field as plain JSON/TOML values (tuples as lists)."""
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(instance).items()}


def check(ok: bool, what: str, name: str, expected: str, found: Any) -> None:
    """Raise ValueError "{what} 'name': expected ..., found ..." unless ``ok``."""
    if not ok:
        raise ValueError(f"{what} {name!r}: expected {expected}, found {found!r}")


def finite(value: float | None) -> bool:
    return value is None or math.isfinite(value)


# --- command-line flags ---------------------------------------------------------


def flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def add_flags(group, cls: type, *, prefix: str = "", skip: tuple[str, ...] = (), show_defaults: bool = True) -> None:
    """One ``--flag`` per field of ``cls`` (except ``skip``), help from the field's
    docstring and default; values stay raw strings (None when not given) for
    ``given_flags`` to coerce, so a flag not given never overrides anything."""
    docs = field_docs(cls)
    for field in dataclasses.fields(cls):
        if field.name in skip:
            continue
        kind, _ = _optional(_hints(cls)[field.name])
        help_text = docs.get(field.name, "")
        if show_defaults and field.default is not dataclasses.MISSING and field.default not in (None, ()):
            default = field.default
            help_text += f" (default: {list(default) if isinstance(default, tuple) else default})"
        kwargs: dict[str, Any] = {
            "dest": prefix + field.name,
            "default": None,
            "help": help_text.replace("%", "%%") or None,
        }
        if kind is bool:
            kwargs["action"] = argparse.BooleanOptionalAction  # --flag / --no-flag
        else:
            options = choices(cls, field.name)
            kwargs["metavar"] = "{" + ",".join(options) + "}" if options else "V"
        group.add_argument(flag(field.name), **kwargs)


def given_flags(args: argparse.Namespace, cls: type, *, prefix: str = "", what: str) -> dict[str, Any]:
    """The fields of ``cls`` given on the command line, coerced to their types."""
    out = {}
    for field in dataclasses.fields(cls):
        value = getattr(args, prefix + field.name, None)
        if value is not None:
            out[field.name] = coerce(cls, field.name, value, source=f"option {flag(field.name)}", what=what)
    return out
