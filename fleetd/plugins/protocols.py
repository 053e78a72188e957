"""The types of the plugin registration API: factories and the ``register`` callable."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, TypeAlias, TypeVar

PluginT = TypeVar("PluginT")

PluginFactory: TypeAlias = Callable[[Mapping[str, Any]], PluginT]
"""Builds one plugin object from its ``[plugins.<name>]`` options (possibly empty)."""

Register: TypeAlias = Callable[[str, PluginFactory[PluginT]], None]
"""The callable registration hooks receive: ``register(name, factory)``."""
