"""A real daemon process: its socket methods, a task served end to end, a clean SIGTERM."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support.daemon_process import ENV, ROOT, running_daemon

pytestmark = pytest.mark.slow


class Client:
    """A blocking JSON-RPC client on the daemon's socket."""

    def __init__(self, path: Path) -> None:
        self.socket = socket.socket(socket.AF_UNIX)
        self.socket.settimeout(30.0)
        self.socket.connect(str(path))
        self.stream = self.socket.makefile("rwb")
        self.next_id = 0

    def call(self, method: str, **params) -> dict:
        self.next_id += 1
        message = {"jsonrpc": "2.0", "id": self.next_id, "method": method, "params": params}
        self.stream.write(json.dumps(message).encode() + b"\n")
        self.stream.flush()
        reply = json.loads(self.stream.readline())
        assert reply["id"] == self.next_id
        return reply

    def close(self) -> None:
        self.stream.close()
        self.socket.close()


@pytest.fixture
def daemon(tmp_path):
    with running_daemon(tmp_path) as started:
        yield started.process, started.socket, started.database


def test_the_daemon_serves_a_task_and_stops_cleanly_on_sigterm(daemon):
    process, sock, database = daemon
    client = Client(sock)
    try:
        status = client.call("status")["result"]
        assert status["protocol"] == 1 and status["robots"] == 2
        robots = client.call("robots.list")["result"]
        assert [robot["name"] for robot in robots] == ["bot0", "bot1"]
        assert "hungarian" in client.call("plugins.list")["result"]["installed"]["allocator"]
        # bad requests are refused with the reason, and the daemon keeps going
        assert "params.x" in str(client.call("task.submit", x="one", y=0.0)["error"])
        outside = client.call("task.submit", x=50.0, y=0.0)["error"]
        assert "outside" in outside["message"] and outside["data"]["code"] == 304
        assert client.call("task.cancel", id=12345)["error"]["data"]["field"] == "params.id"
        assert client.call("fly")["error"]["code"] == -32601
        assert "unknown" in client.call("status", verbose=True)["error"]["message"]
        task = client.call("task.submit", x=0.5, y=0.5)["result"]
        assert task["status"] == "pending"
        deadline = time.monotonic() + 120.0
        while True:
            (listed,) = client.call("task.list")["result"]
            if listed["status"] in ("succeeded", "failed"):
                break
            assert time.monotonic() < deadline, listed
            time.sleep(0.2)
        assert listed["status"] == "succeeded", listed
        assert listed["bot"] in ("bot0", "bot1")
        assert client.call("status")["result"]["queue"]["succeeded"] == 1
        # once the map is complete, exploration.start sends the fleet exploring again
        deadline = time.monotonic() + 120.0
        while client.call("status")["result"]["exploration"] != "complete":
            assert time.monotonic() < deadline
            time.sleep(0.2)
        restarted = client.call("exploration.start")["result"]
        assert restarted == {"exploration": "running"}
        assert client.call("status")["result"]["phase"] == "exploring"
    finally:
        client.close()
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 0, stderr.decode()
    assert not sock.exists()
    assert b"fleetd stopped" in stderr or process.returncode == 0
    # the queue was closed cleanly: a new process opens it and finds the task
    check = subprocess.run(
        [sys.executable, "-c",
         "import asyncio, sys; from fleetd.store import open_store\n"
         "async def main():\n"
         "    async with open_store(sys.argv[1]) as store:\n"
         "        print([t.status.value for t in await store.tasks()])\n"
         "asyncio.run(main())", str(database)],
        cwd=ROOT, env=ENV, capture_output=True, text=True,
    )  # fmt: skip
    assert check.stdout.strip() == "['succeeded']", check.stderr


def test_a_second_daemon_on_the_same_socket_is_refused(daemon, tmp_path):
    _, sock, _ = daemon
    second = subprocess.run(
        [sys.executable, "-m", "fleetd", "run", "--headless", "--set", "world.size_m=8",
         "--socket", str(sock), "--database", str(tmp_path / "other.db")],
        cwd=ROOT, env=ENV, capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    assert second.returncode != 0
    assert "another daemon is serving" in second.stderr
