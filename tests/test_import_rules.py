"""The import rules of STYLE.md, checked on the real package."""

from __future__ import annotations

import ast
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import fleetd.core

ROOT = Path(__file__).resolve().parent.parent
FORBIDDEN_IN_CORE = ("pluggy", "textual", "aiosqlite", "ompl", "fleetd.plugins", "tui")


def _core_modules() -> list[str]:
    return sorted(
        info.name for info in pkgutil.walk_packages(fleetd.core.__path__, prefix="fleetd.core.")
    )


def _imported_by(modules: list[str]) -> set[str]:
    script = (
        "import importlib, json, sys\n"
        f"for name in {modules!r}: importlib.import_module(name)\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    output = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout
    return set(json.loads(output.splitlines()[-1]))


def test_core_imports_nothing_of_the_daemon_plugins_or_ui():
    loaded = _imported_by(_core_modules())
    for forbidden in FORBIDDEN_IN_CORE:
        offenders = [m for m in loaded if m == forbidden or m.startswith(forbidden + ".")]
        assert not offenders, f"fleetd.core pulls in {offenders}"
    assert not any(m.startswith("fleetd.") and not m.startswith("fleetd.core") for m in loaded)


SIM_BACKENDS = ("fleetd.core.sim.pybullet_sim", "fleetd.core.sim.pipelined_sim")
"""The PyBullet simulation and the process that runs it: the only core modules that load it."""


def test_only_the_sim_module_imports_pybullet():
    others = [m for m in _core_modules() if m not in SIM_BACKENDS]
    assert "pybullet" not in _imported_by(others)
    direct = [
        path.relative_to(ROOT).as_posix()
        for path in sorted((ROOT / "fleetd").rglob("*.py"))
        if "pybullet" in _imports_of(path)
    ]
    assert direct == ["fleetd/core/sim/pybullet_sim.py"]


def _imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_builtin_plugins_never_import_each_other():
    """A plugin is a module or a package of ``plugins_builtin``; a package's modules may
    import each other, never another plugin."""
    base = ROOT / "plugins_builtin"
    paths = sorted(base.rglob("*.py"))
    assert any(len(path.relative_to(base).parts) > 1 for path in paths)  # packages are seen
    for path in paths:
        parts = path.relative_to(base).parts
        own = "plugins_builtin." + (parts[0] if len(parts) > 1 else path.stem)
        foreign = [
            name
            for name in _imports_of(path)
            if name.startswith("plugins_builtin")
            and not (name == own or name.startswith(own + "."))
        ]
        assert not foreign, (path.relative_to(ROOT).as_posix(), foreign)


def test_importing_a_module_has_no_side_effects_on_stdout():
    script = (
        "import importlib, pkgutil, fleetd\n"
        "for info in pkgutil.walk_packages(fleetd.__path__, prefix='fleetd.'):\n"
        "    if info.name not in ('fleetd.__main__',):\n"
        "        importlib.import_module(info.name)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert result.stdout == ""
