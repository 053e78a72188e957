"""A plugin module for the plugin-manager tests: one object of every role, options recorded."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from fleetd.plugins import hookimpl


class SampleObject:
    """Stands for any plugin object: keeps its name and the options its factory was given."""

    def __init__(self, name: str, options: Mapping[str, Any]) -> None:
        unknown = sorted(set(options) - {"speed", "depth"})
        if unknown:
            raise ValueError(f"unknown option {unknown[0]!r}; valid options: depth, speed")
        self.name = name
        self.options = dict(options)


def _factory(name: str):
    def build(options: Mapping[str, Any]) -> SampleObject:
        return SampleObject(name, options)

    return build


@hookimpl
def fleetd_register_exploration_strategies(register):
    register("sample-explorer", _factory("sample-explorer"))


@hookimpl
def fleetd_register_planners(register):
    register("sample-planner", _factory("sample-planner"))
    register("sample-planner-2", _factory("sample-planner-2"))


@hookimpl
def fleetd_register_mergers(register):
    register("sample-merger", _factory("sample-merger"))


@hookimpl
def fleetd_register_allocators(register):
    register("sample-allocator", _factory("sample-allocator"))


@hookimpl
def fleetd_register_smoothers(register):
    register("sample-smoother", _factory("sample-smoother"))
