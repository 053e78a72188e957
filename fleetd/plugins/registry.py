"""PluginRegistry: the named factories of one plugin role, and PluginError."""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic

from fleetd.config import FrozenMapping
from fleetd.plugins.protocols import PluginT

if TYPE_CHECKING:
    from collections.abc import Mapping

    from fleetd.plugins.protocols import PluginFactory


class PluginError(Exception):
    """A plugin could not be loaded, registered, found or built.

    The message names the plugin (by name and source) and, for unknown names, lists the
    installed ones.
    """


@dataclass(frozen=True, slots=True)
class _Entry(Generic[PluginT]):
    factory: PluginFactory[PluginT]
    source: str


class PluginRegistry(Generic[PluginT]):
    """The factories registered for one role (planners, mergers, ...), by name.

    Parameters
    ----------
    role : str
        Role name used in listings: ``"planner"``, ``"exploration"``, ...
    kind : str, optional
        What one plugin of the role is called in messages (``"exploration strategy"``);
        defaults to ``role``.
    """

    def __init__(self, role: str, kind: str | None = None) -> None:
        self.role = role
        self.kind = kind or role
        self._entries: dict[str, _Entry[PluginT]] = {}

    def register(self, name: str, factory: PluginFactory[PluginT], *, source: str) -> None:
        """Add ``factory`` under ``name``.

        Parameters
        ----------
        name : str
            The name configs select, e.g. ``"astar"``.
        factory : Callable[[Mapping[str, Any]], PluginT]
            Builds the object from an options mapping.
        source : str
            Who registered it (a module name or an entry point), for messages and listings.

        Raises
        ------
        PluginError
            If ``name`` is not a non-empty string, ``factory`` is not callable, or ``name`` is
            already registered (naming both sources).
        """
        if not isinstance(name, str) or not name.strip():
            raise PluginError(f"{source} registered a {self.kind} with an invalid name {name!r}")
        if not callable(factory):
            raise PluginError(
                f"{source} registered {self.kind} {name!r} with a factory that is not callable: "
                f"{factory!r}"
            )
        existing = self._entries.get(name)
        if existing is not None:
            raise PluginError(
                f"duplicate {self.kind} {name!r}: registered by {existing.source} "
                f"and again by {source}"
            )
        self._entries[name] = _Entry(factory, source)

    def names(self) -> tuple[str, ...]:
        """The registered names, sorted."""
        return tuple(sorted(self._entries))

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __len__(self) -> int:
        return len(self._entries)

    def source(self, name: str) -> str:
        """Who registered ``name``.

        Raises
        ------
        PluginError
            If ``name`` is not registered.
        """
        return self._entry(name).source

    def create(self, name: str, options: Mapping[str, Any] | None = None) -> PluginT:
        """Build the plugin ``name`` from ``options`` (its ``[plugins.<name>]`` table).

        Raises
        ------
        PluginError
            If ``name`` is not registered (listing the installed names), or its factory
            rejects the options or fails (the original exception is chained).
        """
        entry = self._entry(name)
        try:
            return entry.factory(FrozenMapping() if options is None else options)
        except Exception as error:
            reason = str(error).strip().splitlines()[0] if str(error).strip() else ""
            raise PluginError(
                f"{self.kind} {name!r} (from {entry.source}) could not be created with options "
                f"{dict(options or {})!r}: {type(error).__name__}: {reason}"
            ) from error

    def unknown_message(self, name: str) -> str:
        """``"unknown planner 'foo'; installed: astar, ompl"`` (with a did-you-mean if close)."""
        installed = ", ".join(self.names()) or "none"
        close = difflib.get_close_matches(name, self.names(), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        return f"unknown {self.kind} {name!r}{hint}; installed: {installed}"

    def _entry(self, name: str) -> _Entry[PluginT]:
        entry = self._entries.get(name)
        if entry is None:
            raise PluginError(self.unknown_message(name))
        return entry
