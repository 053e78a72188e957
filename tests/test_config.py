"""fleetd.toml loading: defaults, every validation error's text, overrides, plugin tables."""

from __future__ import annotations

import dataclasses
import math
import pickle
from pathlib import Path

import pytest

from fleetd.config import (
    ConfigError,
    FleetConfig,
    apply_overrides,
    config_from_mapping,
    load_config,
    parse_overrides,
    settings,
)


@pytest.fixture
def write_config(tmp_path, monkeypatch):
    """Write ``fleetd.toml`` in a temporary working directory and return its relative path."""
    monkeypatch.chdir(tmp_path)

    def write(text: str | bytes) -> Path:
        path = Path("fleetd.toml")
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text, encoding="utf-8")
        return path

    return write


def error_of(write_config, text: str) -> ConfigError:
    with pytest.raises(ConfigError) as caught:
        load_config(write_config(text))
    return caught.value


# -- defaults -------------------------------------------------------------------------------


def test_no_file_gives_the_documented_defaults():
    config = load_config(None)
    assert config == FleetConfig()
    assert config.world.name == "office"
    assert config.world.size_m == 0.0
    assert config.sim.physics_hz == 60.0
    assert config.sim.lidar_beams == 360
    assert config.sim.realtime is False
    assert config.robots.count == 1
    assert config.robots.start_mode == "auto"
    assert config.robots.starts == ()
    assert config.mapping.pose_source == "ground_truth"
    assert (config.mapping.l_occ, config.mapping.l_free) == (0.85, -0.4)
    assert config.costmap.unknown_cost == 30
    assert config.costmap.unknown_traversable is True
    assert config.planning.planner == "astar"
    assert config.controller.obstacle_slow_cost == 120
    assert config.navigation.max_replans == 8
    assert config.exploration.strategy == "frontier"
    assert config.exploration.until_coverage == 1.0
    assert config.merging.merger == "logodds"
    assert config.allocation.allocator == "hungarian"
    assert config.run.max_sim_time_s == 1800.0
    assert config.run.out_dir == "fleetd-out"
    assert config.plugins == {}


def test_empty_file_and_empty_mapping_equal_the_defaults(write_config):
    assert load_config(write_config("# nothing set\n")) == FleetConfig()
    assert config_from_mapping({}) == FleetConfig()


def test_every_setting_has_help_and_a_default_inside_its_bounds():
    infos = settings()
    assert len(infos) > 50
    for info in infos:
        assert info.help, info.key
        if info.choices is not None:
            assert info.default in info.choices, info.key
        if info.min is not None:
            assert info.default >= info.min, info.key
        if info.max is not None:
            assert info.default <= info.max, info.key
    keys = [info.key for info in infos]
    assert "exploration.strategy" in keys
    assert "robots.starts" in keys
    by_key = {info.key: info for info in infos}
    assert by_key["robots.count"].min == 1
    assert by_key["robots.count"].max == 16
    assert by_key["robots.starts"].type_name == "array of arrays of 3 floats"


def test_a_full_file_is_read_with_types(write_config):
    config = load_config(
        write_config(
            """
            [world]
            name = "maze"
            size_m = 16
            seed = 7
            [sim]
            physics_hz = 120
            realtime = true
            [robots]
            count = 2
            start_mode = "given"
            starts = [[0, 0, 0], [1.5, -2.0, 3.14]]
            [mapping]
            pose_source = "plicp"
            [exploration]
            strategy = "frontier"
            until_coverage = 0.95
            [run]
            out_dir = "runs/a"
            """
        )
    )
    assert config.world.name == "maze"
    assert config.world.size_m == 16.0
    assert isinstance(config.world.size_m, float)
    assert isinstance(config.sim.physics_hz, float)
    assert config.sim.realtime is True
    assert config.robots.starts == ((0.0, 0.0, 0.0), (1.5, -2.0, 3.14))
    assert all(isinstance(v, float) for pose in config.robots.starts for v in pose)
    assert config.mapping.pose_source == "plicp"
    assert config.exploration.until_coverage == 0.95
    assert config.run.out_dir == "runs/a"
    assert config.sim.lidar_hz == 5.0  # untouched keys keep their defaults


