"""Teleop commands: the dead-man stops a robot, silence hands it back to autonomy."""

from __future__ import annotations

from fleetd.core.fleet.manual import ManualControl


def test_a_command_holds_until_its_timeout_then_the_robot_stops():
    control = ManualControl(release_after_s=30.0)
    control.command("bot0", 0.2, -0.5, now_s=10.0, timeout_s=0.5)
    assert "bot0" in control and "bot1" not in control
    assert control.velocity("bot0", 10.2) == (0.2, -0.5)
    assert control.velocity("bot0", 10.5) == (0.0, 0.0)  # the dead-man
    control.command("bot0", 0.1, 0.0, now_s=10.6, timeout_s=0.5)
    assert control.velocity("bot0", 10.7) == (0.1, 0.0)


def test_silence_releases_a_robot_and_release_is_explicit_too():
    control = ManualControl(release_after_s=30.0)
    control.command("bot0", 0.2, 0.0, now_s=0.0, timeout_s=0.5)
    control.command("bot1", 0.2, 0.0, now_s=20.0, timeout_s=0.5)
    assert control.expired(29.9) == []
    assert control.expired(30.0) == ["bot0"]
    assert control.robots == frozenset({"bot1"})
    assert control.release("bot1") and not control.release("bot1")
    assert control.robots == frozenset()
