"""Helpers shared by every typed dataclass config: dotted overrides, dict/YAML round trips.

Each config is a frozen dataclass that validates itself in ``__post_init__``; these helpers
only build and rebuild them, so validation always runs on the final values.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any, TypeVar

import yaml

C = TypeVar("C")


class _SafeLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads ``1e-4`` as a float.

    PyYAML follows YAML 1.1, where a float needs a dot (``1.0e-4``), so ``critic_lr=1e-4``
    arrived as the string "1e-4"; YAML 1.2 and every reader expect a number.
    """


_SafeLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"^[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?|\.[0-9_]+(?:[eE][-+]?[0-9]+)?"
        r"|[0-9][0-9_]*[eE][-+]?[0-9]+|\.inf|\.Inf|\.INF|\.nan|\.NaN|\.NAN)$"
    ),
    list("-+0123456789."),
)


def safe_load(text: str) -> Any:
    """``yaml.safe_load`` with YAML 1.2 floats (a SafeLoader: no arbitrary objects)."""
    return yaml.load(text, Loader=_SafeLoader)  # noqa: S506 - _SafeLoader is a SafeLoader


class InputError(ValueError):
    """A bad config value, file, argument or action, named with what is allowed.

    The CLI prints these as one line; any other exception is a bug and keeps its traceback.
    A ``ValueError`` subclass, so ``except ValueError`` in user code still catches it.
    """


def check(condition: bool, field: str, allowed: str, value: Any) -> None:
    """Raise :class:`InputError` naming ``field``, the value given and what is allowed."""
    if not condition:
        raise InputError(f"{field}: got {value!r}; allowed: {allowed}")


def check_finite(config: Any, prefix: str = "") -> None:
    """Refuse NaN and infinity in every number of a config's own fields (not nested configs).

    Limits such as ``x > 0`` let ``inf`` through, and an infinite speed or weight turns the
    observations into NaN several calls later, where nothing names the field.
    """

    def numbers(v: Any) -> list[float]:
        if isinstance(v, bool):
            return []
        if isinstance(v, (int, float)):
            return [v]
        if isinstance(v, (tuple, list)):
            return [x for item in v for x in numbers(item)]
        return []

    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            continue
        if not all(math.isfinite(x) for x in numbers(value)):
            raise InputError(f"{prefix}{f.name}: got {value!r}; allowed: finite numbers")


def check_range(field: str, value: Any, name: str = "range") -> None:
    """A ``(low, high)`` pair of non-negative numbers with ``low <= high``."""
    ok = (
        isinstance(value, tuple)
        and len(value) == 2
        and all(isinstance(v, (int, float)) for v in value)
        and 0 <= value[0] <= value[1]
    )
    check(ok, field, f"a {name} (low, high) with 0 <= low <= high", value)


def to_dict(config: Any) -> dict[str, Any]:
    """Plain nested dict (tuples become lists) suitable for YAML/JSON."""

    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        return v

    return plain(config)


def _coerce(annotation: Any, value: Any, field: str) -> Any:
    """Convert YAML/CLI values (lists, strings) to the field's annotated type."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if dataclasses.is_dataclass(annotation):
        if dataclasses.is_dataclass(value):
            return value
        check(isinstance(value, dict), field, "a mapping of its fields", value)
        return from_dict(annotation, value, prefix=f"{field}.")
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        non_none = [a for a in args if a is not type(None)]
        last_error: Exception | None = None
        for a in non_none:
            try:
                return _coerce(a, value, field)
            except (InputError, TypeError) as err:
                last_error = err
        raise InputError(str(last_error))
    if origin is tuple:
        check(isinstance(value, (list, tuple)), field, f"a list for {annotation}", value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(args[0], v, f"{field}[{i}]") for i, v in enumerate(value))
        check(len(value) == len(args), field, f"{len(args)} items", value)
        return tuple(
            _coerce(a, v, f"{field}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if annotation is float:
        check(
            isinstance(value, (int, float)) and not isinstance(value, bool),
            field,
            "a number",
            value,
        )
        return float(value)
    if annotation is int:
        check(isinstance(value, int) and not isinstance(value, bool), field, "an integer", value)
        return value
    if annotation is bool:
        check(isinstance(value, bool), field, "true or false", value)
        return value
    if annotation is str:
        check(isinstance(value, str), field, "a string", value)
        return value
    return value


def _preset(cls: type, key: str, value: Any) -> dict[str, Any]:
    """The fields that ``cls.PRESETS`` sets when field ``key`` is given ``value`` ({} if none).

    A value the table does not hold sets nothing: the config's own check then refuses it.
    """
    table = getattr(cls, "PRESETS", {}).get(key, {})
    return dict(table[value]) if isinstance(value, str) and value in table else {}


def _under_presets(cls: type, data: dict[str, Any]) -> dict[str, Any]:
    """``data`` over the presets its preset fields name: given keys win over preset ones."""
    for key in getattr(cls, "PRESETS", {}):
        if key in data:
            data = {**_preset(cls, key, data[key]), **data}
    return data


def from_dict(cls: type[C], data: dict[str, Any], prefix: str = "") -> C:
    """Build ``cls`` from a nested dict, rejecting unknown keys by name."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    renamed = getattr(cls, "RENAMED_FIELDS", {})
    old = sorted(set(data) & set(renamed))
    if old:
        raise InputError(f"{prefix}{old[0]}: {renamed[old[0]]}")
    unknown = sorted(set(data) - names)
    if unknown:
        raise InputError(
            f"{prefix}{unknown[0]}: unknown field of {cls.__name__}; allowed: {sorted(names)}"
        )
    data = _under_presets(cls, data)
    kwargs = {k: _coerce(hints[k], v, f"{prefix}{k}") for k, v in data.items()}
    try:
        return cls(**kwargs)
    except InputError as err:  # a nested config's own check names the field without its path
        if prefix and not str(err).startswith(prefix):
            raise InputError(f"{prefix}{err}") from None
        raise


