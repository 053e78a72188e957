"""Settings driven by dataclass fields: metadata, type checks, building and overriding tables.

A settings class is a frozen dataclass whose fields carry type hints and ``setting()``
metadata (``help``, and optionally ``min``/``max`` inclusive bounds and ``choices``). Fields
whose type is another such dataclass are sections. Supported leaf types: ``bool``, ``int``,
``float``, ``str``, ``tuple[X, ...]``, fixed-length ``tuple[X, Y, ...]`` and ``Mapping[str, X]``
(free-form tables, frozen). Nothing here knows fleetd's schema; adding a key means adding a field.
"""

from __future__ import annotations

import dataclasses
import datetime
import difflib
import functools
import json
import math
import typing
from collections.abc import Iterator, Mapping
from typing import Any

from fleetd.config.errors import ConfigError
from fleetd.config.frozen import FrozenMapping, freeze, thaw

_MAX_LITERAL = 60


def setting(
    default: Any,
    help: str,
    *,
    min: float | None = None,
    max: float | None = None,
    choices: tuple[str, ...] | None = None,
) -> Any:
    """Declare one setting: a dataclass field with its default and validation metadata.

    Parameters
    ----------
    default : Any
        The value used when the key is absent. Must be immutable.
    help : str
        One sentence, with units, shown by ``fleetd config`` listings.
    min, max : float, optional
        Inclusive bounds for numbers.
    choices : tuple of str, optional
        The allowed values of a string setting.
    """
    metadata: dict[str, Any] = {"help": help}
    if min is not None:
        metadata["min"] = min
    if max is not None:
        metadata["max"] = max
    if choices is not None:
        metadata["choices"] = tuple(choices)
    return dataclasses.field(default=default, metadata=metadata)


@dataclasses.dataclass(frozen=True, slots=True)
class SettingInfo:
    """Description of one leaf setting, for listings and documentation.

    Attributes
    ----------
    key : str
        Dotted key, e.g. ``"robots.count"``.
    type_name : str
        TOML-style type name, e.g. ``"float"`` or ``"array of arrays of 3 floats"``.
    default : Any
        Default value.
    help : str
        Help text (with units).
    min, max : float or None
        Inclusive bounds, when declared.
    choices : tuple of str or None
        Allowed values, when declared.
    """

    key: str
    type_name: str
    default: Any
    help: str
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _is_section(hint: Any) -> bool:
    return isinstance(hint, type) and dataclasses.is_dataclass(hint)


def _default_of(field: dataclasses.Field[Any]) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    raise TypeError(f"setting '{field.name}' has no default")


def iter_settings(cls: type, prefix: str = "") -> Iterator[SettingInfo]:
    """Yield every leaf setting of the settings class ``cls``, sections flattened, in order."""
    hints = _hints(cls)
    for field in dataclasses.fields(cls):
        key = f"{prefix}{field.name}"
        hint = hints[field.name]
        if _is_section(hint):
            yield from iter_settings(hint, f"{key}.")
            continue
        meta = field.metadata
        yield SettingInfo(
            key=key,
            type_name=type_name(hint),
            default=_default_of(field),
            help=meta.get("help", ""),
            min=meta.get("min"),
            max=meta.get("max"),
            choices=meta.get("choices"),
        )


def setting_type(cls: type, dotted: str) -> Any | None:
    """Return the type hint of the setting at ``dotted`` in ``cls``, or None if there is none.

    Keys inside free-form tables (``plugins.astar.cost_weight``) have no declared type: None.
    """
    current: Any = cls
    for part in dotted.split("."):
        if not _is_section(current):
            return None
        hints = _hints(current)
        if part not in hints:
            return None
        current = hints[part]
    return None if _is_section(current) else current


def type_name(hint: Any) -> str:
    """TOML-style name of a setting type, as used in error messages."""
    names = {bool: "boolean", int: "integer", float: "float", str: "string"}
    if hint in names:
        return names[hint]
    if hint is Any:
        return "value"
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"array of {_plural(type_name(args[0]))}"
        if len(set(args)) == 1:
            return f"array of {len(args)} {_plural(type_name(args[0]))}"
        return "array [" + ", ".join(type_name(arg) for arg in args) + "]"
    if origin is Mapping:
        return "table"
    if _is_section(hint):
        return "table"
    raise TypeError(f"unsupported setting type {hint!r}")


def _plural(name: str) -> str:
    if name.startswith("array"):
        return "arrays" + name[len("array") :]
    if name == "table":
        return "tables"
    return name + "s"


