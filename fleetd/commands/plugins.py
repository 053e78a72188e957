"""`fleetd plugins`: every plugin role with its installed plugins and where they come from."""

from __future__ import annotations

import json
import sys
from typing import TYPE_CHECKING

from fleetd.services.reconfigure import selected_plugins

if TYPE_CHECKING:
    from fleetd.config import FleetConfig
    from fleetd.plugins.manager import PluginManager


def run_plugins(config: FleetConfig, plugins: PluginManager, *, as_json: bool) -> int:
    """Print the plugin listing; the configured choice of each role is marked."""
    listing = plugins.describe()
    selected = selected_plugins(config)
    if as_json:
        payload = {
            role: [
                {"name": name, "source": source, "selected": selected.get(role) == name}
                for name, source in entries
            ]
            for role, entries in listing.items()
        }
        sys.stdout.write(json.dumps(payload) + "\n")
        return 0
    lines = []
    for role, entries in listing.items():
        lines.append(f"{role}:")
        if not entries:
            lines.append("  (none installed)")
        for name, source in entries:
            mark = "*" if selected.get(role) == name else " "
            lines.append(f"  {mark} {name:<12} {source}")
    lines.append("(* = selected by the configuration)")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
