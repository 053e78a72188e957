"""The control-socket wire protocol: hostile lines are refused with the right code and reason."""

from __future__ import annotations

import json
import math
import pickle
import re

import pytest

from fleetd.api.protocol import (
    INVALID_PARAMS,
    INVALID_REQUEST,
    MAX_DEPTH,
    MAX_LINE_BYTES,
    METHOD_NOT_FOUND,
    PARSE_ERROR,
    REQUEST_TOO_LARGE,
    ProtocolError,
    Request,
    error_line,
    notification_line,
    parse_request,
    reject_unknown,
    reply_line,
    require_bool,
    require_int,
    require_number,
    require_str,
)

METHODS = ("status", "move", "stop")


def refusal(line: bytes) -> ProtocolError:
    with pytest.raises(ProtocolError) as caught:
        parse_request(line, METHODS)
    return caught.value


def nested_request(depth: int) -> bytes:
    """A valid request whose deepest value sits ``depth`` containers down (the request is 1)."""
    lists = depth - 2
    return b'{"jsonrpc":"2.0","id":1,"method":"move","params":{"x":%s%s}}' % (
        b"[" * lists,
        b"]" * lists,
    )


@pytest.mark.parametrize(
    ("line", "expected"),
    [
        (b'{"jsonrpc":"2.0","id":1,"method":"status"}', Request(1, "status", {})),
        (
            b'{"jsonrpc":"2.0","id":2,"method":"move","params":{"x":1.5,"y":-2}}',
            Request(2, "move", {"x": 1.5, "y": -2}),
        ),
        (b'{"jsonrpc":"2.0","id":"a-7","method":"stop","params":{}}', Request("a-7", "stop", {})),
        (b'{"jsonrpc":"2.0","method":"stop"}', Request(None, "stop", {})),
        (b'{"method":"status","id":0,"jsonrpc":"2.0"}\n', Request(0, "status", {})),
        (b' {"jsonrpc":"2.0","id":3,"method":"status"}\r\n', Request(3, "status", {})),
        (
            '{"jsonrpc":"2.0","id":4,"method":"move","params":{"name":"Gänseblümchen"}}'.encode(),
            Request(4, "move", {"name": "Gänseblümchen"}),
        ),
    ],
    ids=["no-params", "params", "string-id", "notification", "member-order", "whitespace", "utf8"],
)
def test_valid_requests_parse(line, expected):
    assert parse_request(line, METHODS) == expected


