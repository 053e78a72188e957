"""Every control method of a real daemon (real socket, real SQLite), and hostile clients.

One daemon, paced to the wall clock so that exploration lasts the whole module, serves every
test; each test opens its own connections.
"""

from __future__ import annotations

import asyncio
import json
import math
import signal
import socket
import time

import numpy as np
import pytest

from fleetd.api.client import FleetClient, RemoteError
from fleetd.api.map_codec import decode_map
from fleetd.core.world.mapio import load_map
from tests.support.daemon_process import running_daemon

pytestmark = pytest.mark.slow

CONFIG = '[allocation]\nallocator = "hungarian"\n'


@pytest.fixture(scope="module")
def daemon(tmp_path_factory):
    directory = tmp_path_factory.mktemp("daemon")
    with running_daemon(
        directory, robots=2, size_m=10.0, settings=["sim.realtime=true"], config_text=CONFIG
    ) as started:
        yield started


@pytest.fixture
async def client(daemon):
    connection = await FleetClient.connect(daemon.socket)
    yield connection
    await connection.close()


async def wait_for(predicate, timeout_s: float = 20.0, period_s: float = 0.1):
    deadline = time.monotonic() + timeout_s
    while True:
        value = await predicate()
        if value:
            return value
        assert time.monotonic() < deadline, "condition not met in time"
        await asyncio.sleep(period_s)


async def robot(client, name: str) -> dict:
    return next(r for r in await client.call("robots.list") if r["name"] == name)


async def test_status_and_robots_describe_the_running_fleet(client):
    first = await client.call("status")
    assert first["protocol"] == 1 and first["robots"] == 2
    assert first["phase"] == "exploring" and first["exploration"] in ("running", "paused")
    assert first["selected"]["allocator"] == "hungarian"
    assert set(first["queue"]) == {"pending", "active", "succeeded", "failed", "canceled"}
    await asyncio.sleep(1.5)
    later = await client.call("status")
    assert later["sim_time_s"] > first["sim_time_s"]
    assert 0.5 < later["real_time_factor"] < 1.5  # paced to the wall clock
    assert later["loop"]["worst_stall_ms"] >= 0.0
    robots = await client.call("robots.list")
    assert [r["name"] for r in robots] == ["bot0", "bot1"]
    for listed in robots:
        assert set(listed) >= {"pose", "state", "task", "goal", "path", "distance_m", "manual"}
        assert math.isfinite(listed["pose"]["theta"]) and listed["online"]
    moving = [r for r in robots if r["goal"] is not None]
    assert moving and all(len(r["path"]) >= 2 for r in moving)


async def test_map_get_sends_the_merged_map_once_per_version_and_map_save_writes_it(
    client, tmp_path
):
    sent = await client.call("map.get")
    grid, spec = decode_map(sent)
    assert grid.shape == (sent["height"], sent["width"]) and spec.resolution == 0.05
    free, occupied = (grid >= 0) & (grid <= 25), grid >= 65  # map_server's thresholds
    assert free.sum() > 1000 and occupied.sum() > 50 and (grid == -1).any()
    again = await client.call("map.get", since=sent["version"])
    if "unchanged" in again:
        assert again == {"version": sent["version"], "unchanged": True}
    else:  # a map update came in between
        assert again["version"] > sent["version"] and again["data"]
    saved = await client.call("map.save", dir=str(tmp_path / "maps"))
    loaded = load_map(saved["yaml"])
    assert loaded.spec.resolution == pytest.approx(0.05)
    assert (loaded.occupancy == 0).any() and (loaded.occupancy == 100).any()
    with pytest.raises(RemoteError) as relative:
        await client.call("map.save", dir="maps")
    assert relative.value.data == {"field": "params.dir"}
    with pytest.raises(RemoteError) as unwritable:
        await client.call("map.save", dir="/proc/fleetd-maps")
    assert "cannot write the map" in str(unwritable.value)


async def test_pause_stops_exploring_robots_and_resume_sends_them_out_again(client):
    assert (await client.call("exploration.pause")) == {"exploration": "paused"}
    assert (await client.call("status"))["exploration"] == "paused"
    await asyncio.sleep(0.5)
    robots = await client.call("robots.list")
    assert all(r["goal"] is None and r["state"] != "active" for r in robots)
    parked = {r["name"]: r["pose"] for r in robots}
    await asyncio.sleep(1.0)
    for listed in await client.call("robots.list"):
        before = parked[listed["name"]]
        assert (
            math.dist((before["x"], before["y"]), (listed["pose"]["x"], listed["pose"]["y"])) < 0.05
        )
    assert (await client.call("exploration.resume")) == {"exploration": "running"}

    async def someone_explores():
        return any(r["goal"] is not None for r in await client.call("robots.list"))

    await wait_for(someone_explores, 10.0)


