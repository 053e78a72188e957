"""Config reload: what changed between two configs and the plugins to rebuild for it.

Plugin choices (strategy, planner, smoother, merger, allocator) and their ``[plugins.<name>]``
options take effect in a running daemon. Every other key needs a restart: a reload reports
those keys and leaves them as they were.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from fleetd.config.fields import to_mapping

if TYPE_CHECKING:
    from fleetd.config import FleetConfig

PLUGIN_KEYS = {
    "exploration": "exploration.strategy",
    "planner": "planning.planner",
    "smoother": "planning.smoother",
    "merger": "merging.merger",
    "allocator": "allocation.allocator",
}
"""Plugin role (as ``fleetd plugins`` names them) -> the config key that selects it."""


def selected_plugins(config: FleetConfig) -> dict[str, str]:
    """Role -> the plugin ``config`` selects (``""``: no smoother)."""
    return {role: _value(config, key) for role, key in PLUGIN_KEYS.items()}


@dataclass(frozen=True, slots=True)
class ReloadPlan:
    """What a reload changes.

    Attributes
    ----------
    changed : list of str
        Every dotted key whose value differs, sorted.
    roles : list of str
        Plugin roles to rebuild: their choice or their plugin's options changed.
    restart_required : list of str
        Changed keys a running daemon does not apply.
    """

    changed: list[str]
    roles: list[str]
    restart_required: list[str] = field(default_factory=list)


def plan_reload(old: FleetConfig, new: FleetConfig) -> ReloadPlan:
    """Compare two validated configs."""
    before, after = _flatten(to_mapping(old)), _flatten(to_mapping(new))
    keys = before.keys() | after.keys()
    changed = sorted(key for key in keys if before.get(key) != after.get(key))
    chosen = selected_plugins(new)
    roles = [
        role
        for role, key in PLUGIN_KEYS.items()
        if key in changed or any(_configures(k, chosen[role]) for k in changed)
    ]
    live = set(PLUGIN_KEYS.values())
    restart = [key for key in changed if key not in live and not key.startswith("plugins.")]
    return ReloadPlan(changed, roles, restart)


def _configures(key: str, plugin: str) -> bool:
    """True when the dotted ``key`` lies in the ``[plugins.<plugin>]`` table."""
    table = f"plugins.{plugin}"
    return bool(plugin) and (key == table or key.startswith(f"{table}."))


def _value(config: FleetConfig, dotted: str) -> Any:
    section, key = dotted.split(".")
    return getattr(getattr(config, section), key)


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict):  # an empty table sets nothing
            flat.update(_flatten(value, f"{dotted}."))
        else:
            flat[dotted] = value
    return flat