@pytest.mark.parametrize(
    ("line", "code", "reason"),
    [
        (b"\xff\xfe{}", PARSE_ERROR, "not valid UTF-8"),
        (b'{"jsonrpc":"2.0",', PARSE_ERROR, r"invalid JSON: .*\(char 17\)"),
        (b"", PARSE_ERROR, "invalid JSON"),
        (b'{"jsonrpc":"2.0","id":1,"method":"move","params":{"x":NaN}}', PARSE_ERROR, "NaN"),
        (b'{"jsonrpc":"2.0","id":1,"method":"move","params":{"x":Infinity}}', PARSE_ERROR, "^Inf"),
        (b'{"jsonrpc":"2.0","id":1,"method":"move","params":{"x":-Infinity}}', PARSE_ERROR, "-Inf"),
        (b'{"jsonrpc":"2.0","id":1,"method":"move","params":{"x":1e400}}', PARSE_ERROR, "1e400"),
        (
            b'{"jsonrpc":"2.0","id":1,"method":"move","params":{"x":%s}}' % (b"9" * 5000),
            PARSE_ERROR,
            "digits",
        ),
        (b'{"jsonrpc":"2.0","id":1,"id":2,"method":"status"}', PARSE_ERROR, "duplicate key 'id'"),
        (
            b'{"jsonrpc":"2.0","id":1,"method":"move","params":{"a":[{"speed":1,"speed":2}]}}',
            PARSE_ERROR,
            "duplicate key 'speed'",
        ),
        (
            b'[{"jsonrpc":"2.0","id":1,"method":"status"}]',
            INVALID_REQUEST,
            "batches are not supported",
        ),
        (b'"status"', INVALID_REQUEST, "must be a JSON object, got the string 'status'"),
        (b"null", INVALID_REQUEST, "must be a JSON object, got null"),
        (b'{"id":1,"method":"status"}', INVALID_REQUEST, '"jsonrpc" must be "2.0", got nothing'),
        (b'{"jsonrpc":"1.0","id":1,"method":"status"}', INVALID_REQUEST, "got the string '1.0'"),
        (b'{"jsonrpc":2.0,"id":1,"method":"status"}', INVALID_REQUEST, "got the number 2.0"),
        (b'{"jsonrpc":"2.0","id":1}', INVALID_REQUEST, '"method" must be a string, got nothing'),
        (b'{"jsonrpc":"2.0","id":1,"method":7}', INVALID_REQUEST, '"method" .* the number 7'),
        (b'{"jsonrpc":"2.0","id":true,"method":"status"}', INVALID_REQUEST, '"id" .* got true'),
        (b'{"jsonrpc":"2.0","id":1.5,"method":"status"}', INVALID_REQUEST, '"id" .* number 1.5'),
        (b'{"jsonrpc":"2.0","id":{},"method":"status"}', INVALID_REQUEST, '"id" .* an object'),
        (b'{"jsonrpc":"2.0","id":[1],"method":"status"}', INVALID_REQUEST, '"id" .* an array'),
        (b'{"jsonrpc":"2.0","id":null,"method":"status"}', INVALID_REQUEST, '"id" .* null'),
        (
            b'{"jsonrpc":"2.0","id":1,"method":"move","params":[1,2]}',
            INVALID_PARAMS,
            "only named params",
        ),
        (b'{"jsonrpc":"2.0","id":1,"method":"move","params":"x"}', INVALID_PARAMS, "an object"),
        (
            b'{"jsonrpc":"2.0","id":1,"method":"fly"}',
            METHOD_NOT_FOUND,
            "unknown method 'fly'; known methods: move, status, stop",
        ),
    ],
)
def test_hostile_lines_are_refused_with_the_code_and_the_reason(line, code, reason):
    error = refusal(line)
    assert (error.code, error.message) == (code, str(error))
    assert re.search(reason, error.message), error.message


@pytest.mark.parametrize(
    ("line", "request_id"),
    [
        (b'{"jsonrpc":"2.0","id":7,"method":"move","params":[1]}', 7),
        (b'{"jsonrpc":"2.0","id":"abc","method":"fly"}', "abc"),
        (b'{"jsonrpc":"1.0","id":8,"method":"status"}', 8),
        (b'{"jsonrpc":"2.0","id":9}', 9),
        (b'{"jsonrpc":"2.0","id":1.5,"method":"status"}', None),
        (b'{"jsonrpc":"2.0","method":"fly"}', None),
        (b'{"jsonrpc":"2.0","id":1', None),
    ],
)
def test_the_error_carries_the_id_once_it_could_be_read(line, request_id):
    assert refusal(line).id == request_id


@pytest.mark.parametrize(
    "line",
    [b"[" * 100_000, b'{"a":' * 100_000, b"[{" * 50_000],
    ids=["arrays", "objects", "mixed"],
)
def test_deep_nesting_is_refused_before_json_loads_recurses(line):
    error = refusal(line)  # json.loads itself would raise RecursionError here
    assert error.code == PARSE_ERROR
    assert f"deeper than {MAX_DEPTH} levels" in error.message


def test_nesting_exactly_at_the_limit_is_accepted_and_one_more_level_refused():
    request = parse_request(nested_request(MAX_DEPTH), METHODS)
    innermost = request.params["x"]
    for _ in range(MAX_DEPTH - 3):
        innermost = innermost[0]
    assert innermost == []

    error = refusal(nested_request(MAX_DEPTH + 1))
    assert error.code == PARSE_ERROR
    assert str(MAX_DEPTH) in error.message


@pytest.mark.parametrize(
    "text",
    ["[" * 1000, "{" * 1000 + "]" * 3, 'quote \\" then ' + "[" * 1000, "\\\\" + "{" * 100],
    ids=["open-brackets", "mixed", "escaped-quote", "escaped-backslash"],
)
def test_brackets_inside_strings_do_not_count_toward_depth(text):
    line = json.dumps({"jsonrpc": "2.0", "id": 1, "method": "move", "params": {text: text}})
    assert parse_request(line.encode(), METHODS).params == {text: text}


