"""PluginManager: built-in, extra and entry-point plugins, every failure named, selection checks."""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import logging
import sys
import textwrap
import typing
from pathlib import Path

import pytest

import fleetd
from fleetd.config import FleetConfig, apply_overrides
from fleetd.plugins import hookspecs
from fleetd.plugins.manager import DEFAULT_PLUGINS, ROLES, PluginError, PluginManager

HERE = Path(__file__).resolve().parent
SAMPLE = "fleetd_sample_plugin"
SAMPLE_DESCRIPTION = {
    "exploration": [("sample-explorer", SAMPLE)],
    "planner": [("sample-planner", SAMPLE), ("sample-planner-2", SAMPLE)],
    "merger": [("sample-merger", SAMPLE)],
    "allocator": [("sample-allocator", SAMPLE)],
    "smoother": [("sample-smoother", SAMPLE)],
}
SAMPLE_SELECTION = {
    "exploration.strategy": "sample-explorer",
    "planning.planner": "sample-planner",
    "merging.merger": "sample-merger",
    "allocation.allocator": "sample-allocator",
    "planning.smoother": "sample-smoother",
}


@pytest.fixture(autouse=True)
def _sample_plugin_importable(monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))


@pytest.fixture
def write_module(tmp_path, monkeypatch):
    """Write an importable module into a temporary directory on sys.path."""
    monkeypatch.syspath_prepend(str(tmp_path))
    written: list[str] = []

    def write(name: str, source: str) -> str:
        (tmp_path / f"{name}.py").write_text(textwrap.dedent(source), encoding="utf-8")
        written.append(name)
        importlib.invalidate_caches()
        return name

    yield write
    for name in written:
        sys.modules.pop(name, None)


@pytest.fixture
def make_distribution(tmp_path, monkeypatch):
    """Install a real (temporary) distribution: a ``*.dist-info`` with ``entry_points.txt``."""
    site = tmp_path / "site"
    site.mkdir()
    monkeypatch.syspath_prepend(str(site))
    written: list[str] = []

    def make(dist_name: str, entry_points: dict[str, str], modules: dict[str, str]) -> None:
        info = site / f"{dist_name.replace('-', '_')}-0.1.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(
            f"Metadata-Version: 2.1\nName: {dist_name}\nVersion: 0.1\n", encoding="utf-8"
        )
        lines = "".join(f"{name} = {target}\n" for name, target in entry_points.items())
        (info / "entry_points.txt").write_text(f"[fleetd]\n{lines}", encoding="utf-8")
        for module, source in modules.items():
            (site / f"{module}.py").write_text(textwrap.dedent(source), encoding="utf-8")
            written.append(module)
        importlib.invalidate_caches()

    yield make
    for name in written:
        sys.modules.pop(name, None)


def bare_manager(**kwargs) -> PluginManager:
    """A manager without built-ins or environment entry points, unless asked for."""
    kwargs.setdefault("default_plugins", ())
    kwargs.setdefault("entry_points", False)
    return PluginManager(**kwargs)


PLANNER_MODULE = """
    from fleetd.plugins import hookimpl

    @hookimpl
    def fleetd_register_planners(register):
        register({name!r}, dict)
"""


# -- loading by module name ----------------------------------------------------------------


def test_extra_module_registers_one_object_per_role():
    manager = bare_manager()
    manager.load(extra_modules=[SAMPLE])
    assert manager.describe() == SAMPLE_DESCRIPTION
    assert list(manager.describe()) == list(ROLES)
    assert manager.planners.source("sample-planner") == SAMPLE


def test_extra_module_may_be_a_module_object():
    manager = bare_manager()
    manager.load(extra_modules=[importlib.import_module(SAMPLE)])
    assert manager.smoothers.names() == ("sample-smoother",)


def test_before_load_every_role_is_empty_and_load_runs_once():
    manager = bare_manager()
    assert manager.describe() == {role: [] for role in ROLES}
    manager.load()
    with pytest.raises(PluginError, match="already loaded"):
        manager.load()


