"""Where the daemon's control socket lives (light: clients import it without the fleet)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fleetd.config import FleetConfig


def socket_path(config: FleetConfig) -> Path:
    """``run.socket``, else ``$XDG_RUNTIME_DIR/fleetd/fleetd.sock``, else in the state dir."""
    if config.run.socket:
        return Path(config.run.socket).expanduser()
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime:
        return Path(runtime) / "fleetd" / "fleetd.sock"
    return Path(config.run.state_dir).expanduser() / "fleetd.sock"