def test_an_oversized_line_is_refused_before_it_is_decoded():
    error = refusal(b"\xff" * (MAX_LINE_BYTES + 1))
    assert error.code == REQUEST_TOO_LARGE
    assert str(MAX_LINE_BYTES) in error.message


def test_a_line_of_exactly_the_limit_is_accepted_and_its_newline_is_not_counted():
    request = b'{"jsonrpc":"2.0","id":1,"method":"status"}'
    padded = request + b" " * (MAX_LINE_BYTES - len(request))
    assert parse_request(padded + b"\n", METHODS) == Request(1, "status", {})
    assert refusal(padded + b" ").code == REQUEST_TOO_LARGE


@pytest.mark.parametrize(
    ("params", "limits", "expected"),
    [
        ({"v": 2}, {}, 2.0),
        ({"v": -0.5}, {"minimum": -1.0, "maximum": 1.0}, -0.5),
        ({"v": 1}, {"minimum": 1, "maximum": 1}, 1.0),
        ({}, {"default": 0.25}, 0.25),
    ],
)
def test_require_number_accepts(params, limits, expected):
    value = require_number(params, "v", **limits)
    assert value == expected
    assert type(value) is float


@pytest.mark.parametrize(
    ("params", "limits", "reason"),
    [
        ({"v": True}, {}, "must be a number, got true"),
        ({"v": "1"}, {}, "must be a number, got the string '1'"),
        ({"v": None}, {}, "must be a number, got null"),
        ({"v": math.nan}, {}, "finite"),
        ({"v": math.inf}, {}, "finite"),
        ({"v": 10**400}, {}, "finite"),
        ({"v": -1.5}, {"minimum": 0}, "at least 0, got -1.5"),
        ({"v": 3}, {"maximum": 2.5}, "at most 2.5, got 3"),
        ({}, {}, "is required"),
    ],
)
def test_require_number_refuses(params, limits, reason):
    with pytest.raises(ProtocolError) as caught:
        require_number(params, "v", **limits)
    assert_names_the_parameter(caught.value, "v", reason)


@pytest.mark.parametrize(
    ("params", "limits", "expected"),
    [
        ({"n": 3}, {}, 3),
        ({"n": 0}, {"minimum": 0, "maximum": 0}, 0),
        ({"n": 10**30}, {}, 10**30),
        ({}, {"default": 5}, 5),
    ],
)
def test_require_int_accepts(params, limits, expected):
    assert require_int(params, "n", **limits) == expected


@pytest.mark.parametrize(
    ("params", "limits", "reason"),
    [
        ({"n": 3.0}, {}, "must be an integer, got the number 3.0"),
        ({"n": False}, {}, "must be an integer, got false"),
        ({"n": "3"}, {}, "got the string '3'"),
        ({"n": [3]}, {}, "got an array"),
        ({"n": -1}, {"minimum": 0}, "at least 0, got -1"),
        ({"n": 11}, {"maximum": 10}, "at most 10, got 11"),
        ({}, {}, "is required"),
    ],
)
def test_require_int_refuses(params, limits, reason):
    with pytest.raises(ProtocolError) as caught:
        require_int(params, "n", **limits)
    assert_names_the_parameter(caught.value, "n", reason)


@pytest.mark.parametrize(
    ("params", "options", "expected"),
    [
        ({"s": "astar"}, {}, "astar"),
        ({"s": "astar"}, {"choices": {"astar", "rrtstar"}}, "astar"),
        ({"s": ""}, {}, ""),
        ({"s": "x" * 256}, {}, "x" * 256),
        ({}, {"default": "greedy"}, "greedy"),
    ],
)
def test_require_str_accepts(params, options, expected):
    assert require_str(params, "s", **options) == expected