def test_factories_receive_the_plugin_options_of_the_config():
    manager = bare_manager()
    manager.load(extra_modules=[SAMPLE])
    config = apply_overrides(
        FleetConfig(), {**SAMPLE_SELECTION, "plugins.sample-planner": {"speed": 3}}
    )
    manager.validate_selection(config)
    planner = manager.create_planner(config)
    assert (planner.name, planner.options) == ("sample-planner", {"speed": 3})
    assert manager.create_exploration_strategy(config).options == {}
    assert manager.create_merger(config).name == "sample-merger"
    assert manager.create_allocator(config).name == "sample-allocator"
    assert manager.create_smoother(config).name == "sample-smoother"
    assert manager.create_smoother(config.with_overrides({"planning.smoother": ""})) is None
    with pytest.raises(PluginError) as caught:
        manager.create_planner(config.with_overrides({"plugins.sample-planner.colour": "red"}))
    assert str(caught.value) == (
        f"planner 'sample-planner' (from {SAMPLE}) could not be created with options "
        "{'speed': 3, 'colour': 'red'}: ValueError: unknown option 'colour'; valid options: "
        "depth, speed"
    )


def test_duplicate_names_across_plugins_fail_naming_both(write_module):
    duplicate = write_module("fleetd_test_duplicate", PLANNER_MODULE.format(name="sample-planner"))
    with pytest.raises(PluginError) as caught:
        bare_manager().load(extra_modules=[SAMPLE, duplicate])
    assert str(caught.value) == (
        f"duplicate planner 'sample-planner': registered by {SAMPLE} and again by {duplicate}"
    )


def test_registration_follows_load_order_so_the_first_loaded_is_named_first(write_module):
    first = write_module("fleetd_test_first", PLANNER_MODULE.format(name="same"))
    second = write_module("fleetd_test_second", PLANNER_MODULE.format(name="same"))
    with pytest.raises(PluginError, match=f"registered by {first} and again by {second}$"):
        bare_manager().load(extra_modules=[first, second])


def test_unknown_names_list_the_installed_ones():
    manager = bare_manager()
    manager.load(extra_modules=[SAMPLE])
    with pytest.raises(PluginError) as caught:
        manager.planners.create("foo")
    assert str(caught.value) == "unknown planner 'foo'; installed: sample-planner, sample-planner-2"
    with pytest.raises(PluginError, match=r"^unknown plugin role 'planners'; roles: exploration"):
        manager.registry("planners")


def test_validate_selection_names_the_config_key():
    manager = bare_manager()
    manager.load(extra_modules=[SAMPLE])
    with pytest.raises(PluginError) as caught:
        manager.validate_selection(FleetConfig())
    assert str(caught.value) == (
        "exploration.strategy = 'frontier' is not installed; installed: sample-explorer"
    )
    config = apply_overrides(FleetConfig(), {**SAMPLE_SELECTION, "planning.planner": "foo"})
    with pytest.raises(PluginError) as caught:
        manager.validate_selection(config)
    assert str(caught.value) == (
        "planning.planner = 'foo' is not installed; installed: sample-planner, sample-planner-2"
    )
    config = apply_overrides(config, {"planning.planner": "sample-planer"})
    with pytest.raises(PluginError, match=r"\(did you mean 'sample-planner'\?\)"):
        manager.validate_selection(config)


def test_validate_selection_warns_about_option_tables_of_no_plugin(caplog):
    manager = bare_manager()
    manager.load(extra_modules=[SAMPLE])
    config = apply_overrides(
        FleetConfig(), {**SAMPLE_SELECTION, "plugins.sample-planer": {"speed": 1}}
    )
    with caplog.at_level(logging.WARNING, logger="fleetd.plugins.manager"):
        manager.validate_selection(config)
    assert caplog.messages == [
        "[plugins.sample-planer] configures no installed plugin "
        "(did you mean [plugins.sample-planner]?); its options are ignored"
    ]


# -- built-in module list ------------------------------------------------------------------


