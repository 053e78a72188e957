"""Benchmark the control API under load: a live daemon against a bare ControlServer.

Run from the repository root: ``python bench/bench_api.py [--rate 100] [--seconds 20] [--json]``.

A real ``fleetd run --headless`` (4 robots, the default world, simulating as fast as it can)
serves two clients: one subscribed to the notification stream, reading it all, and one
sending a round-robin mix of ``status``, ``robots.list``, ``task.list`` and ``map.get``
(with ``since`` the version it last received) at a steady rate. Requests go out at absolute
times, ``start + i / rate``, whether or not earlier ones were answered, and latency runs
from that scheduled time to the reply, so a stalled server cannot hide its backlog
(no coordinated omission). The baseline, in the same run, is the same pattern against a bare
:class:`fleetd.server.ControlServer` in its own process whose handlers return a constant:
the cost of the socket, the framing and the JSON, with no fleet behind it. The daemon's
event-loop stalls come from its ``status.loop``.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fleetd.api.client import FleetClient, RemoteError  # noqa: E402
from fleetd.server import ControlServer  # noqa: E402

MIX = ("status", "robots.list", "task.list", "map.get")
"""The request kinds, sent in turn."""

_ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
_START_TIMEOUT_S = 120.0


@dataclass(frozen=True, slots=True)
class Latency:
    """Reply latencies of one request kind (or ``all``), ms.

    ``p50_ms``, ``p99_ms`` and ``max_ms`` run from the scheduled send time; ``sent_p50_ms``
    and ``sent_p99_ms`` from the moment the request actually went out (they leave out the
    load generator's own wake-up lateness).
    """

    method: str
    count: int
    p50_ms: float
    p99_ms: float
    max_ms: float
    sent_p50_ms: float
    sent_p99_ms: float
    errors: int


@dataclass(slots=True)
class LoadRun:
    """One load run against one server."""

    server: str
    requests: int
    latencies: list[Latency]
    send_lag_p50_ms: float
    worst_send_lag_ms: float
    """How late requests left after their scheduled time (the load generator's own stalls)."""
    full_maps: int = 0
    notifications: dict[str, int] = field(default_factory=dict)

    def overall(self) -> Latency:
        """The ``all`` row."""
        return next(row for row in self.latencies if row.method == "all")


# -- the load -------------------------------------------------------------------------------


async def _read_stream(subscriber: FleetClient, counts: dict[str, int]) -> None:
    async for notification in subscriber.notifications():
        counts[notification.method] = counts.get(notification.method, 0) + 1


async def _drive(socket: Path, server: str, rate_hz: float, duration_s: float) -> LoadRun:
    """Send the mix at ``rate_hz`` for ``duration_s`` while a second client reads the stream."""
    loop = asyncio.get_running_loop()
    count = round(rate_hz * duration_s)
    latencies_s = np.full(count, np.nan)
    send_lags_s = np.zeros(count)
    failed = np.zeros(count, dtype=bool)
    full_maps = 0
    map_version: int | None = None
    notifications: dict[str, int] = {}

    async def request(index: int, due: float) -> None:
        nonlocal full_maps, map_version
        method = MIX[index % len(MIX)]
        params = {} if method != "map.get" or map_version is None else {"since": map_version}
        try:
            result = await client.call(method, **params)
        except RemoteError:
            failed[index] = True
            result = None
        latencies_s[index] = loop.time() - due
        if method == "map.get" and isinstance(result, dict) and "version" in result:
            if not result.get("unchanged"):
                full_maps += 1
            map_version = max(map_version or 0, int(result["version"]))

    subscriber = await FleetClient.connect(socket)
    client = await FleetClient.connect(socket)
    try:
        await subscriber.call("subscribe")
        async with asyncio.TaskGroup() as group:
            reading = group.create_task(_read_stream(subscriber, notifications))
            start = loop.time() + 0.2
            sending: list[asyncio.Task[None]] = []
            for index in range(count):
                due = start + index / rate_hz
                await asyncio.sleep(max(0.0, due - loop.time()))
                send_lags_s[index] = loop.time() - due
                sending.append(group.create_task(request(index, due)))
            await asyncio.gather(*sending)
            reading.cancel()
    finally:
        await client.close()
        await subscriber.close()
    methods = np.array([MIX[index % len(MIX)] for index in range(count)])
    rows = [_latency("all", latencies_s, send_lags_s, failed)]
    rows += [
        _latency(name, latencies_s[chosen], send_lags_s[chosen], failed[chosen])
        for name in MIX
        for chosen in [methods == name]
    ]
    lag_ms = send_lags_s * 1e3
    return LoadRun(
        server,
        count,
        rows,
        round(float(np.median(lag_ms)), 3),
        round(float(lag_ms.max()), 3),
        full_maps,
        notifications,
    )


def _latency(
    method: str, latencies_s: np.ndarray, send_lags_s: np.ndarray, failed: np.ndarray
) -> Latency:
    answered_ms = latencies_s[~failed] * 1e3
    if answered_ms.size == 0:
        nan = float("nan")
        return Latency(method, 0, nan, nan, nan, nan, nan, int(failed.sum()))
    p50, p99 = np.percentile(answered_ms, [50, 99])
    sent_p50, sent_p99 = np.percentile(answered_ms - send_lags_s[~failed] * 1e3, [50, 99])
    return Latency(
        method,
        int(answered_ms.size),
        round(float(p50), 3),
        round(float(p99), 3),
        round(float(answered_ms.max()), 3),
        round(float(sent_p50), 3),
        round(float(sent_p99), 3),
        int(failed.sum()),
    )


# -- the servers ----------------------------------------------------------------------------


async def _constant(params: dict[str, Any]) -> dict[str, Any]:
    return {"ok": True}


async def _serve_baseline(socket: Path) -> None:
    """A bare ControlServer answering every method of the mix with a constant, until SIGTERM."""
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    loop.add_signal_handler(signal.SIGTERM, stop.set)
    async with ControlServer(socket, dict.fromkeys(MIX, _constant)):
        await stop.wait()


def _wait_for_socket(process: subprocess.Popen[bytes], socket: Path, log: Path) -> None:
    deadline = time.monotonic() + _START_TIMEOUT_S
    while not socket.exists():
        if process.poll() is not None:
            raise SystemExit(f"the server exited with {process.returncode}:\n{log.read_text()}")
        if time.monotonic() > deadline:
            raise SystemExit(f"no socket at {socket} after {_START_TIMEOUT_S:.0f} s")
        time.sleep(0.1)


@contextlib.contextmanager
def _server_process(command: list[str], socket: Path, log: Path):
    """Start ``command``, wait for ``socket``; SIGTERM it (and reap it) on the way out."""
    with log.open("wb") as log_file:
        process = subprocess.Popen(
            command, cwd=ROOT, env=_ENV, stdout=log_file, stderr=subprocess.STDOUT
        )
        try:
            _wait_for_socket(process, socket, log)
            yield process
        finally:
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
            try:
                process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


async def _wait_for_fleet(socket: Path) -> dict[str, Any]:
    """Wait until the daemon has a map (its first scan), then return its status."""
    deadline = time.monotonic() + _START_TIMEOUT_S
    async with await FleetClient.connect(socket) as client:
        while True:
            with contextlib.suppress(RemoteError):
                await client.call("map.get")
                return await client.call("status")
            if time.monotonic() > deadline:
                raise SystemExit("the daemon has no map yet")
            await asyncio.sleep(0.2)


async def _status(socket: Path) -> dict[str, Any]:
    async with await FleetClient.connect(socket) as client:
        return await client.call("status")


def _measure(args: argparse.Namespace) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="bench_api") as folder:
        base = Path(folder)
        daemon_socket = base / "fleetd.sock"
        daemon_command = [
            sys.executable, "-m", "fleetd", "run", "--headless", "--robots", str(args.robots),
            "--socket", str(daemon_socket), "--database", str(base / "tasks.db"),
        ]  # fmt: skip
        with _server_process(daemon_command, daemon_socket, base / "daemon.log"):
            before = asyncio.run(_wait_for_fleet(daemon_socket))
            daemon = asyncio.run(_drive(daemon_socket, "daemon", args.rate, args.seconds))
            after = asyncio.run(_status(daemon_socket))
        baseline_socket = base / "baseline" / "control.sock"
        baseline_command = [sys.executable, __file__, "--baseline-server", str(baseline_socket)]
        with _server_process(baseline_command, baseline_socket, base / "baseline.log"):
            baseline = asyncio.run(_drive(baseline_socket, "baseline", args.rate, args.seconds))
    return {
        "rate_hz": args.rate,
        "seconds": args.seconds,
        "robots": args.robots,
        "runs": [asdict(daemon), asdict(baseline)],
        "ratio_p50": round(daemon.overall().p50_ms / baseline.overall().p50_ms, 2),
        "ratio_p99": round(daemon.overall().p99_ms / baseline.overall().p99_ms, 2),
        "ratio_sent_p50": round(daemon.overall().sent_p50_ms / baseline.overall().sent_p50_ms, 2),
        "ratio_sent_p99": round(daemon.overall().sent_p99_ms / baseline.overall().sent_p99_ms, 2),
        "daemon_loop_before": before.get("loop"),
        "daemon_loop_after": after.get("loop"),
        "daemon_sim_time_s": [before.get("sim_time_s"), after.get("sim_time_s")],
        "daemon_real_time_factor": after.get("real_time_factor"),
    }


def _report(result: dict[str, Any]) -> str:
    lines = [
        f"control API latency: {result['rate_hz']:g} requests/s for {result['seconds']:g} s, "
        f"round-robin {', '.join(MIX)} (since), one stream subscriber",
        "latency from the scheduled send time; 'sent' columns: from the actual send",
        f"{'server':9s} {'method':12s} {'n':>5s} {'p50 ms':>8s} {'p99 ms':>8s} {'max ms':>8s} "
        f"{'sent p50':>9s} {'sent p99':>9s} {'errors':>6s}",
    ]
    for run in result["runs"]:
        for row in run["latencies"]:
            lines.append(
                f"{run['server']:9s} {row['method']:12s} {row['count']:5d} {row['p50_ms']:8.2f} "
                f"{row['p99_ms']:8.2f} {row['max_ms']:8.2f} {row['sent_p50_ms']:9.2f} "
                f"{row['sent_p99_ms']:9.2f} {row['errors']:6d}"
            )
    daemon, baseline = result["runs"]
    lines.append(
        f"daemon / baseline: p50 x{result['ratio_p50']:.2f}, p99 x{result['ratio_p99']:.2f} "
        f"(from the send: p50 x{result['ratio_sent_p50']:.2f}, "
        f"p99 x{result['ratio_sent_p99']:.2f})"
    )
    lines.append(
        f"load generator's send lag p50 / worst: daemon {daemon['send_lag_p50_ms']:.2f} / "
        f"{daemon['worst_send_lag_ms']:.1f} ms, baseline {baseline['send_lag_p50_ms']:.2f} / "
        f"{baseline['worst_send_lag_ms']:.1f} ms"
    )
    lines.append(
        f"daemon: {daemon['full_maps']} full maps sent, stream "
        + ", ".join(f"{count} {kind}" for kind, count in sorted(daemon["notifications"].items()))
        + f"; sim {result['daemon_sim_time_s'][0]:.0f} -> {result['daemon_sim_time_s'][1]:.0f} s"
        f", RTF x{result['daemon_real_time_factor']}"
    )
    loop_before, loop_after = result["daemon_loop_before"], result["daemon_loop_after"]
    if loop_after is None:
        lines.append("daemon event loop: status has no 'loop' field")
    else:
        earlier = "?" if loop_before is None else f"{loop_before['worst_stall_ms']:.1f}"
        lines.append(
            f"daemon event loop: worst stall {loop_after['worst_stall_ms']:.1f} ms since start "
            f"({earlier} ms before the load), "
            f"p99 {loop_after['p99_stall_ms']:.1f} ms over the last minute"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run both loads and print the table (or ``--json``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=100.0, help="requests per second")
    parser.add_argument("--seconds", type=float, default=20.0, help="length of each load, s")
    parser.add_argument("--robots", type=int, default=4)
    parser.add_argument("--json", action="store_true", help="the results as one JSON object")
    parser.add_argument("--baseline-server", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.baseline_server is not None:
        asyncio.run(_serve_baseline(args.baseline_server))
        return 0
    result = _measure(args)
    print(json.dumps(result) if args.json else _report(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
