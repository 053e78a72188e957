"""The `logodds` merger: known start poses, log-odds summed per cell (odds product)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from fleetd.core.merging.logodds_fusion import fuse_log_odds
from fleetd.core.merging.maps import MergedMap, RobotMap
from fleetd.plugins import hookimpl
from fleetd.plugins.options import checked_options

_OPTIONS = ("l_min", "l_max")


class LogOddsMerger:
    """Fuses robot maps whose frames are known (from their start poses)."""

    name = "logodds"
    uses_start_poses = True
    """The robots' start poses place their maps (known start poses)."""

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        options = checked_options("logodds", options, _OPTIONS)
        self.l_min = float(options.get("l_min", -2.0))
        self.l_max = float(options.get("l_max", 3.5))

    def merge(self, maps: Sequence[RobotMap]) -> MergedMap:
        """Fuse every map with a known frame."""
        return fuse_log_odds(maps, l_min=self.l_min, l_max=self.l_max)


@hookimpl
def fleetd_register_mergers(register):
    """Register the `logodds` merger."""
    register("logodds", LogOddsMerger)