def test_missing_default_modules_are_skipped_with_a_debug_message(caplog):
    manager = bare_manager(
        default_plugins=("fleetd_no_such_plugin", "plugins_builtin.no_such_plugin", SAMPLE)
    )
    with caplog.at_level(logging.DEBUG, logger="fleetd.plugins.manager"):
        manager.load()
    assert manager.describe() == SAMPLE_DESCRIPTION
    assert "built-in plugin fleetd_no_such_plugin is not installed; skipped" in caplog.messages
    assert (
        "built-in plugin plugins_builtin.no_such_plugin is not installed; skipped"
        in caplog.messages
    )


def test_a_default_module_missing_a_dependency_is_an_error_not_a_skip(write_module):
    name = write_module("fleetd_test_needs_dep", "import fleetd_test_absent_dependency\n")
    with pytest.raises(PluginError) as caught:
        bare_manager(default_plugins=(name,)).load()
    assert str(caught.value) == (
        f"built-in plugin {name} failed to import: ModuleNotFoundError: "
        "No module named 'fleetd_test_absent_dependency'"
    )


def test_a_default_module_failing_on_import_is_an_error(write_module):
    name = write_module("fleetd_test_raises", "raise RuntimeError('no GPU here')\n")
    with pytest.raises(PluginError) as caught:
        bare_manager(default_plugins=(name,)).load()
    assert str(caught.value) == (
        f"built-in plugin {name} failed to import: RuntimeError: no GPU here"
    )
    assert isinstance(caught.value.__cause__, RuntimeError)


def test_a_missing_extra_module_is_an_error():
    with pytest.raises(PluginError) as caught:
        bare_manager().load(extra_modules=["fleetd_test_not_there"])
    assert str(caught.value) == (
        "plugin module fleetd_test_not_there failed to import: ModuleNotFoundError: "
        "No module named 'fleetd_test_not_there'"
    )


def test_a_misspelt_hook_is_reported_with_a_suggestion(write_module):
    name = write_module(
        "fleetd_test_typo",
        """
        from fleetd.plugins import hookimpl

        @hookimpl
        def fleetd_register_planner(register):
            register("typo", dict)
        """,
    )
    with pytest.raises(PluginError) as caught:
        bare_manager().load(extra_modules=[name])
    assert str(caught.value).startswith(
        f"plugin {name}: unknown hook 'fleetd_register_planner' "
        "(did you mean 'fleetd_register_planners'?); hooks: fleetd_register_exploration_strategies"
    )


def test_a_hook_with_a_wrong_argument_name_is_reported(write_module):
    name = write_module(
        "fleetd_test_bad_args",
        """
        from fleetd.plugins import hookimpl

        @hookimpl
        def fleetd_register_planners(registrar):
            registrar("x", dict)
        """,
    )
    with pytest.raises(PluginError) as caught:
        bare_manager().load(extra_modules=[name])
    message = str(caught.value)
    assert message.startswith(f"plugin {name} has an invalid hook: PluginValidationError:")
    assert "fleetd_register_planners" in message
    assert "\n" not in message


def test_a_hook_that_raises_is_named_and_registers_nothing(write_module):
    name = write_module(
        "fleetd_test_hook_fails",
        """
        from fleetd.plugins import hookimpl

        @hookimpl
        def fleetd_register_planners(register):
            register("half", dict)
            raise KeyError("cost_weight")
        """,
    )
    with pytest.raises(PluginError) as caught:
        bare_manager().load(extra_modules=[name])
    assert str(caught.value) == (
        f"plugin {name} failed in fleetd_register_planners: KeyError: 'cost_weight'"
    )


def test_bad_register_arguments_name_the_plugin(write_module):
    name = write_module("fleetd_test_bad_register", PLANNER_MODULE.format(name=""))
    with pytest.raises(PluginError) as caught:
        bare_manager().load(extra_modules=[name])
    assert str(caught.value) == f"{name} registered a planner with an invalid name ''"


