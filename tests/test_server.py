"""The control server on a real Unix socket: replies, hostile lines, bad clients, permissions."""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
import stat

import pytest

from fleetd.api.protocol import (
    INTERNAL_ERROR,
    INVALID_PARAMS,
    MAX_LINE_BYTES,
    METHOD_NOT_FOUND,
    PARSE_ERROR,
    REQUEST_TOO_LARGE,
    require_number,
)
from fleetd.server import ControlServer, ServerError


async def echo(params):
    return params


async def double(params):
    return 2 * require_number(params, "x")


async def boom(params):
    raise RuntimeError("a bug in a handler")


HANDLERS = {"echo": echo, "double": double, "boom": boom}


@pytest.fixture
async def server(tmp_path):
    path = tmp_path / "run" / "fleetd.sock"
    async with ControlServer(path, HANDLERS, write_timeout_s=0.5) as running:
        yield running


async def connect(server):
    return await asyncio.open_unix_connection(str(server.path), limit=4 * MAX_LINE_BYTES)


async def call(reader, writer, line: bytes) -> dict:
    writer.write(line + b"\n")
    await writer.drain()
    return json.loads(await asyncio.wait_for(reader.readline(), 5.0))


async def hang_up(*writers) -> None:
    for writer in writers:
        writer.close()
        with contextlib.suppress(ConnectionError, OSError):
            await writer.wait_closed()


def request(method: str, params=None, request_id=1) -> bytes:
    message = {"jsonrpc": "2.0", "id": request_id, "method": method}
    if params is not None:
        message["params"] = params
    return json.dumps(message).encode()


async def test_methods_answer_and_the_socket_is_private(server):
    reader, writer = await connect(server)
    assert (await call(reader, writer, request("double", {"x": 2.5})))["result"] == 5.0
    reply = await call(reader, writer, request("echo", {"a": [1, "b"]}, request_id="x"))
    assert reply == {"jsonrpc": "2.0", "id": "x", "result": {"a": [1, "b"]}}
    assert stat.S_IMODE(server.path.stat().st_mode) == 0o600
    assert stat.S_IMODE(server.path.parent.stat().st_mode) == 0o700
    await hang_up(writer)


@pytest.mark.parametrize(
    ("line", "code", "words"),
    [
        (b"{not json", PARSE_ERROR, "invalid JSON"),
        (b"[" * 100_000, PARSE_ERROR, "deeper than"),
        (b'{"jsonrpc":"2.0","id":1,"method":"double","params":{"x":NaN}}', PARSE_ERROR, "NaN"),
        (b'{"jsonrpc":"2.0","id":1,"id":2,"method":"echo"}', PARSE_ERROR, "duplicate key"),
        (request("fly"), METHOD_NOT_FOUND, "fly"),
        (request("double", {"x": "two"}), INVALID_PARAMS, "x"),
        (request("boom"), INTERNAL_ERROR, "boom failed"),
    ],
    ids=["json", "depth", "nan", "duplicate", "method", "params", "handler-bug"],
)
async def test_a_bad_line_gets_an_error_naming_it_and_the_connection_stays(
    server, line, code, words
):
    reader, writer = await connect(server)
    reply = await call(reader, writer, line)
    assert reply["error"]["code"] == code
    assert words in reply["error"]["message"]
    # the same connection still works
    assert (await call(reader, writer, request("double", {"x": 1})))["result"] == 2
    await hang_up(writer)


async def test_notifications_get_no_reply_even_when_they_fail(server):
    reader, writer = await connect(server)
    writer.write(b'{"jsonrpc":"2.0","method":"echo","params":{"a":1}}\n')
    writer.write(b'{"jsonrpc":"2.0","method":"fly"}\n')
    reply = await call(reader, writer, request("double", {"x": 3}, request_id=7))
    assert reply["id"] == 7 and reply["result"] == 6
    await hang_up(writer)


