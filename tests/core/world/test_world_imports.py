"""The world package imports only numpy/scipy-level dependencies and has no import side effects."""

from __future__ import annotations

import subprocess
import sys

FORBIDDEN = ("pybullet", "ompl", "textual", "pluggy", "aiosqlite", "PIL", "fleetd.plugins", "tui")


def test_importing_fleetd_core_world_pulls_in_nothing_heavy() -> None:
    code = (
        "import sys, logging\n"
        "import fleetd.core.world\n"
        f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r} or "
        "m.startswith('fleetd.plugins')]\n"
        "assert not logging.getLogger().handlers, 'logging configured on import'\n"
        "print(','.join(bad))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert result.stdout.strip() == ""
    assert result.stderr == ""
