"""Frozen dataclass configs from TOML files and ``key=value`` overrides, and back to TOML.

Works for any nested frozen dataclass (``RetargetConfig`` and its ``contact`` table, tuples of
``BodyTarget`` records as arrays of tables). Unknown keys are an error that lists the valid ones;
values are coerced to the field's declared type (lists to tuples, ints to floats).
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

from motionkit.errors import MotionkitError


class ConfigError(MotionkitError):
    """A config file or override that does not fit the config's fields."""


def _hints(cls) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(value: Any, tp: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        last: Exception | None = None
        for a in (a for a in args if a is not type(None)):
            try:
                return _coerce(value, a, where)
            except ConfigError as e:
                last = e
        raise last or ConfigError(f"{where}: bad value {value!r}")
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table of {tp.__name__} fields, got {value!r}")
        return replace_from_dict(tp(**_required_defaults(tp, value, where)), value, where)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table, got {value!r}")
        return {k: _coerce(v, args[1], f"{where}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    return value


def _required_defaults(cls, value: dict, where: str) -> dict:
    """Constructor arguments for fields without defaults (they must be in ``value``)."""
    out = {}
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            if f.name not in value:
                raise ConfigError(f"{where}: {cls.__name__} needs {f.name!r}")
            out[f.name] = _coerce(value[f.name], hints[f.name], f"{where}.{f.name}")
    return out


def replace_from_dict(obj: Any, d: dict, where: str = "config") -> Any:
    """A copy of dataclass ``obj`` with the fields in ``d`` replaced (nested tables recurse)."""
    names = {f.name for f in dataclasses.fields(obj)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {unknown}; valid keys: {sorted(names)}")
    hints = _hints(type(obj))
    new = {}
    for k, v in d.items():
        cur = getattr(obj, k)
        if dataclasses.is_dataclass(cur) and isinstance(v, dict):
            new[k] = replace_from_dict(cur, v, f"{where}.{k}")
        elif isinstance(cur, dict) and isinstance(v, dict):  # tables merge: the keys not given keep their values
            new[k] = {**cur, **_coerce(v, hints[k], f"{where}.{k}")}
        else:
            new[k] = _coerce(v, hints[k], f"{where}.{k}")
    try:
        return dataclasses.replace(obj, **new)
    except ValueError as e:  # the config's own check of a value (its __post_init__)
        raise ConfigError(str(e)) from None


def load_config_file(path: str | Path, base: Any) -> Any:
    """``base`` with the fields of a TOML file replaced."""
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text())
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML ({exc})") from None
    return replace_from_dict(base, raw, str(p))


def parse_override(text: str) -> dict:
    """``a.b=value`` -> {"a": {"b": value}}; the value is read as TOML (number, bool, list, string), else a string."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected key=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {text!r}: empty key")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    out: dict = {}
    cur = out
    parts = key.split(".")
    for p in parts[:-1]:
        cur = cur.setdefault(p, {})
    cur[parts[-1]] = value
    return out


def apply_overrides(obj: Any, overrides: tuple[str, ...] | list[str]) -> Any:
    for o in overrides:
        key = o.split("=", 1)[0].strip()
        try:
            obj = replace_from_dict(obj, parse_override(o), "config")
        except ConfigError as e:
            raise ConfigError(f"--set {key}: {str(e).removeprefix('config: ').removeprefix('config.')}") from None
    return obj


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML for {v!r}")


def to_toml(obj: Any, prefix: str = "") -> str:
    """TOML text of a dataclass (None fields become comments: TOML has no null)."""
    scalars: list[str] = []
    tables: list[tuple[str, Any]] = []
    arrays: list[tuple[str, Any]] = []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            tables.append((f.name, v))
        elif isinstance(v, tuple) and v and all(dataclasses.is_dataclass(x) for x in v):
            arrays.append((f.name, v))
        elif isinstance(v, dict):
            tables.append((f.name, v))
        elif v is None:
            scalars.append(f"# {f.name} = (unset)")
        else:
            scalars.append(f"{f.name} = {_toml_value(v)}")
    out = "\n".join(scalars) + ("\n" if scalars else "")
    for name, t in tables:
        full = f"{prefix}{name}"
        if isinstance(t, dict):
            out += f"\n[{full}]\n" + "".join(f"{k} = {_toml_value(x)}\n" for k, x in t.items())
        else:
            out += f"\n[{full}]\n" + to_toml(t, full + ".")
    for name, items in arrays:
        for x in items:
            out += f"\n[[{prefix}{name}]]\n" + to_toml(x, f"{prefix}{name}.")
    return out