@pytest.mark.parametrize(
    ("params", "options", "reason"),
    [
        ({"s": 5}, {}, "must be a string, got the number 5"),
        ({"s": "x" * 257}, {}, "at most 256 characters, got 257"),
        ({"s": "abcd"}, {"max_length": 3}, "at most 3 characters"),
        ({"s": "dijkstra"}, {"choices": ["rrtstar", "astar"]}, "one of astar, rrtstar, got 'dij"),
        ({}, {}, "is required"),
    ],
)
def test_require_str_refuses(params, options, reason):
    with pytest.raises(ProtocolError) as caught:
        require_str(params, "s", **options)
    assert_names_the_parameter(caught.value, "s", reason)


@pytest.mark.parametrize(
    ("params", "options", "expected"),
    [({"b": True}, {}, True), ({"b": False}, {}, False), ({}, {"default": False}, False)],
)
def test_require_bool_accepts(params, options, expected):
    assert require_bool(params, "b", **options) is expected


@pytest.mark.parametrize(
    ("params", "reason"),
    [
        ({"b": 1}, "true or false, got the number 1"),
        ({"b": "true"}, "the string"),
        ({}, "required"),
    ],
)
def test_require_bool_refuses(params, reason):
    with pytest.raises(ProtocolError) as caught:
        require_bool(params, "b")
    assert_names_the_parameter(caught.value, "b", reason)


def test_reject_unknown_names_the_stranger_and_lists_the_allowed():
    reject_unknown({"x": 1, "y": 2}, {"x", "y", "speed"})
    with pytest.raises(ProtocolError) as caught:
        reject_unknown({"x": 1, "sped": 2}, ["x", "speed"])
    assert_names_the_parameter(caught.value, "sped", "allowed parameters: speed, x")
    with pytest.raises(ProtocolError, match="allowed parameters: none"):
        reject_unknown({"x": 1}, ())


def assert_names_the_parameter(error: ProtocolError, name: str, reason: str) -> None:
    assert error.code == INVALID_PARAMS
    assert error.data == {"field": f"params.{name}"}
    assert f"'{name}'" in error.message
    assert reason in error.message, error.message


def decoded(line: bytes) -> object:
    assert line.endswith(b"\n")
    assert line.count(b"\n") == 1
    return json.loads(line.decode("utf-8"))


@pytest.mark.parametrize(
    "result",
    [None, 0, "ok", {"version": 1, "robots": ["r1", "r2"], "pose": [1.5, -2.0]}, "\n\ud800ü"],
    ids=["null", "int", "str", "nested", "awkward-chars"],
)
def test_reply_line_is_one_line_of_json_that_round_trips(result):
    line = reply_line(17, result)
    assert decoded(line) == {"jsonrpc": "2.0", "id": 17, "result": result}


def test_reply_line_is_compact():
    assert reply_line("a", {"b": [1, 2]}) == b'{"jsonrpc":"2.0","id":"a","result":{"b":[1,2]}}\n'


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_reply_line_refuses_non_finite_results_rather_than_write_invalid_json(bad):
    with pytest.raises(ValueError):
        reply_line(1, {"distance_m": bad})


def test_error_line_for_a_parse_failure_has_a_null_id_and_data():
    error = refusal(b'{"jsonrpc":')
    assert decoded(error_line(error)) == {
        "jsonrpc": "2.0",
        "id": None,
        "error": {"code": PARSE_ERROR, "message": error.message, "data": {"position": 11}},
    }


def test_error_line_omits_absent_data_and_keeps_the_id():
    error = refusal(b'{"jsonrpc":"2.0","id":"q1","method":"fly"}')
    assert decoded(error_line(error)) == {
        "jsonrpc": "2.0",
        "id": "q1",
        "error": {"code": METHOD_NOT_FOUND, "message": error.message},
    }


def test_notification_line_has_no_id():
    line = notification_line("robot.pose", {"robot": "r1", "x": 0.5})
    assert decoded(line) == {
        "jsonrpc": "2.0",
        "method": "robot.pose",
        "params": {"robot": "r1", "x": 0.5},
    }


def test_protocol_error_survives_pickling():
    error = ProtocolError(INVALID_PARAMS, "bad", request_id=3, data={"field": "params.x"})
    copy = pickle.loads(pickle.dumps(error))
    assert (copy.code, copy.message, copy.id, copy.data) == (INVALID_PARAMS, "bad", 3, error.data)
