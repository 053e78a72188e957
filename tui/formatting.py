"""How the TUI writes numbers: sim time, poses, goals, ages."""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Any


def sim_clock(seconds: float) -> str:
    """Sim time as ``m:ss.s`` (``h:mm:ss.s`` from an hour), e.g. ``2:05.3``."""
    tenths = round(max(seconds, 0.0) * 10)
    minutes, tenth_seconds = divmod(tenths, 600)
    hours, minutes = divmod(minutes, 60)
    seconds_text = f"{tenth_seconds // 10:02d}.{tenth_seconds % 10}"
    if hours:
        return f"{hours}:{minutes:02d}:{seconds_text}"
    return f"{minutes}:{seconds_text}"


def pose_text(pose: dict[str, float]) -> str:
    """A pose as ``x, y heading°``, e.g. ``1.2, -3.4 90°``."""
    heading_deg = math.degrees(pose["theta"])
    return f"{pose['x']:.1f}, {pose['y']:.1f} {heading_deg:.0f}°"


def point_text(x: float, y: float) -> str:
    """A shared-frame point, e.g. ``(1.20, -3.40)``."""
    return f"({x:.2f}, {y:.2f})"


def age_text(added_at: str | None, now: datetime) -> str:
    """How long ago an ISO 8601 time was: ``42 s``, ``5 min``, ``3 h``; ``?`` if unreadable."""
    if not added_at:
        return "?"
    try:
        then = datetime.fromisoformat(added_at)
    except ValueError:
        return "?"
    if then.tzinfo is None:
        then = then.replace(tzinfo=UTC)
    return seconds_text((now - then).total_seconds())


def seconds_text(seconds: float) -> str:
    """A duration, coarser as it grows: ``42 s``, ``5 min``, ``3 h``."""
    seconds = max(0.0, seconds)
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.0f} h"


def queue_text(queue: dict[str, Any] | None) -> str:
    """Queue depth as ``3 pending, 1 active``."""
    queue = queue or {}
    return f"{queue.get('pending', 0)} pending, {queue.get('active', 0)} active"


def daemon_clock(status: dict[str, Any] | None) -> datetime | None:
    """The daemon's queue clock (``status.clock``) as an aware datetime, if it sent one."""
    text = (status or {}).get("clock")
    if not text:
        return None
    try:
        moment = datetime.fromisoformat(text)
    except ValueError:
        return None
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=UTC)