async def test_teleop_drives_a_robot_by_hand_until_the_dead_man_and_release(client):
    start = (await robot(client, "bot0"))["pose"]
    reply = await client.call("teleop", bot="bot0", linear=0.15, angular=0.0, timeout_s=0.5)
    assert reply["bot"] == "bot0" and reply["manual"] is True
    for _ in range(15):  # 1.5 s of held keys
        await client.call("teleop", bot="bot0", linear=0.15, angular=0.0, timeout_s=0.5)
        await asyncio.sleep(0.1)
    driven = await robot(client, "bot0")
    assert driven["manual"] is True and driven["goal"] is None
    moved = np.subtract((driven["pose"]["x"], driven["pose"]["y"]), (start["x"], start["y"]))
    forward = moved @ (math.cos(start["theta"]), math.sin(start["theta"]))
    # forward along its heading, unless the collision monitor stopped it at a wall
    assert forward > 0.1 or np.hypot(*moved) < 0.02, (start, driven["pose"])
    await asyncio.sleep(1.0)  # the dead-man has stopped it: it stays put
    stopped = (await robot(client, "bot0"))["pose"]
    await asyncio.sleep(0.6)
    still = (await robot(client, "bot0"))["pose"]
    assert math.dist((stopped["x"], stopped["y"]), (still["x"], still["y"])) < 0.02
    assert (await client.call("teleop.release", bot="bot0")) == {"bot": "bot0", "manual": False}

    async def released():
        return not (await robot(client, "bot0"))["manual"]

    await wait_for(released, 5.0)
    for params, field in (
        ({"bot": "bot9", "linear": 0.1, "angular": 0.0}, "params.bot"),
        ({"bot": "bot0", "linear": 3.0, "angular": 0.0}, "params.linear"),
        ({"bot": "bot0", "linear": 0.1, "angular": 0.0, "timeout_s": 60}, "params.timeout_s"),
        ({"bot": "bot0", "linear": 0.1}, "params.angular"),
    ):
        with pytest.raises(RemoteError) as refused:
            await client.call("teleop", **params)
        assert refused.value.code == -32602 and refused.value.data["field"] == field


async def test_a_robot_serving_a_task_is_not_taken_over_by_teleop(client):
    pose = (await robot(client, "bot1"))["pose"]
    # 0.6 m towards the middle of the world: the robot may stand near its edge
    task = await client.call(
        "task.submit", x=pose["x"] - math.copysign(0.6, pose["x"]), y=pose["y"], priority=5
    )

    async def active_task():
        listed = await client.call("task.list", status="active")
        return next((t for t in listed if t["id"] == task["id"]), None)

    held = await wait_for(active_task, 15.0)
    with pytest.raises(RemoteError) as busy:
        await client.call("teleop", bot=held["bot"], linear=0.1, angular=0.0)
    assert busy.value.code == -32002 and f"task {task['id']}" in str(busy.value)
    canceled = await client.call("task.cancel", id=task["id"])
    assert canceled["status"] == "canceled"


async def test_faults_lock_the_wheels_and_disable_a_robot(client):
    await client.call("fault.inject", bot="bot1", kind="stick")
    await asyncio.sleep(0.5)  # a robot that was driving comes to rest
    before = (await robot(client, "bot1"))["pose"]
    for _ in range(10):
        await client.call("teleop", bot="bot1", linear=0.2, angular=1.0)
        await asyncio.sleep(0.1)
    after = (await robot(client, "bot1"))["pose"]
    assert math.dist((before["x"], before["y"]), (after["x"], after["y"])) < 0.03
    assert abs(after["theta"] - before["theta"]) < 0.05
    await client.call("fault.inject", bot="bot1", kind="unstick")
    for _ in range(10):
        await client.call("teleop", bot="bot1", linear=0.0, angular=1.0)
        await asyncio.sleep(0.1)
    turned = (await robot(client, "bot1"))["pose"]
    assert abs(math.remainder(turned["theta"] - after["theta"], math.tau)) > 0.3
    with pytest.raises(RemoteError) as bad_kind:
        await client.call("fault.inject", bot="bot1", kind="explode")
    assert bad_kind.value.data["field"] == "params.kind"
    reply = await client.call("fault.inject", bot="bot1", kind="disable")
    assert reply["kind"] == "disable"

    async def offline():
        status = await client.call("status")
        return status["robots_online"] == 1 and not (await robot(client, "bot1"))["online"]

    await wait_for(offline, 5.0)
    with pytest.raises(RemoteError) as down:
        await client.call("teleop", bot="bot1", linear=0.1, angular=0.0)
    assert "disabled" in str(down.value)


async def test_subscribers_get_snapshots_and_events(daemon):
    async with await FleetClient.connect(daemon.socket) as listener:
        assert await listener.call("subscribe") == {"subscribed": True}
        async with await FleetClient.connect(daemon.socket) as other:
            await other.call("exploration.pause")
            await other.call("exploration.resume")
        seen: dict[str, list] = {"snapshot": [], "event": []}
        deadline = time.monotonic() + 10.0
        async for note in listener.notifications():
            seen[note.method].append(note.params)
            messages = [event["message"] for event in seen["event"]]
            if len(seen["snapshot"]) >= 3 and any("resumed" in m for m in messages):
                break
            assert time.monotonic() < deadline, seen
        snapshot = seen["snapshot"][-1]
        assert set(snapshot) == {"status", "robots", "frontier_goals", "tasks"}
        assert len(snapshot["robots"]) == 2 and snapshot["status"]["protocol"] == 1
        times = [s["status"]["sim_time_s"] for s in seen["snapshot"]]
        assert times == sorted(times) and times[-1] > times[0]
        paused = next(e for e in seen["event"] if "paused" in e["message"])
        assert paused["level"] == "info" and paused["sim_time_s"] > 0
        recent = await listener.call("events.recent", limit=1000)
        assert paused in recent
        assert any("control socket" in event["message"] for event in recent)  # before us
        assert len(await listener.call("events.recent", limit=1)) == 1