def test_config_is_immutable_hashable_picklable_and_replace_friendly(write_config):
    config = load_config(write_config("[plugins.astar]\ncost_weight = 2.0\n"))
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.robots.count = 3  # type: ignore[misc]
    changed = dataclasses.replace(config, robots=dataclasses.replace(config.robots, count=3))
    assert changed.robots.count == 3
    assert config.robots.count == 1
    assert hash(config) == hash(pickle.loads(pickle.dumps(config)))
    assert pickle.loads(pickle.dumps(config)) == config


# -- unknown keys -------------------------------------------------------------------------


def test_unknown_key_names_file_dotted_key_and_a_close_match(write_config):
    error = error_of(write_config, '[exploration]\nstratgy = "frontier"\n')
    assert str(error) == "fleetd.toml: unknown key 'exploration.stratgy' (did you mean 'strategy'?)"
    assert error.path == "fleetd.toml"
    assert error.key == "exploration.stratgy"


def test_unknown_section_gets_a_did_you_mean(write_config):
    error = error_of(write_config, '[explorashun]\nstrategy = "frontier"\n')
    assert str(error) == "fleetd.toml: unknown section 'explorashun' (did you mean 'exploration'?)"


def test_unknown_key_without_close_match_lists_the_valid_keys(write_config):
    error = error_of(write_config, "[merging]\nzzz = 1\n")
    assert str(error) == "fleetd.toml: unknown key 'merging.zzz'; valid keys in [merging]: merger"


def test_key_in_the_wrong_section_points_to_the_right_one(write_config):
    assert str(error_of(write_config, "[sim]\ncount = 2\n")) == (
        "fleetd.toml: unknown key 'sim.count' (did you mean 'robots.count'?)"
    )
    assert str(error_of(write_config, "count = 2\n")) == (
        "fleetd.toml: unknown key 'count' (did you mean 'robots.count'?)"
    )


def test_a_section_written_as_a_value_is_an_error(write_config):
    assert str(error_of(write_config, "sim = 3\n")) == (
        "fleetd.toml: sim: expected a [sim] table, got integer 3"
    )


# -- types --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[sim]\nphysics_hz = "abc"', 'sim.physics_hz: expected float, got string "abc"'),
        ("[robots]\ncount = true", "robots.count: expected integer, got boolean true"),
        ("[robots]\ncount = 2.0", "robots.count: expected integer, got float 2.0"),
        ("[sim]\nrealtime = 1", "sim.realtime: expected boolean, got integer 1"),
        ("[sim]\nphysics_hz = false", "sim.physics_hz: expected float, got boolean false"),
        ("[world]\nname = 3", "world.name: expected string, got integer 3"),
        ("[sim]\nphysics_hz = nan", "sim.physics_hz: expected a finite float, got float nan"),
        ("[sim]\nphysics_hz = inf", "sim.physics_hz: expected a finite float, got float inf"),
        (
            "[world]\nseed = 1979-05-27",
            "world.seed: expected integer, got date 1979-05-27",
        ),
        (
            "[robots]\nstarts = 3",
            "robots.starts: expected array of arrays of 3 floats, got integer 3",
        ),
        (
            "[robots]\nstarts = [[0, 0, 0], [1, 2]]",
            "robots.starts[1]: expected array of 3 floats, got array [1, 2]",
        ),
        (
            '[robots]\nstarts = [[0, 0, "north"]]',
            'robots.starts[0][2]: expected float, got string "north"',
        ),
    ],
)
def test_wrong_types_are_named_with_expected_and_actual(write_config, text, message):
    error = error_of(write_config, text + "\n")
    assert str(error) == f"fleetd.toml: {message}"
    assert error.key == message.split(":")[0]


def test_ints_are_accepted_for_floats_but_bools_are_not_ints(write_config):
    config = load_config(write_config("[sim]\nlidar_range_max = 4\n"))
    assert config.sim.lidar_range_max == 4.0
    assert type(config.sim.lidar_range_max) is float


