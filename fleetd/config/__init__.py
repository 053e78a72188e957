"""fleetd.toml -> validated frozen dataclasses; ConfigError names the file, key and line."""

from __future__ import annotations

from fleetd.config.errors import ConfigError
from fleetd.config.fields import SettingInfo
from fleetd.config.frozen import FrozenMapping
from fleetd.config.loader import (
    OVERRIDES_SOURCE,
    apply_overrides,
    config_from_mapping,
    load_config,
    parse_overrides,
    settings,
)
from fleetd.config.schema import (
    AllocationConfig,
    ControllerConfig,
    CostmapConfig,
    ExplorationConfig,
    FleetConfig,
    MappingConfig,
    MergingConfig,
    NavigationConfig,
    PlanningConfig,
    RobotsConfig,
    RunConfig,
    SimConfig,
    WorldConfig,
)

__all__ = [
    "OVERRIDES_SOURCE",
    "AllocationConfig",
    "ConfigError",
    "ControllerConfig",
    "CostmapConfig",
    "ExplorationConfig",
    "FleetConfig",
    "FrozenMapping",
    "MappingConfig",
    "MergingConfig",
    "NavigationConfig",
    "PlanningConfig",
    "RobotsConfig",
    "RunConfig",
    "SettingInfo",
    "SimConfig",
    "WorldConfig",
    "apply_overrides",
    "config_from_mapping",
    "load_config",
    "parse_overrides",
    "settings",
]
