"""PluginRegistry: registration, duplicates, unknown names, factories and their options."""

from __future__ import annotations

import pytest

from fleetd.config import FrozenMapping
from fleetd.plugins.registry import PluginError, PluginRegistry


class Recorder:
    def __init__(self, options):
        if "bad" in options:
            raise ValueError("unknown option 'bad'\nsecond line")
        self.options = options


def make_registry() -> PluginRegistry[Recorder]:
    registry: PluginRegistry[Recorder] = PluginRegistry("planner")
    registry.register("ompl", Recorder, source="plugins_builtin.ompl")
    registry.register("astar", Recorder, source="plugins_builtin.astar")
    return registry


def test_names_are_sorted_and_sources_kept():
    registry = make_registry()
    assert registry.names() == ("astar", "ompl")
    assert registry.source("ompl") == "plugins_builtin.ompl"
    assert "astar" in registry
    assert "rrt" not in registry
    assert len(registry) == 2


def test_duplicate_name_fails_naming_both_sources():
    registry = make_registry()
    with pytest.raises(PluginError) as caught:
        registry.register("astar", Recorder, source="entry point 'fast'")
    assert str(caught.value) == (
        "duplicate planner 'astar': registered by plugins_builtin.astar "
        "and again by entry point 'fast'"
    )
    assert registry.names() == ("astar", "ompl")


def test_unknown_name_lists_installed_names():
    registry = make_registry()
    with pytest.raises(PluginError) as caught:
        registry.create("foo")
    assert str(caught.value) == "unknown planner 'foo'; installed: astar, ompl"
    with pytest.raises(PluginError, match=r"^unknown planner 'astr' \(did you mean 'astar'\?\)"):
        registry.source("astr")
    empty: PluginRegistry[Recorder] = PluginRegistry("exploration", "exploration strategy")
    with pytest.raises(PluginError) as caught:
        empty.create("frontier")
    assert str(caught.value) == "unknown exploration strategy 'frontier'; installed: none"


def test_create_passes_options_and_defaults_to_an_empty_mapping():
    registry = make_registry()
    built = registry.create("astar", FrozenMapping({"cost_weight": 2.0}))
    assert dict(built.options) == {"cost_weight": 2.0}
    assert dict(registry.create("astar").options) == {}
    assert registry.create("astar") is not registry.create("astar")


def test_a_factory_rejecting_its_options_becomes_a_plugin_error():
    registry = make_registry()
    with pytest.raises(PluginError) as caught:
        registry.create("astar", {"bad": 1})
    assert str(caught.value) == (
        "planner 'astar' (from plugins_builtin.astar) could not be created with options "
        "{'bad': 1}: ValueError: unknown option 'bad'"
    )
    assert isinstance(caught.value.__cause__, ValueError)


@pytest.mark.parametrize(
    ("name", "factory", "message"),
    [
        ("", Recorder, "mod registered a planner with an invalid name ''"),
        (3, Recorder, "mod registered a planner with an invalid name 3"),
        ("x", "not callable", "mod registered planner 'x' with a factory that is not callable"),
    ],
)
def test_invalid_registrations_are_rejected(name, factory, message):
    with pytest.raises(PluginError, match="^" + message.replace("(", r"\(")):
        PluginRegistry("planner").register(name, factory, source="mod")