# -- ranges and choices -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[robots]\ncount = 17", "robots.count = 17 is out of range: must be between 1 and 16"),
        ("[robots]\ncount = 0", "robots.count = 0 is out of range: must be between 1 and 16"),
        (
            "[costmap]\nunknown_cost = 253",
            "costmap.unknown_cost = 253 is out of range: must be between 0 and 252",
        ),
        (
            "[exploration]\nuntil_coverage = 1.5",
            "exploration.until_coverage = 1.5 is out of range: must be between 0.0 and 1.0",
        ),
        ("[world]\nseed = -1", "world.seed = -1 is out of range: must be >= 0"),
        (
            '[robots]\nstart_mode = "spred"',
            'robots.start_mode = "spred" is not one of "auto", "spread", "close", "given" '
            '(did you mean "spread"?)',
        ),
        (
            '[mapping]\npose_source = "gps"',
            'mapping.pose_source = "gps" is not one of "ground_truth", "odometry", "plicp"',
        ),
    ],
)
def test_out_of_range_and_not_in_choices(write_config, text, message):
    assert str(error_of(write_config, text + "\n")) == f"fleetd.toml: {message}"


def test_bounds_are_inclusive(write_config):
    config = load_config(write_config("[robots]\ncount = 16\n[costmap]\nunknown_cost = 252\n"))
    assert (config.robots.count, config.costmap.unknown_cost) == (16, 252)


# -- cross-field rules --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "key", "message"),
    [
        (
            "[mapping]\nl_min = 0.5",
            "mapping.l_min",
            "mapping.l_min = 0.5 and mapping.l_max = 3.5 must satisfy l_min < 0 < l_max",
        ),
        (
            "[mapping]\nl_max = -1.0",
            "mapping.l_min",
            "mapping.l_min = -2.0 and mapping.l_max = -1.0 must satisfy l_min < 0 < l_max",
        ),
        (
            "[mapping]\nl_occ = -0.1",
            "mapping.l_free",
            "mapping.l_free = -0.4 and mapping.l_occ = -0.1 must satisfy l_free < 0 < l_occ",
        ),
        (
            "[mapping]\nl_free = 0.0",
            "mapping.l_free",
            "mapping.l_free = 0.0 and mapping.l_occ = 0.85 must satisfy l_free < 0 < l_occ",
        ),
        (
            "[sim]\nlidar_range_min = 3.5",
            "sim.lidar_range_min",
            "sim.lidar_range_min = 3.5 must be less than sim.lidar_range_max = 3.5",
        ),
        (
            "[sim]\ncontrol_hz = 100.0",
            "sim.control_hz",
            "sim.control_hz = 100.0 must not exceed sim.physics_hz = 60.0",
        ),
        (
            "[sim]\nphysics_hz = 4.0",
            "sim.control_hz",
            "sim.control_hz = 10.0 must not exceed sim.physics_hz = 4.0",
        ),
        (
            "[sim]\nphysics_hz = 12.0\nlidar_hz = 20.0",
            "sim.lidar_hz",
            "sim.lidar_hz = 20.0 must not exceed sim.physics_hz = 12.0",
        ),
        (
            "[controller]\nlookahead_m = 1.0",
            "controller.lookahead_m",
            "controller.lookahead_m = 1.0 must lie between controller.min_lookahead_m = 0.25 "
            "and controller.max_lookahead_m = 0.9",
        ),
        (
            "[controller]\nmin_lookahead_m = 0.5",
            "controller.lookahead_m",
            "controller.lookahead_m = 0.45 must lie between controller.min_lookahead_m = 0.5 "
            "and controller.max_lookahead_m = 0.9",
        ),
        (
            "[costmap]\ninscribed_radius_m = 0.6",
            "costmap.inscribed_radius_m",
            "costmap.inscribed_radius_m = 0.6 must not exceed costmap.inflation_radius_m = 0.55",
        ),
        (
            '[robots]\ncount = 3\nstart_mode = "given"\nstarts = [[0, 0, 0], [1, 1, 0]]',
            "robots.starts",
            'robots.start_mode = "given" needs a start pose per robot: robots.starts has 2, '
            "but robots.count = 3",
        ),
    ],
)
def test_cross_field_rules_name_both_keys(write_config, text, key, message):
    error = error_of(write_config, text + "\n")
    assert str(error) == f"fleetd.toml: {message}"
    assert error.key == key


