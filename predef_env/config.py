"""Typed configuration: dataclasses built from plain dicts / YAML, validated on load.

Every config object in the project is a dataclass. :func:`from_dict` builds one from a
mapping and rejects unknown keys with an error that names the key and the allowed ones;
nested dataclass fields are built recursively. :func:`load_yaml` reads a YAML mapping.

Types are strict: :func:`check_bool` takes only real booleans (YAML ``true``/``false``), and
the number checks refuse booleans (``dt=True`` is an error, not 1.0 s).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value or key is invalid. The message names the parameter."""


def check_positive(name: str, value: float) -> float:
    """Return ``value`` as float if finite and > 0, else raise :class:`ConfigError`."""
    value = _as_float(name, value)
    if not value > 0:
        raise ConfigError(f"{name} must be > 0 (allowed range (0, inf)), got {value!r}")
    return value


def check_nonnegative(name: str, value: float) -> float:
    value = _as_float(name, value)
    if not value >= 0:
        raise ConfigError(f"{name} must be >= 0 (allowed range [0, inf)), got {value!r}")
    return value


#: The end-penalty setting worth the rest of the horizon at the worst step cost
#: (:func:`predef_env.step_terms.end_penalty`).
REMAINING = "remaining"


def check_end_penalty(name: str, value: Any) -> float | str:
    """An end-of-episode penalty setting: ``"remaining"``, or a number >= 0 (as float)."""
    if isinstance(value, str) and value == REMAINING:
        return value
    try:
        return check_nonnegative(name, value)
    except ConfigError:
        raise ConfigError(f"{name} must be {REMAINING!r} or a number >= 0, got {value!r}") from None


def check_open_interval(name: str, value: float, lo: float, hi: float) -> float:
    value = _as_float(name, value)
    if not lo < value < hi:
        raise ConfigError(f"{name} must lie in ({lo}, {hi}), got {value!r}")
    return value


def check_choice(name: str, value: Any, choices: typing.Iterable[Any]) -> Any:
    choices = tuple(choices)
    if value not in choices:
        raise ConfigError(f"{name} must be one of {list(choices)}, got {value!r}")
    return value


def check_bool(name: str, value: Any) -> bool:
    """Return ``value`` if it is a real boolean (Python or numpy bool, YAML true/false).

    Strings ("false"), numbers (0, 1) and None are a :class:`ConfigError`: ``bool("false")``
    is True, so a coercion would silently invert the setting.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ConfigError(f"{name} must be true or false (a boolean), got {value!r}")


def check_int(name: str, value: Any, minimum: int | None = None) -> int:
    """Return ``value`` as int if it is an integer (not a bool) >= ``minimum``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        if isinstance(value, (float, np.floating)) and float(value).is_integer():
            value = int(value)
        else:
            raise ConfigError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return value


def _as_float(name: str, value: Any) -> float:
    """``value`` as a finite float; a boolean is not a number here (``dt=True`` is an error)."""
    if isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"{name} must be a number, got the boolean {value!r}")
    if not isinstance(value, (int, float)):
        try:
            value = float(value)  # numpy scalars, numeric strings from YAML like "1e-3"
        except (TypeError, ValueError):
            raise ConfigError(f"{name} must be a number, got {value!r}") from None
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{name} must be finite, got {value!r}")
    return value


def reject_unknown(kind: str, given: Mapping[str, Any], allowed: typing.Iterable[str]) -> None:
    """Raise :class:`ConfigError` if ``given`` has keys outside ``allowed``."""
    allowed = sorted(allowed)
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise ConfigError(f"unknown key(s) {unknown} for {kind}; allowed keys: {allowed}")


def build_from_spec(what: str, spec: Any, kinds: Mapping[str, type], default_kind: str,
                    base: type) -> Any:
    """Build ``kinds[kind](**params)`` from a name, ``{"kind": name, **params}`` or an instance.

    An instance of ``base`` passes through; an unknown kind or parameter is a
    :class:`ConfigError` naming ``what`` and the allowed values.
    """
    if isinstance(spec, base):
        return spec
    if isinstance(spec, str):
        spec = {"kind": spec}
    if not isinstance(spec, Mapping):
        raise ConfigError(f"{what} must be a name, a mapping or a {base.__name__}, got {spec!r}")
    params = dict(spec)
    kind = params.pop("kind", default_kind)
    if kind not in kinds:
        raise ConfigError(f"{what}.kind must be one of {sorted(kinds)}, got {kind!r}")
    cls = kinds[kind]
    reject_unknown(f"{what} ({kind})", params, list(inspect.signature(cls).parameters))
    return cls(**params)


def _dataclass_type(tp: Any) -> type | None:
    """The dataclass inside ``tp`` (``X``, ``X | None``, ``Optional[X]``), or None."""
    if dataclasses.is_dataclass(tp):
        return tp
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(tp):
            if dataclasses.is_dataclass(arg):
                return arg
    return None


def from_dict(cls: type[T], data: Mapping[str, Any] | None, where: str | None = None) -> T:
    """Build dataclass ``cls`` from ``data``; unknown keys are an error.

    Nested dataclass fields accept a mapping. Validation beyond types lives in each
    dataclass's ``__post_init__``.
    """
    where = where or cls.__name__
    data = {} if data is None else data
    if isinstance(data, cls):
        return data
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} must be a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    reject_unknown(where, data, fields)
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for key, value in data.items():
        sub = _dataclass_type(hints.get(key))
        if sub is not None and isinstance(value, Mapping):
            value = from_dict(sub, value, f"{where}.{key}")
        kwargs[key] = value
    return cls(**kwargs)


def to_dict(obj: Any) -> Any:
    """Plain (YAML/JSON-safe) version of a dataclass tree.

    Tuples become lists; objects with a ``to_config()`` method (references, quantizers)
    become their config mapping.
    """
    if hasattr(obj, "to_config") and not isinstance(obj, type):
        return obj.to_config()
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, Mapping):
        return {k: to_dict(v) for k, v in obj.items()}
    if hasattr(obj, "tolist"):
        return obj.tolist()
    return obj


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML file that must hold a non-empty mapping.

    A missing file, an empty file, malformed YAML (the message names the file, line and
    column) and a top level that is not a mapping are each a :class:`ConfigError`.
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"config file {path} is a directory, not a YAML file")
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config file {path} cannot be read ({exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f", line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"malformed YAML in {path}{where}: {problem}") from None
    if data is None:
        raise ConfigError(f"empty config: {path} holds no settings (expected a YAML mapping)")
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path} must hold a YAML mapping at the top level, "
                          f"got {type(data).__name__}")
    return dict(data)


def dump_yaml(data: Any, path: str | Path) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with Path(path).open("w") as fh:
        yaml.safe_dump(to_dict(data), fh, sort_keys=False)
