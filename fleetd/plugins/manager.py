"""The typed plugin-manager facade: loads plugins and fills one registry per role.

This is the only module that calls ``pm.hook.*``. Built-in plugins are modules named in
:data:`DEFAULT_PLUGINS`, imported by name; third-party plugins are found through entry points
in the ``fleetd`` group, e.g. in a plugin's ``pyproject.toml``::

    [project.entry-points.fleetd]
    myplanner = "fleetd_myplanner"
"""

from __future__ import annotations

import difflib
import importlib
import importlib.metadata
import logging
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING, Any

import pluggy

from fleetd.plugins import hookspecs
from fleetd.plugins.markers import PROJECT_NAME
from fleetd.plugins.registry import PluginError, PluginRegistry

if TYPE_CHECKING:
    from collections.abc import Iterable, Sequence

    from fleetd.config import FleetConfig
    from fleetd.core.allocation.protocol import Allocator
    from fleetd.core.exploration.protocol import ExplorationStrategy
    from fleetd.core.merging.maps import MapMerger
    from fleetd.core.planning.protocol import Planner
    from fleetd.core.planning.smoothing import PathSmoother
    from fleetd.plugins.protocols import PluginFactory

__all__ = [
    "DEFAULT_PLUGINS",
    "ENTRY_POINT_GROUP",
    "ROLES",
    "PluginError",
    "PluginManager",
]

logger = logging.getLogger(__name__)

DEFAULT_PLUGINS: tuple[str, ...] = (
    "plugins_builtin.astar",
    "plugins_builtin.ompl_planner",
    "plugins_builtin.frontier",
    "plugins_builtin.rrtstar",
    "plugins_builtin.logodds_merger",
    "plugins_builtin.overlap_merger",
    "plugins_builtin.hungarian",
    "plugins_builtin.greedy",
    "plugins_builtin.nearest",
    "plugins_builtin.bspline",
)
"""Modules of the built-in plugins, imported by name (a missing one is skipped)."""

ENTRY_POINT_GROUP = PROJECT_NAME
"""The entry-point group third-party plugins are published under."""


@dataclass(frozen=True, slots=True)
class _Role:
    name: str
    kind: str
    plural: str
    hook: str
    config_key: str | None


_ROLES: tuple[_Role, ...] = (
    _Role(
        "exploration",
        "exploration strategy",
        "exploration strategies",
        "fleetd_register_exploration_strategies",
        "exploration.strategy",
    ),
    _Role("planner", "planner", "planners", "fleetd_register_planners", "planning.planner"),
    _Role("merger", "merger", "mergers", "fleetd_register_mergers", "merging.merger"),
    _Role(
        "allocator", "allocator", "allocators", "fleetd_register_allocators", "allocation.allocator"
    ),
    _Role("smoother", "smoother", "smoothers", "fleetd_register_smoothers", "planning.smoother"),
)

ROLES: tuple[str, ...] = tuple(role.name for role in _ROLES)
"""Role names, in listing order: exploration, planner, merger, allocator, smoother."""


def _new_registry(role_name: str) -> PluginRegistry[Any]:
    role = next(role for role in _ROLES if role.name == role_name)
    return PluginRegistry(role.name, role.kind)


def _is_missing(error: ModuleNotFoundError, module_name: str) -> bool:
    """Whether ``error`` says ``module_name`` itself (or its package) does not exist."""
    missing = error.name
    return missing is not None and (module_name == missing or module_name.startswith(f"{missing}."))


def _one_line(error: BaseException) -> str:
    """``"TypeName: first line of the message"`` (pluggy's messages span several lines)."""
    if isinstance(error, PluginError):
        return str(error)
    lines = str(error).strip().splitlines()
    return f"{type(error).__name__}: {lines[0]}" if lines else type(error).__name__


def _entry_point_source(entry_point: importlib.metadata.EntryPoint) -> str:
    dist = entry_point.dist
    where = f" from {dist.name} {dist.version}" if dist is not None else ""
    return f"entry point {entry_point.name!r} ({entry_point.value}){where}"