def test_the_real_default_plugins_load():
    """Every built-in module that exists today loads and registers under its module name."""
    manager = PluginManager()
    manager.load()
    sources = {source for entries in manager.describe().values() for _, source in entries}
    present = [name for name in DEFAULT_PLUGINS if importlib.util.find_spec(name) is not None]
    assert set(present) <= sources
    if len(present) == len(DEFAULT_PLUGINS):
        manager.validate_selection(FleetConfig())


# -- entry points --------------------------------------------------------------------------

FAKE_PLUGIN = """
    from fleetd.plugins import hookimpl

    class FakePlanner:
        name = "fake-planner"

        def __init__(self, options):
            self.options = dict(options)

    @hookimpl
    def fleetd_register_planners(register):
        register("fake-planner", FakePlanner)
"""


def test_an_entry_point_distribution_is_discovered(make_distribution):
    make_distribution(
        "fleetd-fake", {"fakeplan": "fleetd_fake_plugin"}, {"fleetd_fake_plugin": FAKE_PLUGIN}
    )
    manager = bare_manager(entry_points=True)
    manager.load(extra_modules=[SAMPLE])
    assert manager.planners.names() == ("fake-planner", "sample-planner", "sample-planner-2")
    assert manager.planners.source("fake-planner") == (
        "entry point 'fakeplan' (fleetd_fake_plugin) from fleetd-fake 0.1"
    )
    built = manager.planners.create("fake-planner", {"turbo": True})
    assert type(built).__module__ == "fleetd_fake_plugin"
    assert built.options == {"turbo": True}


def test_entry_points_are_not_read_when_disabled(make_distribution):
    make_distribution(
        "fleetd-fake", {"fakeplan": "fleetd_fake_plugin"}, {"fleetd_fake_plugin": FAKE_PLUGIN}
    )
    manager = bare_manager(entry_points=False)
    manager.load()
    assert manager.planners.names() == ()


def test_a_broken_entry_point_is_reported_naming_it(make_distribution):
    make_distribution(
        "fleetd-broken",
        {"broken": "fleetd_broken_plugin", "fakeplan": "fleetd_fake_plugin"},
        {
            "fleetd_broken_plugin": "raise ImportError('needs libfoo')\n",
            "fleetd_fake_plugin": FAKE_PLUGIN,
        },
    )
    with pytest.raises(PluginError) as caught:
        bare_manager(entry_points=True).load()
    assert str(caught.value) == (
        "third-party plugin entry point 'broken' (fleetd_broken_plugin) from fleetd-broken 0.1 "
        "failed to load: ImportError: needs libfoo"
    )


def test_a_broken_entry_point_is_skipped_and_logged_when_not_strict(make_distribution, caplog):
    make_distribution(
        "fleetd-broken",
        {"broken": "fleetd_broken_plugin:missing_attribute", "fakeplan": "fleetd_fake_plugin"},
        {"fleetd_broken_plugin": "", "fleetd_fake_plugin": FAKE_PLUGIN},
    )
    manager = bare_manager(entry_points=True, strict=False)
    with caplog.at_level(logging.WARNING, logger="fleetd.plugins.manager"):
        manager.load()
    assert manager.planners.names() == ("fake-planner",)
    [warning] = caplog.messages
    assert warning.startswith(
        "third-party plugin entry point 'broken' (fleetd_broken_plugin:missing_attribute) "
        "from fleetd-broken 0.1 failed to load: AttributeError:"
    )
    assert warning.endswith("(skipped)")


def test_an_entry_point_failing_in_its_hook(make_distribution, caplog):
    failing = """
        from fleetd.plugins import hookimpl

        @hookimpl
        def fleetd_register_planners(register):
            register("never", dict)
            raise RuntimeError("licence server unreachable")
    """
    make_distribution(
        "fleetd-flaky", {"flaky": "fleetd_flaky_plugin"}, {"fleetd_flaky_plugin": failing}
    )
    with pytest.raises(PluginError) as caught:
        bare_manager(entry_points=True).load()
    source = "entry point 'flaky' (fleetd_flaky_plugin) from fleetd-flaky 0.1"
    assert str(caught.value) == (
        f"plugin {source} failed in fleetd_register_planners: RuntimeError: licence server "
        "unreachable"
    )
    manager = bare_manager(entry_points=True, strict=False)
    with caplog.at_level(logging.WARNING, logger="fleetd.plugins.manager"):
        manager.load(extra_modules=[SAMPLE])
    assert "never" not in manager.planners
    assert manager.planners.names() == ("sample-planner", "sample-planner-2")
    assert caplog.messages == [f"{caught.value} (its planners are skipped)"]


