"""The pluggy markers every fleetd hook spec and implementation uses."""

from __future__ import annotations

import pluggy

PROJECT_NAME = "fleetd"
hookspec = pluggy.HookspecMarker(PROJECT_NAME)
hookimpl = pluggy.HookimplMarker(PROJECT_NAME)
