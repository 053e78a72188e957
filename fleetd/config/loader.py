"""Reading fleetd.toml (stdlib tomllib) and applying command-line overrides."""

from __future__ import annotations

import logging
import re
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fleetd.config.errors import ConfigError
from fleetd.config.fields import SettingInfo, iter_settings, setting_type
from fleetd.config.schema import FleetConfig

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping

logger = logging.getLogger(__name__)

OVERRIDES_SOURCE = "<overrides>"
"""The source label errors name for values that came from overrides rather than a file."""

_POSITION = re.compile(r"\s*\(at line (\d+), column (\d+)\)$")
_END_OF_DOCUMENT = re.compile(r"\s*\(at end of document\)$")


def load_config(path: Path | str | None) -> FleetConfig:
    """Load and validate a ``fleetd.toml`` file.

    Parameters
    ----------
    path : Path, str or None
        The file to read; errors name it as given. None gives the defaults (every key has
        one, so no file is needed).

    Returns
    -------
    FleetConfig

    Raises
    ------
    ConfigError
        If the file cannot be read, is not UTF-8 or not valid TOML (``path:line:col: ...``), or
        holds an unknown key, a value of the wrong type or out of range, or inconsistent values.
    """
    if path is None:
        return FleetConfig()
    source = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as error:
        reason = error.strerror or str(error)
        raise ConfigError(source, f"cannot read config file: {reason}") from error
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        line = raw[: error.start].count(b"\n") + 1
        column = error.start - (raw.rfind(b"\n", 0, error.start) + 1) + 1
        raise ConfigError(
            source, "config file is not valid UTF-8", line=line, column=column
        ) from error
    data = _parse_toml(text, source)
    config = FleetConfig.from_mapping(data, source=source)
    logger.debug("loaded config from %s", source)
    return config


def _parse_toml(text: str, source: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        message = str(error)
        line = getattr(error, "lineno", None)
        column = getattr(error, "colno", None)
        if (match := _POSITION.search(message)) is not None:
            line, column = int(match.group(1)), int(match.group(2))
            message = message[: match.start()]
        elif (match := _END_OF_DOCUMENT.search(message)) is not None:
            line = text.count("\n") + 1
            column = len(text) - (text.rfind("\n") + 1) + 1
            message = f"{message[: match.start()]} (at end of file)"
        raise ConfigError(source, f"invalid TOML: {message}", line=line, column=column) from error


def config_from_mapping(data: Mapping[str, Any], source: str = OVERRIDES_SOURCE) -> FleetConfig:
    """Validate already-parsed TOML data (nested tables) and build a FleetConfig.

    Raises
    ------
    ConfigError
        Naming ``source`` and the dotted key, as :func:`load_config` does.
    """
    return FleetConfig.from_mapping(data, source=source)


def apply_overrides(
    config: FleetConfig, overrides: Mapping[str, Any], *, source: str = OVERRIDES_SOURCE
) -> FleetConfig:
    """Return ``config`` with dotted keys replaced (``{"robots.count": 4}``), validated.

    Keys inside plugin tables work too (``{"plugins.astar.cost_weight": 2.0}``). The result is
    validated exactly like a file, including the cross-key rules.

    Raises
    ------
    ConfigError
        Naming ``source`` and the dotted key.
    """
    return config.with_overrides(overrides, source=source)


def parse_overrides(items: Iterable[str], *, source: str = OVERRIDES_SOURCE) -> dict[str, Any]:
    """Parse ``KEY=VALUE`` command-line strings into an overrides mapping.

    The value is read as a TOML value (``4``, ``2.5``, ``true``, ``[[0, 0, 0]]``, ``"maze"``);
    for string settings, and for values that are not valid TOML, the raw text is taken as a
    string, so ``world.name=maze`` needs no quotes. Types are checked later, when the
    overrides are applied.

    Raises
    ------
    ConfigError
        When an item has no ``=`` or an empty key.
    """
    overrides: dict[str, Any] = {}
    for item in items:
        key, separator, text = item.partition("=")
        key, text = key.strip(), text.strip()
        if not separator or not key:
            raise ConfigError(
                source, f"override {item!r} is not KEY=VALUE (e.g. robots.count=4)", key=key or None
            )
        overrides[key] = _parse_value(key, text)
    return overrides


def _parse_value(key: str, text: str) -> Any:
    try:
        value = tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text
    if setting_type(FleetConfig, key) is str and not isinstance(value, str):
        return text
    return value


def settings() -> tuple[SettingInfo, ...]:
    """Every ``fleetd.toml`` setting (dotted key, type, default, help, bounds), in file order."""
    return tuple(iter_settings(FleetConfig))