async def test_config_reload_swaps_plugins_refuses_bad_configs_and_follows_sighup(daemon, client):
    daemon.config.write_text('[allocation]\nallocator = "greedy"\n[sim]\nlidar_hz = 10.0\n')
    reply = await client.call("config.reload")
    assert reply["applied"] == ["allocator"] and reply["selected"]["allocator"] == "greedy"
    assert reply["restart_required"] == ["sim.lidar_hz"]  # (--robots on the command line wins)
    assert (await client.call("status"))["selected"]["allocator"] == "greedy"
    for text, key in (
        ('[allocation]\nallocator = "auction"\n', "allocation.allocator"),
        ("[allocation]\nallocator = 7\n", "allocation.allocator"),
        ("[allocation\n", None),
    ):
        daemon.config.write_text(text)
        with pytest.raises(RemoteError) as refused:
            await client.call("config.reload")
        assert refused.value.code == -32003 and refused.value.data["key"] == key
        assert (await client.call("status"))["selected"]["allocator"] == "greedy"
    daemon.config.write_text('[planning]\nsmoother = ""\n[merging]\nmerger = "overlap"\n')
    daemon.process.send_signal(signal.SIGHUP)

    async def reloaded():
        selected = (await client.call("status"))["selected"]
        wanted = {"smoother": "", "allocator": "hungarian", "merger": "overlap"}
        return all(selected[role] == name for role, name in wanted.items())

    await wait_for(reloaded, 10.0)
    # the fleet goes on with the new merger: the map keeps being merged, nothing crashed
    before = await client.call("status")
    await asyncio.sleep(2.0)
    after = await client.call("status")
    assert after["sim_time_s"] > before["sim_time_s"] + 1.0
    assert len(decode_map(await client.call("map.get"))[0]) > 0
    assert daemon.process.poll() is None


def raw_call(sock: socket.socket, line: bytes) -> dict:
    sock.sendall(line + b"\n")
    data = b""
    while not data.endswith(b"\n"):
        chunk = sock.recv(1 << 16)
        assert chunk, "the daemon closed the connection"
        data += chunk
    return json.loads(data)


async def test_hostile_input_gets_errors_and_the_daemon_keeps_serving(daemon, client):
    sock = socket.socket(socket.AF_UNIX)
    sock.settimeout(10.0)
    sock.connect(str(daemon.socket))
    try:
        hostile = {
            b"{not json": -32700,
            b"[" * 10_000 + b"]" * 10_000: -32700,
            b'{"jsonrpc":"2.0","id":1,"method":"task.submit","params":{"x":NaN,"y":0}}': -32700,
            b'{"jsonrpc":"2.0","id":1,"method":"status","method":"status"}': -32700,
            b'{"jsonrpc":"2.0","id":1,"method":"task.submit","params":{"x":"1","y":0}}': -32602,
            b'{"jsonrpc":"2.0","id":1,"method":"task.submit","params":[1,2]}': -32602,
            b'{"jsonrpc":"2.0","id":1,"method":"self.destruct"}': -32601,
            b'{"jsonrpc":"2.0","id":1,"method":"task.submit","params":{"x":1e400,"y":0}}': -32700,
            b'"just a string"': -32600,
        }
        for line, code in hostile.items():
            reply = raw_call(sock, line)
            assert reply["error"]["code"] == code, (line[:60], reply)
            assert reply["error"]["message"]
    finally:
        sock.close()
    # half a line, then gone; a huge line; a subscriber that never reads
    half = socket.socket(socket.AF_UNIX)
    half.connect(str(daemon.socket))
    half.sendall(b'{"jsonrpc":"2.0","id":1,"meth')
    half.close()
    big = socket.socket(socket.AF_UNIX)
    big.settimeout(10.0)
    big.connect(str(daemon.socket))
    big.sendall(b'{"x":"' + b"a" * (2 << 20))
    assert json.loads(big.makefile("rb").readline())["error"]["code"] == -32001
    big.close()
    sleeper = socket.socket(socket.AF_UNIX)
    sleeper.connect(str(daemon.socket))
    sleeper.sendall(b'{"jsonrpc":"2.0","id":1,"method":"subscribe"}\n')
    started = time.monotonic()
    before = (await client.call("status"))["sim_time_s"]
    for _ in range(20):
        await client.call("robots.list")
    await asyncio.sleep(1.0)
    assert (await client.call("status"))["sim_time_s"] > before
    assert time.monotonic() - started < 10.0
    sleeper.close()
    assert daemon.process.poll() is None