def apply_overrides(config: C, overrides: dict[str, Any]) -> C:
    """Return a copy of ``config`` with dotted keys (``"uav.max_speed"``) replaced.

    A key of a preset field (``scenario``, see ``EnvConfig.PRESETS``) first writes its
    preset's fields into the config; every override of the call then applies on top.
    """
    data = to_dict(config)
    renamed = getattr(type(config), "RENAMED_FIELDS", {})
    for key, value in overrides.items():
        *path, name = key.split(".")
        node, sub = data, config
        for part in path:  # a bad path sets no preset; the loop below names it
            sub, node = getattr(sub, part, None), node.get(part)
            if not isinstance(node, dict):
                break
        if isinstance(node, dict) and dataclasses.is_dataclass(sub):
            node.update(_preset(type(sub), name, value))
    for key, value in overrides.items():
        node = data
        parts = key.split(".")
        if parts[0] in renamed:
            raise InputError(f"{key}: {renamed[parts[0]]}")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise InputError(
                    f"{key}: {part!r} is not a nested config of {type(config).__name__}"
                )
            node = node[part]
        if parts[-1] not in node:
            raise InputError(
                f"{key}: unknown field of {type(config).__name__}; allowed: {sorted(node)}"
            )
        node[parts[-1]] = to_dict(value) if dataclasses.is_dataclass(value) else value
    return from_dict(type(config), data)


def parse_cli_overrides(items: list[str]) -> dict[str, Any]:
    """``["uav.max_speed=3", "layout=null"]`` -> dict, values parsed as YAML scalars."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise InputError(f"override {item!r}: expected key=value")
        key, raw = item.split("=", 1)
        out[key.strip()] = safe_load(raw)
    return out


def load_yaml(cls: type[C], path: str | Path) -> C:
    """Load a config from YAML with a safe loader (:func:`safe_load`); errors name the file."""
    path = Path(path)
    try:
        data = safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as err:
        raise InputError(f"{path}: cannot read config: {err}") from err
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping of config fields, got {type(data).__name__}")
    try:
        return from_dict(cls, data)
    except InputError as err:
        raise InputError(f"{path}: {err}") from err


def json_text(value: Any, indent: int | None = 1) -> str:
    """``value`` as JSON that strict parsers read: NaN and infinities (an interval that
    does not exist, such as Welch's of a single seed) become ``null``."""

    def finite(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: finite(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [finite(x) for x in v]
        return v

    return json.dumps(finite(value), indent=indent, allow_nan=False)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and a rename: a reader (or a run
    killed mid-write) never sees half a file."""
    write_atomic(path, lambda f: f.write(text), "w")


def write_atomic(path: str | Path, write: Callable[[IO], Any], mode: str = "wb") -> None:
    """``write(f)`` into a temporary file beside ``path``, fsync, then rename it to ``path``:
    a reader, a run killed mid-write or a power loss never leaves half a file. The
    temporary file is the writing process's own, so two processes writing the same file
    (two queue lanes archiving one sweep) each rename a whole file, the last one winning."""
    path = Path(path)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, mode) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def cached_json(path: str | Path, key: Any, compute: Callable[[], Any], field: str) -> Any:
    """``compute()``'s value, kept in the JSON file ``path`` as ``{"key": key, field: value}``
    and read back while ``key`` is the same; a stale, torn or foreign file is computed again
    (a cache never holds the only copy of anything)."""
    path = Path(path)
    try:
        saved = json.loads(path.read_text())
        if saved.get("key") == key and field in saved:
            return saved[field]
    except (OSError, ValueError, AttributeError):  # missing, not JSON, or not an object
        pass
    value = compute()
    write_text_atomic(path, json.dumps({"key": key, field: value}, indent=1))
    return value


def save_yaml(config: Any, path: str | Path) -> None:
    """Write the resolved config as YAML (atomically: temp file then rename)."""
    write_text_atomic(path, yaml.safe_dump(to_dict(config), sort_keys=False))