class PluginManager:
    """Loads fleetd plugins and holds the registry of every role.

    Parameters
    ----------
    default_plugins : sequence of str
        Built-in plugin modules to import by name; one that does not exist is skipped (logged
        at debug level), one that fails while importing is an error.
    entry_points : bool
        Whether to load third-party plugins from the ``fleetd`` entry-point group.
    strict : bool
        If True, a third-party plugin that fails to load or register raises PluginError naming
        the entry point; if False it is logged as a warning and skipped.

    Attributes
    ----------
    exploration_strategies, planners, mergers, allocators, smoothers : PluginRegistry
        Filled by :meth:`load`.
    """

    def __init__(
        self,
        *,
        default_plugins: Sequence[str] = DEFAULT_PLUGINS,
        entry_points: bool = True,
        strict: bool = True,
    ) -> None:
        self.default_plugins = tuple(default_plugins)
        self.entry_points = entry_points
        self.strict = strict
        self.exploration_strategies: PluginRegistry[ExplorationStrategy] = _new_registry(
            "exploration"
        )
        self.planners: PluginRegistry[Planner] = _new_registry("planner")
        self.mergers: PluginRegistry[MapMerger] = _new_registry("merger")
        self.allocators: PluginRegistry[Allocator] = _new_registry("allocator")
        self.smoothers: PluginRegistry[PathSmoother] = _new_registry("smoother")
        self._pm = pluggy.PluginManager(PROJECT_NAME)
        self._pm.add_hookspecs(hookspecs)
        self._sources: dict[str, str] = {}
        self._third_party: set[str] = set()
        self._loaded = False

    def registry(self, role: str) -> PluginRegistry[Any]:
        """The registry of ``role`` (one of :data:`ROLES`).

        Raises
        ------
        PluginError
            For an unknown role, listing the roles.
        """
        registries: dict[str, PluginRegistry[Any]] = {
            "exploration": self.exploration_strategies,
            "planner": self.planners,
            "merger": self.mergers,
            "allocator": self.allocators,
            "smoother": self.smoothers,
        }
        if role not in registries:
            raise PluginError(f"unknown plugin role {role!r}; roles: {', '.join(ROLES)}")
        return registries[role]

    def load(self, extra_modules: Iterable[str | ModuleType] = ()) -> None:
        """Load built-in, extra and third-party plugins, then run every registration hook.

        Parameters
        ----------
        extra_modules : iterable of str or module
            More plugin modules (by import name, or already imported), loaded after the
            built-ins and before entry points. A missing or failing one is an error.

        Raises
        ------
        PluginError
            If a plugin module fails to import, declares an unknown ``fleetd_*`` hook, fails
            in a registration hook, or registers a name another plugin already has (both are
            named); also if called twice.
        """
        if self._loaded:
            raise PluginError("plugins are already loaded; create a new PluginManager")
        self._loaded = True
        for module_name in self.default_plugins:
            module = self._import_builtin(module_name)
            if module is not None:
                self._register(module, module.__name__, source=module.__name__)
        for extra in extra_modules:
            module = extra if isinstance(extra, ModuleType) else self._import_extra(extra)
            self._register(module, module.__name__, source=module.__name__)
        if self.entry_points:
            self._load_entry_points()
        for role in _ROLES:
            self._collect(role)
        logger.debug("plugins loaded: %s", self.describe())

    def _import_builtin(self, module_name: str) -> ModuleType | None:
        try:
            return importlib.import_module(module_name)
        except Exception as error:
            # Only the module itself being absent is a skip; a dependency missing inside it
            # (also ModuleNotFoundError) is a broken plugin.
            if isinstance(error, ModuleNotFoundError) and _is_missing(error, module_name):
                logger.debug("built-in plugin %s is not installed; skipped", module_name)
                return None
            raise PluginError(
                f"built-in plugin {module_name} failed to import: {_one_line(error)}"
            ) from error

    def _import_extra(self, module_name: str) -> ModuleType:
        try:
            return importlib.import_module(module_name)
        except Exception as error:
            raise PluginError(
                f"plugin module {module_name} failed to import: {_one_line(error)}"
            ) from error

    def _register(self, plugin: object, name: str, *, source: str) -> None:
        """Register ``plugin`` with pluggy, checking its hook names against the specs."""
        if self._pm.has_plugin(name):
            raise PluginError(f"plugin {source} is loaded twice")
        try:
            self._pm.register(plugin, name=name)
        except (pluggy.PluginValidationError, ValueError) as error:
            raise PluginError(f"plugin {source} has an invalid hook: {_one_line(error)}") from error
        self._check_hook_names(plugin, f"plugin {source}: ")
        self._sources[name] = source

    def _check_hook_names(self, plugin: object, prefix: str) -> None:
        """Reject (and unregister) ``plugin`` if it implements a hook no spec declares.

        Every plugin registered before it passed this check, so a pending hook is its own.
        """
        try:
            self._pm.check_pending()
        except pluggy.PluginValidationError as error:
            message = prefix + self._unknown_hook_hint(plugin)
            self._pm.unregister(plugin)
            raise PluginError(message) from error

    def _unknown_hook_hint(self, plugin: object) -> str:
        known = [role.hook for role in _ROLES]
        for impl_name in sorted(vars(self._pm.hook)):
            caller = getattr(self._pm.hook, impl_name)
            if impl_name.startswith("_") or caller.has_spec():
                continue
            if any(impl.plugin is plugin for impl in caller.get_hookimpls()):
                close = difflib.get_close_matches(impl_name, known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                return f"unknown hook {impl_name!r}{hint}; hooks: {', '.join(known)}"
        return "declares a hook with no fleetd hook spec"

    def _load_entry_points(self) -> None:
        for entry_point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            source = _entry_point_source(entry_point)
            if self._pm.has_plugin(entry_point.name):
                logger.warning(
                    "third-party plugin %s skipped: a plugin named %r is already loaded (from %s)",
                    source,
                    entry_point.name,
                    self._sources.get(entry_point.name, "?"),
                )
                continue
            try:
                loaded = self._pm.load_setuptools_entrypoints(
                    ENTRY_POINT_GROUP, name=entry_point.name
                )
                if loaded:
                    self._check_hook_names(self._pm.get_plugin(entry_point.name), "")
            except Exception as error:
                self._third_party_failed(source, error)
                continue
            if not loaded:
                logger.debug("third-party plugin %s is blocked; skipped", source)
                continue
            self._sources[entry_point.name] = source
            self._third_party.add(entry_point.name)
            logger.debug("loaded third-party plugin %s", source)

    def _third_party_failed(self, source: str, error: Exception) -> None:
        message = f"third-party plugin {source} failed to load: {_one_line(error)}"
        if self.strict:
            raise PluginError(message) from error
        logger.warning("%s (skipped)", message)

    def _collect(self, role: _Role) -> None:
        """Call ``role.hook`` plugin by plugin, so every registration names its source."""
        registry = self.registry(role.name)
        hook_impls = getattr(self._pm.hook, role.hook).get_hookimpls()
        implementers = {impl.plugin_name: impl.plugin for impl in hook_impls}
        # Registration order (built-ins first), not pluggy's last-registered-first call order.
        for name, source in self._sources.items():
            plugin = implementers.get(name)
            if plugin is None:
                continue
            others = [other for other in implementers.values() if other is not plugin]
            try:
                collected = self._call_registration_hook(role.hook, others)
            except Exception as error:
                failure = PluginError(f"plugin {source} failed in {role.hook}: {_one_line(error)}")
                if name in self._third_party and not self.strict:
                    logger.warning("%s (its %s are skipped)", failure, role.plural)
                    continue
                raise failure from error
            for plugin_name, factory in collected:
                registry.register(plugin_name, factory, source=source)

    def _call_registration_hook(
        self, hook_name: str, skipped_plugins: list[object]
    ) -> list[tuple[str, PluginFactory[Any]]]:
        """Run one plugin's registration hook (all others skipped); return what it registered.

        Registrations are collected first and committed by the caller, so a plugin whose hook
        fails half way registers nothing.
        """
        collected: list[tuple[str, PluginFactory[Any]]] = []

        def register(name: str, factory: PluginFactory[Any]) -> None:
            collected.append((name, factory))

        self._pm.subset_hook_caller(hook_name, skipped_plugins)(register=register)
        return collected

    def describe(self) -> dict[str, list[tuple[str, str]]]:
        """``{role: [(name, source), ...]}`` for every role, names sorted (``fleetd plugins``)."""
        return {
            role: [(name, registry.source(name)) for name in registry.names()]
            for role, registry in ((role, self.registry(role)) for role in ROLES)
        }

    def validate_selection(self, config: FleetConfig) -> None:
        """Check that the plugins ``config`` selects are installed.

        Checks ``exploration.strategy``, ``planning.planner``, ``merging.merger`` and
        ``allocation.allocator``. A ``[plugins.<name>]`` table that names no installed plugin
        is logged as a warning (its options would be ignored).

        Raises
        ------
        PluginError
            Naming the config key, e.g. ``planning.planner = 'foo' is not installed;
            installed: astar``.
        """
        for role in _ROLES:
            if role.config_key is None:
                continue
            section, key = role.config_key.split(".")
            chosen = getattr(getattr(config, section), key)
            if role.name == "smoother" and not chosen:
                continue  # an empty planning.smoother turns smoothing off
            registry = self.registry(role.name)
            if chosen not in registry:
                installed = ", ".join(registry.names()) or "none"
                close = difflib.get_close_matches(chosen, registry.names(), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise PluginError(
                    f"{role.config_key} = {chosen!r} is not installed{hint}; installed: {installed}"
                )
        every_name = {name for role in ROLES for name in self.registry(role).names()}
        for table in config.plugins:
            if table not in every_name:
                close = difflib.get_close_matches(table, sorted(every_name), n=1)
                hint = f" (did you mean [plugins.{close[0]}]?)" if close else ""
                logger.warning(
                    "[plugins.%s] configures no installed plugin%s; its options are ignored",
                    table,
                    hint,
                )

    def create_exploration_strategy(self, config: FleetConfig) -> ExplorationStrategy:
        """Build the strategy ``exploration.strategy`` names, with its plugin options."""
        name = config.exploration.strategy
        return self.exploration_strategies.create(name, config.plugin_options(name))

    def create_planner(self, config: FleetConfig) -> Planner:
        """Build the planner ``planning.planner`` names, with its plugin options."""
        name = config.planning.planner
        return self.planners.create(name, config.plugin_options(name))

    def create_merger(self, config: FleetConfig) -> MapMerger:
        """Build the merger ``merging.merger`` names, with its plugin options."""
        name = config.merging.merger
        return self.mergers.create(name, config.plugin_options(name))

    def create_allocator(self, config: FleetConfig) -> Allocator:
        """Build the allocator ``allocation.allocator`` names, with its plugin options."""
        name = config.allocation.allocator
        return self.allocators.create(name, config.plugin_options(name))

    def create_smoother(self, config: FleetConfig) -> PathSmoother | None:
        """Build the smoother ``planning.smoother`` names; None when it is empty (no smoothing)."""
        name = config.planning.smoother
        if not name:
            return None
        return self.smoothers.create(name, config.plugin_options(name))
