"""The README's two commands stay true: CI runs exactly the README's test command."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _commands() -> list[str]:
    head = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()[:12]
    return [line.strip() for line in head if line.startswith("    ")]


def test_readme_opens_with_an_install_and_run_command_and_a_test_command():
    install_and_run, test = _commands()
    assert "pip install ." in install_and_run and "fleetd run --robots 4" in install_and_run
    assert "pytest" in test


def test_ci_runs_the_readme_test_command_verbatim():
    _, test = _commands()
    ci_script = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert test in [line.strip() for line in ci_script]
