"""Config files as frozen dataclasses: YAML in, unknown keys rejected with a suggestion.

Usage::

    @dataclasses.dataclass(frozen=True)
    class FilterConfig:
        window: int = 11          # Savitzky-Golay window [samples]
        order: int = 3            # polynomial order

    cfg = load_dataclass(FilterConfig, {"window": 9})          # from a dict
    cfg = load_yaml(FilterConfig, "config/align.yaml", "filter") # from a file (optional section)

Values are checked against the fields' annotations (a message names the file, the key, the expected
type and the value); nested dataclass fields are built recursively, tuples from lists, floats from
ints. ``override(cfg, "a.b=3")`` applies a CLI override (checked the same way).
"""

from __future__ import annotations

import collections.abc
import dataclasses
import difflib
import types
import typing
from pathlib import Path, PurePath
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A config value or key is wrong; the message says what to fix."""


def _suggest(key: str, options: list[str]) -> str:
    close = difflib.get_close_matches(key, options, n=1)
    return f" (did you mean '{close[0]}'?)" if close else f" (known keys: {', '.join(sorted(options))})"


def _key(where: str, name: str) -> str:
    """``file.yaml:section.key``: a file name (or a ``file:section``) and the dotted key under it."""
    if where.endswith((".yaml", ".yml")):
        return f"{where}:{name}"
    return f"{where}.{name}" if where else name


def _type_name(hint) -> str:
    if hint is type(None):
        return "null"
    if isinstance(hint, type) and not typing.get_args(hint):
        return hint.__name__
    return str(hint).replace("typing.", "")


def _mismatch(where: str, hint, value) -> ConfigError:
    return ConfigError(f"{where}: expected {_type_name(hint)}, got {value!r} ({type(value).__name__})")


def _check(hint, value, where: str):
    """``value`` checked against the annotation ``hint`` (and converted: int -> float, list -> tuple,
    mapping -> nested dataclass); a ConfigError naming ``where``, the type and the value if it does not fit."""
    if hint is None or hint is Any or isinstance(hint, typing.TypeVar):
        return value
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        for a in args:
            if a is type(None):
                continue
            try:
                return _check(a, value, where)
            except ConfigError:
                pass
        raise _mismatch(where, hint, value)
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(f"{where}: expected one of {list(args)}, got {value!r}")
        return value
    if dataclasses.is_dataclass(hint):
        if dataclasses.is_dataclass(value) and isinstance(value, hint):
            return value
        if not isinstance(value, dict):
            raise ConfigError(
                f"{where}: expected a mapping (section {hint.__name__}), got {value!r} ({type(value).__name__})"
            )
        return load_dataclass(hint, value, where)
    if hint is bool:
        if not isinstance(value, bool):
            raise _mismatch(where, hint, value)
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise _mismatch(where, hint, value)
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _mismatch(where, hint, value)
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise _mismatch(where, hint, value)
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise _mismatch(where, hint, value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_check(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
        if args and args != ((),):
            if len(value) != len(args):
                raise ConfigError(
                    f"{where}: expected {len(args)} values ({_type_name(hint)}), got {len(value)}: {value!r}"
                )
            return tuple(_check(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
        return tuple(value)
    if origin in (list, collections.abc.Sequence):
        if not isinstance(value, (list, tuple)):
            raise _mismatch(where, hint, value)
        item = args[0] if args else Any
        out = [_check(item, v, f"{where}[{i}]") for i, v in enumerate(value)]
        return out if origin is list else tuple(out)
    if origin in (dict, collections.abc.Mapping):
        if not isinstance(value, dict):
            raise _mismatch(where, hint, value)
        kt, vt = args if args else (Any, Any)
        return {_check(kt, k, f"{where} (key {k!r})"): _check(vt, v, _key(where, str(k))) for k, v in value.items()}
    if isinstance(hint, type) and origin is None and hint not in (object,):
        if isinstance(value, hint):
            return value
        if issubclass(hint, PurePath) and isinstance(value, str):
            return hint(value)
        raise _mismatch(where, hint, value)
    return value


def load_dataclass(cls: type[T], data: dict[str, Any] | None, where: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``, rejecting unknown keys and values whose type
    does not fit the field's annotation (int, float, bool, str, tuples, lists, dicts, Optional/unions,
    Literal, nested dataclasses); ints are accepted for floats, lists for tuples."""
    where = where or cls.__name__
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping of {cls.__name__}'s keys, got {data!r} ({type(data).__name__})")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    unknown = [k for k in data if k not in fields]
    if unknown:
        k = unknown[0]
        raise ConfigError(f"{where}: unknown key '{k}'{_suggest(str(k), list(fields))}")
    kwargs = {name: _check(hints.get(name), value, _key(where, name)) for name, value in data.items()}
    return cls(**kwargs)


def load_yaml(cls: type[T], path: str | Path, section: str | None = None) -> T:
    """Load ``cls`` from a YAML file (optionally one top-level section of it)."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"config file {path} does not exist")
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if section is not None:
        if not isinstance(data, dict):
            raise ConfigError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
        if section not in data:
            raise ConfigError(f"{path}: no section '{section}'{_suggest(section, list(data))}")
        data = data[section]
    return load_dataclass(cls, data, where=f"{path.name}" + (f":{section}" if section else ""))


def override(cfg: T, assignment: str) -> T:
    """Return ``cfg`` with one ``dotted.key=value`` override applied (value parsed as YAML)."""
    if "=" not in assignment:
        raise ConfigError(f"override '{assignment}' must look like key=value")
    key, raw = assignment.split("=", 1)
    value = yaml.safe_load(raw)
    head, _, rest = key.partition(".")
    names = [f.name for f in dataclasses.fields(cfg)]
    if head not in names:
        raise ConfigError(f"override: unknown key '{head}'{_suggest(head, names)}")
    if rest:
        return dataclasses.replace(cfg, **{head: override(getattr(cfg, head), f"{rest}={raw}")})
    current = {f: getattr(cfg, f) for f in names}
    current[head] = value
    rebuilt = load_dataclass(type(cfg), {k: v for k, v in current.items() if not dataclasses.is_dataclass(v)})
    return dataclasses.replace(cfg, **{head: getattr(rebuilt, head)})
