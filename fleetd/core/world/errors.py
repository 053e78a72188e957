"""The world package's exception family."""

from __future__ import annotations


class WorldError(ValueError):
    """A world that cannot be built or used: unknown name, bad map file, no room for the robots."""