def test_an_entry_point_with_an_unknown_hook(make_distribution):
    typo = """
        from fleetd.plugins import hookimpl

        @hookimpl
        def fleetd_register_mergerz(register):
            pass
    """
    make_distribution("fleetd-typo", {"typo": "fleetd_typo_plugin"}, {"fleetd_typo_plugin": typo})
    with pytest.raises(PluginError) as caught:
        bare_manager(entry_points=True).load()
    assert str(caught.value).startswith(
        "third-party plugin entry point 'typo' (fleetd_typo_plugin) from fleetd-typo 0.1 failed "
        "to load: unknown hook 'fleetd_register_mergerz' (did you mean 'fleetd_register_mergers'?)"
    )


def test_an_entry_point_clashing_with_a_built_in_name_fails_even_when_not_strict(
    make_distribution,
):
    clash = PLANNER_MODULE.format(name="sample-planner")
    make_distribution(
        "fleetd-clash", {"clash": "fleetd_clash_plugin"}, {"fleetd_clash_plugin": clash}
    )
    with pytest.raises(PluginError) as caught:
        bare_manager(default_plugins=(SAMPLE,), entry_points=True, strict=False).load()
    assert str(caught.value) == (
        f"duplicate planner 'sample-planner': registered by {SAMPLE} and again by "
        "entry point 'clash' (fleetd_clash_plugin) from fleetd-clash 0.1"
    )


# -- the hook specs and who calls them ----------------------------------------------------


def test_every_hook_spec_is_prefixed_typed_and_says_who_calls_it():
    from fleetd.core.allocation.protocol import Allocator
    from fleetd.core.exploration.protocol import ExplorationStrategy
    from fleetd.core.merging.maps import MapMerger
    from fleetd.core.planning.protocol import Planner
    from fleetd.core.planning.smoothing import PathSmoother
    from fleetd.plugins.protocols import Register

    # The names hookspecs.py imports under TYPE_CHECKING must exist, so its hints resolve.
    namespace = {
        **vars(hookspecs),
        "Allocator": Allocator,
        "ExplorationStrategy": ExplorationStrategy,
        "MapMerger": MapMerger,
        "Planner": Planner,
        "PathSmoother": PathSmoother,
        "Register": Register,
    }
    specs = {
        name: function
        for name, function in inspect.getmembers(hookspecs, inspect.isfunction)
        if function.__module__ == hookspecs.__name__
    }
    assert sorted(specs) == [
        "fleetd_register_allocators",
        "fleetd_register_exploration_strategies",
        "fleetd_register_mergers",
        "fleetd_register_planners",
        "fleetd_register_smoothers",
    ]
    for function in specs.values():
        assert function.__doc__.splitlines()[0].startswith("Called by PluginManager.load()")
        hints = typing.get_type_hints(function, globalns=namespace)
        assert set(hints) == {"register", "return"}
        assert hints["return"] is type(None)
    planner_hint = typing.get_type_hints(specs["fleetd_register_planners"], globalns=namespace)
    assert Planner in typing.get_args(typing.get_args(planner_hint["register"])[0][1])


def test_only_the_manager_calls_pm_hook():
    root = Path(fleetd.__file__).resolve().parent.parent
    offenders = []
    for package in ("fleetd", "plugins_builtin", "tui"):
        for path in sorted((root / package).rglob("*.py")):
            if path.name == "manager.py" and path.parent.name == "plugins":
                continue
            text = path.read_text(encoding="utf-8")
            if "pm.hook" in text or "_pm.hook" in text or ".hook.fleetd_" in text:
                offenders.append(str(path.relative_to(root)))
    assert offenders == []
