"""Plugin system: hook specs, the typed plugin-manager facade, built-in plugin names."""

from __future__ import annotations

from fleetd.plugins.markers import hookimpl, hookspec

__all__ = ["hookimpl", "hookspec"]
