"""Fixtures of the TUI tests."""

from __future__ import annotations

from typing import Any

import pytest

from tests.tui.fleet_replay import load_fleet_fixture


@pytest.fixture
def fleet_fixture() -> dict[str, Any]:
    """The recorded daemon messages (a fresh copy per test)."""
    return load_fleet_fixture()
