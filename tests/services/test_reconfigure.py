"""Config reload planning: plugin choices and options apply live, other keys need a restart."""

from __future__ import annotations

from fleetd.config import load_config
from fleetd.services.reconfigure import plan_reload, selected_plugins


def test_plugin_choices_and_their_options_are_live_and_the_rest_needs_a_restart():
    old = load_config(None)
    new = old.with_overrides(
        {
            "allocation.allocator": "greedy",
            "plugins.astar": {"cost_weight": 2.0},
            "sim.lidar_hz": 10.0,
        },
        source="test",
    )
    plan = plan_reload(old, new)
    assert plan.changed == ["allocation.allocator", "plugins.astar.cost_weight", "sim.lidar_hz"]
    assert plan.roles == ["planner", "allocator"]  # astar is the selected planner
    assert plan.restart_required == ["sim.lidar_hz"]
    assert selected_plugins(new)["allocator"] == "greedy"


def test_an_unchanged_config_changes_nothing_and_options_of_unselected_plugins_swap_none():
    old = load_config(None)
    assert plan_reload(old, old).changed == []
    other = old.with_overrides({"plugins.greedy": {"anything": 1}}, source="test")
    plan = plan_reload(old, other)
    assert plan.changed == ["plugins.greedy.anything"] and plan.roles == []
    assert plan.restart_required == []