async def test_an_oversized_line_closes_that_connection_only(server):
    reader, writer = await connect(server)
    other_reader, other_writer = await connect(server)
    writer.write(
        b'{"jsonrpc":"2.0","id":1,"method":"echo","params":{"a":"' + b"x" * 2 * MAX_LINE_BYTES
    )
    with contextlib.suppress(ConnectionError):  # the server hangs up on the rest of the line
        await writer.drain()
    reply = json.loads(await asyncio.wait_for(reader.readline(), 5.0))
    assert reply["error"]["code"] == REQUEST_TOO_LARGE
    assert str(MAX_LINE_BYTES) in reply["error"]["message"]
    with contextlib.suppress(ConnectionError):
        assert await asyncio.wait_for(reader.read(), 5.0) == b""  # closed
    assert (await call(other_reader, other_writer, request("double", {"x": 4})))["result"] == 8
    await hang_up(writer, other_writer)


async def test_vanished_and_silent_clients_do_not_disturb_the_others(server):
    _, half = await connect(server)
    half.write(b'{"jsonrpc":"2.0","id":1,"meth')  # hangs up mid-line
    half.close()
    # a client that sends many requests and never reads is dropped once its buffer fills
    _, greedy = await connect(server)
    big = request("echo", {"blob": "y" * 200_000}) + b"\n"
    for _ in range(200):
        greedy.write(big)
    reader, writer = await connect(server)
    assert (await call(reader, writer, request("double", {"x": 5})))["result"] == 10
    for _ in range(100):  # the greedy client is dropped within the write timeout (0.5 s)
        if len(server._clients) == 1:
            break
        await asyncio.sleep(0.05)
    assert len(server._clients) == 1
    assert (await call(reader, writer, request("double", {"x": 6})))["result"] == 12
    greedy.transport.abort()
    await hang_up(writer, half, greedy)


async def test_a_live_socket_is_not_stolen_and_a_stale_one_is_replaced(server, tmp_path):
    with pytest.raises(ServerError, match="another daemon is serving"):
        await ControlServer(server.path, HANDLERS).start()
    await server.close()
    assert not server.path.exists()
    stale = tmp_path / "stale" / "fleetd.sock"
    async with ControlServer(stale, HANDLERS):
        pass  # leaves nothing behind
    # a socket file left by a dead process (bound, never served) is replaced
    dead = socket.socket(socket.AF_UNIX)
    dead.bind(str(stale))
    dead.close()
    async with ControlServer(stale, HANDLERS) as replaced:
        reader, writer = await connect(replaced)
        assert (await call(reader, writer, request("echo", {})))["result"] == {}
        await hang_up(writer)


async def test_a_path_that_is_not_a_socket_is_refused(tmp_path):
    path = tmp_path / "fleetd.sock"
    path.write_text("not a socket")
    with pytest.raises(ServerError, match="not a socket"):
        await ControlServer(path, HANDLERS).start()
    assert path.read_text() == "not a socket"


async def test_subscribers_get_broadcasts_and_one_that_does_not_read_is_dropped(tmp_path):
    path = tmp_path / "run" / "fleetd.sock"
    async with ControlServer(path, HANDLERS, subscriber_backlog_bytes=1 << 20) as server:
        reader, writer = await connect(server)
        _, plain = await connect(server)
        subscribed = await call(reader, writer, request("subscribe", {}))
        assert subscribed["result"] == {"subscribed": True}
        assert server.subscribers == 1
        server.broadcast("snapshot", {"sim_time_s": 1.5})
        note = json.loads(await asyncio.wait_for(reader.readline(), 5.0))
        assert note == {"jsonrpc": "2.0", "method": "snapshot", "params": {"sim_time_s": 1.5}}
        # a second subscriber that never reads: the socket buffers fill, then the backlog
        sleeper = socket.socket(socket.AF_UNIX)
        sleeper.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        sleeper.connect(str(path))
        sleeper.sendall(request("subscribe", {}) + b"\n")
        for _ in range(100):
            if server.subscribers == 2:
                break
            await asyncio.sleep(0.02)
        assert server.subscribers == 2
        blob = {"blob": "z" * 50_000}
        for _ in range(200):  # 10 MB to each subscriber; the reading one keeps up
            server.broadcast("event", blob)
            assert json.loads(await asyncio.wait_for(reader.readline(), 5.0))["params"] == blob
        assert server.subscribers == 1  # the sleeper was dropped, the reader kept
        assert (await call(reader, writer, request("double", {"x": 2})))["result"] == 4
        sleeper.close()
        await hang_up(writer, plain)