def toml_literal(value: Any) -> str:
    """Render ``value`` the way it would be written in TOML (shortened if long)."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = json.dumps(value, ensure_ascii=False)
    elif isinstance(value, float):
        text = "nan" if math.isnan(value) else repr(value)
    elif isinstance(value, int):
        text = str(value)
    elif isinstance(value, list | tuple):
        text = "[" + ", ".join(toml_literal(item) for item in value) + "]"
    elif isinstance(value, Mapping):
        text = "{" + ", ".join(f"{k} = {toml_literal(v)}" for k, v in value.items()) + "}"
    elif isinstance(value, datetime.date | datetime.time):
        text = value.isoformat()
    else:
        text = repr(value)
    return text if len(text) <= _MAX_LITERAL else text[: _MAX_LITERAL - 3] + "..."


def describe(value: Any) -> str:
    """``'string "abc"'``, ``'integer 3'``, ...: a value with its TOML type, for messages."""
    if isinstance(value, bool):
        kind = "boolean"
    elif isinstance(value, int):
        kind = "integer"
    elif isinstance(value, float):
        kind = "float"
    elif isinstance(value, str):
        kind = "string"
    elif isinstance(value, list | tuple):
        kind = "array"
    elif isinstance(value, Mapping):
        kind = "table"
    elif isinstance(value, datetime.datetime):
        kind = "datetime"
    elif isinstance(value, datetime.date):
        kind = "date"
    elif isinstance(value, datetime.time):
        kind = "time"
    else:
        kind = type(value).__name__
    return f"{kind} {toml_literal(value)}"


def _coerce(value: Any, hint: Any, key: str, source: str) -> Any:
    """Check ``value`` against ``hint`` and return it in its immutable, typed form."""

    def wrong_type(expected: str | None = None) -> ConfigError:
        expected = expected or type_name(hint)
        return ConfigError(source, f"{key}: expected {expected}, got {describe(value)}", key=key)

    if hint is Any:
        return freeze(value)
    is_number = isinstance(value, int | float) and not isinstance(value, bool)
    if hint is bool or hint is str:
        if isinstance(value, hint):
            return value
        raise wrong_type()
    if hint is int:
        if is_number and isinstance(value, int):
            return value
        raise wrong_type()
    if hint is float:
        if not is_number:
            raise wrong_type()
        number = float(value)
        if not math.isfinite(number):
            raise wrong_type("a finite float")
        return number
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise wrong_type()
        if len(args) == 2 and args[1] is Ellipsis:
            item_hints = [args[0]] * len(value)
        elif len(value) != len(args):
            raise wrong_type()
        else:
            item_hints = list(args)
        return tuple(
            _coerce(item, item_hint, f"{key}[{index}]", source)
            for index, (item, item_hint) in enumerate(zip(value, item_hints, strict=True))
        )
    if origin is Mapping:
        if not isinstance(value, Mapping):
            raise wrong_type()
        value_hint = args[1] if args else Any
        return FrozenMapping(
            {
                name: _coerce(item, value_hint, f"{key}.{name}", source)
                for name, item in value.items()
            }
        )
    raise TypeError(f"setting '{key}' has unsupported type {hint!r}")


def _check_bounds(value: Any, meta: Mapping[str, Any], key: str, source: str) -> None:
    choices = meta.get("choices")
    if choices is not None and value not in choices:
        allowed = ", ".join(toml_literal(choice) for choice in choices)
        close = difflib.get_close_matches(str(value), choices, n=1)
        hint = f" (did you mean {toml_literal(close[0])}?)" if close else ""
        raise ConfigError(
            source, f"{key} = {toml_literal(value)} is not one of {allowed}{hint}", key=key
        )
    if not isinstance(value, int | float) or isinstance(value, bool):
        return
    low, high = meta.get("min"), meta.get("max")
    if (low is None or value >= low) and (high is None or value <= high):
        return
    if low is not None and high is not None:
        rule = f"must be between {toml_literal(low)} and {toml_literal(high)}"
    elif low is not None:
        rule = f"must be >= {toml_literal(low)}"
    else:
        rule = f"must be <= {toml_literal(high)}"
    raise ConfigError(source, f"{key} = {toml_literal(value)} is out of range: {rule}", key=key)


def _keys_elsewhere(cls: type, name: str, prefix: str = "") -> list[str]:
    """Dotted keys named ``name`` in any section of ``cls`` (for 'did you mean' hints)."""
    found = []
    for field_name, hint in _hints(cls).items():
        if field_name == name and not _is_section(hint) and prefix:
            found.append(f"{prefix}{field_name}")
        if _is_section(hint):
            found.extend(_keys_elsewhere(hint, name, f"{prefix}{field_name}."))
    return found


def _unknown_key(
    root: type, name: str, dotted: str, value: Any, candidates: list[str], source: str
) -> ConfigError:
    kind = "section" if isinstance(value, Mapping) and dotted == name else "key"
    close = difflib.get_close_matches(name, candidates, n=1)
    elsewhere = [key for key in _keys_elsewhere(root, name) if key != dotted]
    if close:
        hint = f" (did you mean '{close[0]}'?)"
    elif elsewhere:
        hint = f" (did you mean '{elsewhere[0]}'?)"
    elif dotted == name:
        hint = f"; valid sections: {', '.join(candidates)}"
    else:
        section = dotted[: -len(name) - 1]
        hint = f"; valid keys in [{section}]: {', '.join(candidates)}"
    return ConfigError(source, f"unknown {kind} '{dotted}'{hint}", key=dotted)


def build(
    cls: type,
    table: Mapping[str, Any],
    *,
    source: str,
    prefix: str = "",
    root: type | None = None,
) -> Any:
    """Build the settings dataclass ``cls`` from a TOML-style table, validating every key.

    Parameters
    ----------
    cls : dataclass type
        The settings class.
    table : Mapping[str, Any]
        Parsed TOML (or override) data. Absent keys take their defaults.
    source : str
        File path or source label named in errors.
    prefix : str
        Dotted prefix of ``table`` (``"robots."``), for messages.
    root : type, optional
        The outermost settings class, searched for keys written in the wrong section.

    Raises
    ------
    ConfigError
        On the first unknown key, wrong type or out-of-range value, in table order.
    """
    root = root or cls
    fields = {field.name: field for field in dataclasses.fields(cls)}
    hints = _hints(cls)
    values: dict[str, Any] = {}
    for name, value in table.items():
        dotted = f"{prefix}{name}"
        if name not in fields:
            raise _unknown_key(root, name, dotted, value, list(fields), source)
        hint = hints[name]
        if _is_section(hint):
            if not isinstance(value, Mapping):
                raise ConfigError(
                    source,
                    f"{dotted}: expected a [{dotted}] table, got {describe(value)}",
                    key=dotted,
                )
            values[name] = build(hint, value, source=source, prefix=f"{dotted}.", root=root)
            continue
        coerced = _coerce(value, hint, dotted, source)
        _check_bounds(coerced, fields[name].metadata, dotted, source)
        values[name] = coerced
    return cls(**values)


def to_mapping(instance: Any) -> dict[str, Any]:
    """Convert a settings dataclass to nested dicts and lists (TOML-shaped, mutable)."""
    result: dict[str, Any] = {}
    for field in dataclasses.fields(instance):
        value = getattr(instance, field.name)
        is_section = dataclasses.is_dataclass(value) and not isinstance(value, type)
        result[field.name] = to_mapping(value) if is_section else thaw(value)
    return result


def merge_overrides(
    table: dict[str, Any], overrides: Mapping[str, Any], *, source: str
) -> dict[str, Any]:
    """Set dotted keys (``{"robots.count": 4}``) in the nested dict ``table``, in place.

    Missing intermediate tables are created (an unknown section is then reported by
    :func:`build`). A table value is merged key by key into an existing table rather than
    replacing it, so ``{"plugins.astar": {"cost_weight": 2.0}}`` keeps other astar options.

    Raises
    ------
    ConfigError
        When a key is empty or descends into a value that is not a table.
    """
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        if not all(part.strip() for part in parts):
            raise ConfigError(
                source,
                f"invalid key {dotted!r}: expected a dotted name like 'robots.count'",
                key=dotted,
            )
        current = table
        for depth, part in enumerate(parts[:-1]):
            child = current.setdefault(part, {})
            if not isinstance(child, dict):
                parent = ".".join(parts[: depth + 1])
                raise ConfigError(
                    source, f"cannot set '{dotted}': '{parent}' is a value, not a table", key=dotted
                )
            current = child
        leaf, new = parts[-1], thaw(value)
        if isinstance(new, dict) and isinstance(current.get(leaf), dict):
            merge_overrides(current[leaf], new, source=source)
        else:
            current[leaf] = new
    return table
