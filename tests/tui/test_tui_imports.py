"""The TUI is a client of the daemon: of fleetd it imports fleetd.api only."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

TUI = Path(__file__).resolve().parents[2] / "tui"
ALLOWED_THIRD_PARTY = ("textual", "rich", "numpy")


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_tui_modules_import_only_the_api_textual_rich_numpy_and_the_stdlib():
    offenders = {}
    for path in sorted(TUI.rglob("*.py")):
        for name in _imports(path):
            top = name.split(".")[0]
            if name == "fleetd.api" or name.startswith("fleetd.api.") or top == "tui":
                continue
            if top in ALLOWED_THIRD_PARTY or top in sys.stdlib_module_names or top == "__future__":
                continue
            offenders.setdefault(path.relative_to(TUI).as_posix(), []).append(name)
    assert not offenders
