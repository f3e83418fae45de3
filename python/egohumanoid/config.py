"""Config files as frozen dataclasses: YAML in, unknown keys rejected with a suggestion.

Usage::

    @dataclasses.dataclass(frozen=True)
    class FilterConfig:
        window: int = 11          # Savitzky-Golay window [samples]
        order: int = 3            # polynomial order

    cfg = load_dataclass(FilterConfig, {"window": 9})          # from a dict
    cfg = load_yaml(FilterConfig, "config/align.yaml", "filter") # from a file (optional section)

Nested dataclass fields are built recursively; tuples from lists. ``override(cfg, "a.b=3")``
applies a CLI override.
"""

from __future__ import annotations

import dataclasses
import difflib
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A config value or key is wrong; the message says what to fix."""


def _suggest(key: str, options: list[str]) -> str:
    close = difflib.get_close_matches(key, options, n=1)
    return f" (did you mean '{close[0]}'?)" if close else f" (known keys: {', '.join(sorted(options))})"


def load_dataclass(cls: type[T], data: dict[str, Any] | None, where: str = "") -> T:
    """Build the frozen dataclass ``cls`` from ``data``, rejecting unknown keys."""
    data = dict(data or {})
    if not isinstance(data, dict):
        raise ConfigError(f"{where or cls.__name__}: expected a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    unknown = [k for k in data if k not in fields]
    if unknown:
        k = unknown[0]
        raise ConfigError(f"{where or cls.__name__}: unknown key '{k}'{_suggest(k, list(fields))}")
    kwargs = {}
    for name, value in data.items():
        hint = hints.get(name)
        sub = f"{where}.{name}" if where else name
        if dataclasses.is_dataclass(hint) and isinstance(value, dict):
            value = load_dataclass(hint, value, sub)
        elif typing.get_origin(hint) is tuple and isinstance(value, list):
            value = tuple(value)
        elif hint is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        kwargs[name] = value
    return cls(**kwargs)


def load_yaml(cls: type[T], path: str | Path, section: str | None = None) -> T:
    """Load ``cls`` from a YAML file (optionally one top-level section of it)."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"config file {path} does not exist")
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if section is not None:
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