def test_cross_field_boundaries_that_hold(write_config):
    config = load_config(
        write_config(
            "[controller]\nlookahead_m = 0.25\n"
            "[costmap]\ninscribed_radius_m = 0.55\n"
            "[sim]\ncontrol_hz = 60.0\nlidar_hz = 60.0\n"
            '[robots]\ncount = 2\nstart_mode = "given"\n'
            "starts = [[0, 0, 0], [1, 1, 0], [2, 2, 0]]\n"
        )
    )
    assert config.controller.lookahead_m == 0.25
    assert len(config.robots.starts) == 3


def test_starts_are_not_required_unless_start_mode_is_given(write_config):
    config = load_config(write_config("[robots]\ncount = 4\n"))
    assert config.robots.starts == ()


# -- files and syntax ---------------------------------------------------------------------


def test_toml_syntax_error_reports_file_line_and_column(write_config):
    error = error_of(write_config, "[sim]\nphysics_hz = 60.0\nlidar_hz = \n")
    assert str(error) == "fleetd.toml:3:12: invalid TOML: Invalid value"
    assert (error.path, error.line, error.column, error.key) == ("fleetd.toml", 3, 12, None)


def test_toml_error_at_end_of_file_gets_the_end_position(write_config):
    error = error_of(write_config, '[world]\nname = "office"\nname = "maze"')
    assert str(error) == (
        "fleetd.toml:3:14: invalid TOML: Cannot overwrite a value (at end of file)"
    )


def test_unclosed_table_header(write_config):
    error = error_of(write_config, "[sim\n")
    assert str(error) == (
        "fleetd.toml:1:5: invalid TOML: Expected ']' at the end of a table declaration"
    )


def test_missing_file_and_bad_encoding(write_config, tmp_path):
    with pytest.raises(ConfigError) as caught:
        load_config(Path("nope.toml"))
    assert str(caught.value) == "nope.toml: cannot read config file: No such file or directory"
    with pytest.raises(ConfigError, match=r"^other.toml: cannot read config file"):
        load_config("other.toml")
    error = error_of(write_config, b'[world]\nname = "caf\xe9"\n')
    assert str(error) == "fleetd.toml:2:12: config file is not valid UTF-8"


def test_config_error_is_a_one_line_value_error_and_pickles():
    error = ConfigError("a.toml", "robots.count: expected integer,\n got x", key="robots.count")
    assert isinstance(error, ValueError)
    assert "\n" not in str(error)
    copy = pickle.loads(pickle.dumps(ConfigError("a.toml", "bad", key="k", line=2, column=3)))
    assert (str(copy), copy.key, copy.line, copy.column) == ("a.toml:2:3: bad", "k", 2, 3)


# -- overrides ----------------------------------------------------------------------------


def test_overrides_replace_values_and_leave_the_original_alone(write_config):
    base = load_config(write_config("[robots]\ncount = 2\n"))
    changed = apply_overrides(
        base, {"robots.count": 4, "sim.physics_hz": 100, "world.name": "cave"}
    )
    assert (changed.robots.count, changed.sim.physics_hz, changed.world.name) == (4, 100.0, "cave")
    assert base.robots.count == 2
    assert changed.sim.lidar_hz == base.sim.lidar_hz
    assert base.with_overrides(**{"robots.count": 5}).robots.count == 5
    assert base.with_overrides() is base


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"robots.count": "4"}, 'robots.count: expected integer, got string "4"'),
        ({"robots.count": 99}, "robots.count = 99 is out of range: must be between 1 and 16"),
        ({"robots.cout": 2}, "unknown key 'robots.cout' (did you mean 'count'?)"),
        ({"robot.count": 2}, "unknown section 'robot' (did you mean 'robots'?)"),
        (
            {"robots.count.x": 2},
            "cannot set 'robots.count.x': 'robots.count' is a value, not a table",
        ),
        (
            {"robots..count": 2},
            "invalid key 'robots..count': expected a dotted name like 'robots.count'",
        ),
        (
            {"sim.control_hz": 500.0},
            "sim.control_hz = 500.0 must not exceed sim.physics_hz = 60.0",
        ),
    ],
)
def test_overrides_are_validated_like_a_file(overrides, message):
    with pytest.raises(ConfigError) as caught:
        apply_overrides(FleetConfig(), overrides)
    assert str(caught.value) == f"<overrides>: {message}"


