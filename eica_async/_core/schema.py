"""Build frozen dataclasses from plain mappings (TOML tables, message params), checking types.

Every error names the file, the key path (``actors[2].params.gain``) and what
was expected. Supported field types: bool, int, float (ints accepted), str,
Literal[...], X | None, tuple[X, ...], dict[str, X], nested dataclasses, Any, and
``paths.ConfigPath`` (an existing file, a relative path read from the config's folder)
and ``paths.FileOrName`` (that, or a name like ``builtin:1``).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from .errors import ConfigError, EicaError
from .paths import ConfigPath, FileOrName, resolve, resolve_file_or_name

T = TypeVar("T")

#: each params class's resolved field types and its fields: resolving the types evaluates
#: every annotation's string (a compile each), and every node start builds the same classes
_CLASSES: dict[type, tuple[dict[str, Any], dict[str, dataclasses.Field[Any]]]] = {}
#: each field type's origin, arguments and whether it is a dataclass, read once per process
_SHAPES: dict[Any, tuple[Any, tuple[Any, ...], bool]] = {}


def build(cls: type[T], data: Any, file: str, path: str) -> T:
    if not isinstance(data, Mapping):
        raise ConfigError(file, path or "<top>", "a table", type(data).__name__)
    known = _CLASSES.get(cls)
    if known is None:
        known = _CLASSES[cls] = (typing.get_type_hints(cls),
                                 {f.name: f for f in dataclasses.fields(cls)})  # type: ignore[arg-type]
    hints, fields = known
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(file, _join(path, unknown[0]), f"one of {sorted(fields)}", "unknown key")
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        sub = _join(path, name)
        if name in data:
            kwargs[name] = convert(hints[name], data[name], file, sub)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(file, sub, f"a value of type {_describe(hints[name])}", "missing")
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (ValueError, TypeError, EicaError) as exc:  # a __post_init__ refused a value
        field = getattr(exc, "name", None)
        if isinstance(field, str) and hasattr(exc, "expected"):  # it says which field
            raise ConfigError(file, _join(path, field), str(exc.expected),
                              getattr(exc, "got", None)) from exc
        raise ConfigError(file, path or "<top>", str(exc)) from exc


def convert(hint: Any, value: Any, file: str, path: str) -> Any:
    if hint is Any:
        return value
    shape = _SHAPES.get(hint)
    if shape is None:
        shape = _SHAPES[hint] = (typing.get_origin(hint), typing.get_args(hint),
                                 dataclasses.is_dataclass(hint) and isinstance(hint, type))
    origin, args, is_dataclass = shape
    if is_dataclass:
        return build(hint, value, file, path)
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(file, path, f"one of {list(args)}", value)
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        alts = [a for a in args if a is not type(None)]
        if len(alts) == 1:  # X | None: X's own error says more than "X | None"
            return convert(alts[0], value, file, path)
        for alt in alts:
            try:
                return convert(alt, value, file, path)
            except ConfigError:
                continue
        raise ConfigError(file, path, _describe(hint), value)
    if origin is tuple:
        return _tuple(args, value, file, path)
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(file, path, "a table", value)
        return {_key(k, file, path): convert(args[1], v, file, _join(path, str(k)))
                for k, v in value.items()}
    return _scalar(hint, value, file, path)


def _tuple(args: tuple[Any, ...], value: Any, file: str, path: str) -> tuple[Any, ...]:
    if not isinstance(value, list | tuple):
        raise ConfigError(file, path, "an array", value)
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(convert(args[0], v, file, f"{path}[{i}]") for i, v in enumerate(value))
    if len(value) != len(args):
        raise ConfigError(file, path, f"an array of {len(args)}", value)
    pairs = enumerate(zip(args, value, strict=True))
    return tuple(convert(a, v, file, f"{path}[{i}]") for i, (a, v) in pairs)


def _scalar(hint: Any, value: Any, file: str, path: str) -> Any:
    if hint is ConfigPath or hint is FileOrName:
        if not isinstance(value, str):
            raise ConfigError(file, path, "the path of a file (a string)", value)
        return (resolve if hint is ConfigPath else resolve_file_or_name)(value, file, path)
    if hint is float:
        number = isinstance(value, int | float) and not isinstance(value, bool)
        if not number or not math.isfinite(value):
            raise ConfigError(file, path, "a finite number", value)
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(file, path, "an integer", value)
        return value
    if hint in (str, bool):
        if type(value) is not hint:
            raise ConfigError(file, path, "a string" if hint is str else "true or false", value)
        return value
    raise TypeError(f"{path}: unsupported field type {hint!r}")


def _key(k: Any, file: str, path: str) -> str:
    if not isinstance(k, str):
        raise ConfigError(file, path, "string keys", k)
    return k


def _join(path: str, name: str) -> str:
    return f"{path}.{name}" if path else name


def _describe(hint: Any) -> str:
    return getattr(hint, "__name__", None) or str(hint)