def test_override_source_label_is_configurable():
    with pytest.raises(ConfigError, match=r"^--set: robots.count = 0 is out of range"):
        apply_overrides(FleetConfig(), {"robots.count": 0}, source="--set")


def test_overrides_reach_plugin_tables_and_merge_into_them(write_config):
    base = load_config(write_config("[plugins.astar]\ncost_weight = 2.0\nmax_expansions = 10\n"))
    changed = apply_overrides(
        base, {"plugins.astar.cost_weight": 5.0, "plugins.ompl": {"planner": "rrtstar"}}
    )
    assert dict(changed.plugin_options("astar")) == {"cost_weight": 5.0, "max_expansions": 10}
    assert dict(changed.plugin_options("ompl")) == {"planner": "rrtstar"}
    merged = apply_overrides(changed, {"plugins.astar": {"max_expansions": 20}})
    assert dict(merged.plugin_options("astar")) == {"cost_weight": 5.0, "max_expansions": 20}


def test_parse_overrides_reads_toml_values_and_bare_strings():
    parsed = parse_overrides(
        [
            "robots.count=4",
            "sim.physics_hz = 120.5",
            "sim.realtime=true",
            "world.name=maze",
            "run.out_dir=2024",
            'exploration.strategy="frontier"',
            "robots.starts=[[0, 0, 0], [1, 1, 1.57]]",
            "plugins.astar.cost_weight=2",
        ]
    )
    assert parsed == {
        "robots.count": 4,
        "sim.physics_hz": 120.5,
        "sim.realtime": True,
        "world.name": "maze",
        "run.out_dir": "2024",
        "exploration.strategy": "frontier",
        "robots.starts": [[0, 0, 0], [1, 1, 1.57]],
        "plugins.astar.cost_weight": 2,
    }
    config = apply_overrides(
        FleetConfig(), parse_overrides(["robots.count=2", "robots.starts=[[0,0,0]]"])
    )
    assert config.robots.starts == ((0.0, 0.0, 0.0),)
    with pytest.raises(
        ConfigError, match=r"^<overrides>: sim.physics_hz: expected float, got string"
    ):
        apply_overrides(FleetConfig(), parse_overrides(["sim.physics_hz=fast"]))
    with pytest.raises(ConfigError, match=r"override 'robots.count' is not KEY=VALUE"):
        parse_overrides(["robots.count"])


# -- plugin option tables -----------------------------------------------------------------


def test_plugin_option_tables_are_read_only_mappings(write_config):
    config = load_config(
        write_config(
            "[plugins.astar]\ncost_weight = 2.0\n"
            '[plugins.ompl]\nplanners = ["rrtstar", "prm"]\nlimits = { time_s = 0.5 }\n'
        )
    )
    astar = config.plugin_options("astar")
    assert dict(astar) == {"cost_weight": 2.0}
    with pytest.raises(TypeError):
        astar["cost_weight"] = 3.0  # type: ignore[index]
    ompl = config.plugin_options("ompl")
    assert ompl["planners"] == ("rrtstar", "prm")
    assert dict(ompl["limits"]) == {"time_s": 0.5}
    with pytest.raises(TypeError):
        ompl["limits"]["time_s"] = 1.0  # type: ignore[index]
    assert dict(config.plugin_options("absent")) == {}
    assert sorted(config.plugins) == ["astar", "ompl"]


def test_plugin_entry_that_is_not_a_table_is_an_error(write_config):
    assert str(error_of(write_config, "[plugins]\nastar = 3\n")) == (
        "fleetd.toml: plugins.astar: expected table, got integer 3"
    )


def test_finite_values_only_where_floats_are_declared(write_config):
    # Free-form plugin options are not typed: whatever TOML holds is kept as is.
    config = load_config(write_config("[plugins.x]\nlimit = inf\n"))
    assert math.isinf(config.plugin_options("x")["limit"])
