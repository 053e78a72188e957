"""Control-socket wire protocol: one JSON-RPC 2.0 line in, a validated Request or error out.

No I/O: the server reads a line, calls :func:`parse_request`, runs the handler (which checks
its params with the ``require_*`` helpers) and writes :func:`reply_line` or :func:`error_line`.
JSON-RPC sends no reply to a notification: a ProtocolError with ``id`` None and code
METHOD_NOT_FOUND or INVALID_PARAMS came from one; every other error is answered, ``"id": null``.
"""

from __future__ import annotations

import enum
import json
import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from collections.abc import Collection, Mapping

PROTOCOL_VERSION = 1
MAX_LINE_BYTES = 1 << 20
MAX_DEPTH = 32

PARSE_ERROR = -32700
INVALID_REQUEST = -32600
METHOD_NOT_FOUND = -32601
INVALID_PARAMS = -32602
INTERNAL_ERROR = -32603
REQUEST_TOO_LARGE = -32001
DAEMON_BUSY = -32002

# A JSON string (an unterminated one runs to the end of the line) or a bracket; linear time.
_STRING_OR_BRACKET = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"?|[\[\]{}]', re.DOTALL)
_SHOWN_CHARS = 64

T = TypeVar("T")


class _Missing(enum.Enum):
    TOKEN = enum.auto()


_REQUIRED = _Missing.TOKEN


@dataclass(frozen=True, slots=True)
class Request:
    """One validated JSON-RPC request; ``id`` is None for a notification (send no reply)."""

    id: int | str | None
    method: str
    params: dict[str, Any]


class ProtocolError(Exception):
    """A refused request: JSON-RPC ``code``, ``message``, ``id`` (None if unread), ``data``.

    ``message`` names what was wrong; ``data`` is machine-readable detail such as
    ``{"field": "params.speed"}``. A handler's error has no id: set ``error.id = request.id``.
    """

    def __init__(
        self,
        code: int,
        message: str,
        *,
        request_id: int | str | None = None,
        data: dict[str, Any] | None = None,
    ) -> None:
        # Positional args let default pickling rebuild it; the keywords ride in __dict__.
        super().__init__(code, message)
        self.code = code
        self.message = message
        self.id = request_id
        self.data = data

    def __str__(self) -> str:
        return self.message


def parse_request(line: bytes, methods: Collection[str]) -> Request:
    """Validate one received line (a trailing newline is not counted) as a call of ``methods``.

    Raises
    ------
    ProtocolError
        With the JSON-RPC code for what was wrong, and the request id once it was read.
    """
    body = line.removesuffix(b"\n")
    if len(body) > MAX_LINE_BYTES:
        raise ProtocolError(
            REQUEST_TOO_LARGE,
            f"request line is {len(body)} bytes; the limit is {MAX_LINE_BYTES} bytes",
            data={"limit": MAX_LINE_BYTES},
        )
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProtocolError(
            PARSE_ERROR, f"request is not valid UTF-8 (bad byte at offset {exc.start})"
        ) from None
    _check_depth(text)
    try:
        message = json.loads(
            text,
            object_pairs_hook=_object_without_duplicates,
            parse_constant=_refuse_constant,
            parse_float=_finite_float,
        )
    except json.JSONDecodeError as exc:
        raise ProtocolError(
            PARSE_ERROR, f"invalid JSON: {exc}", data={"position": exc.pos}
        ) from None
    except ValueError as exc:  # int() refuses numbers longer than sys.get_int_max_str_digits()
        raise ProtocolError(PARSE_ERROR, f"invalid JSON number: {exc}") from None
    return _request_from(message, methods)


def _check_depth(text: str) -> None:
    # json.loads recurses once per level, so a line of '[' would end in RecursionError.
    depth = 0
    for match in _STRING_OR_BRACKET.finditer(text):
        token = match.group()
        if token in ("[", "{"):
            depth += 1
            if depth > MAX_DEPTH:
                raise ProtocolError(
                    PARSE_ERROR,
                    f"JSON nested deeper than {MAX_DEPTH} levels (at char {match.start()})",
                    data={"position": match.start(), "limit": MAX_DEPTH},
                )
        elif token in ("]", "}"):
            depth -= 1


def _object_without_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    members = dict(pairs)
    if len(members) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise ProtocolError(PARSE_ERROR, f"duplicate key {_shown(key)} in a JSON object")
            seen.add(key)
    return members


def _refuse_constant(name: str) -> float:
    raise ProtocolError(PARSE_ERROR, f"{name} is not valid JSON; numbers must be finite")


def _finite_float(literal: str) -> float:
    value = float(literal)
    if not math.isfinite(value):
        raise ProtocolError(PARSE_ERROR, f"number {literal[:_SHOWN_CHARS]} overflows a float")
    return value


def _request_from(message: object, methods: Collection[str]) -> Request:
    if isinstance(message, list):
        raise ProtocolError(INVALID_REQUEST, "batches are not supported; send one request a line")
    if not isinstance(message, dict):
        raise ProtocolError(
            INVALID_REQUEST, f"a request must be a JSON object, got {_described(message)}"
        )
    request_id = message.get("id")
    if "id" in message and (isinstance(request_id, bool) or not isinstance(request_id, int | str)):
        raise ProtocolError(
            INVALID_REQUEST, f'"id" must be an integer or a string, got {_described(request_id)}'
        )
    version = message.get("jsonrpc", _REQUIRED)
    if version != "2.0":
        raise ProtocolError(
            INVALID_REQUEST,
            f'"jsonrpc" must be "2.0", got {_described(version)}',
            request_id=request_id,
        )
    method = message.get("method", _REQUIRED)
    if not isinstance(method, str):
        raise ProtocolError(
            INVALID_REQUEST,
            f'"method" must be a string, got {_described(method)}',
            request_id=request_id,
        )
    params = message.get("params", {})
    if not isinstance(params, dict):
        hint = "; only named params (an object) are supported" if isinstance(params, list) else ""
        raise ProtocolError(
            INVALID_PARAMS,
            f'"params" must be an object, got {_described(params)}{hint}',
            request_id=request_id,
        )
    if method not in methods:
        raise ProtocolError(
            METHOD_NOT_FOUND,
            f"unknown method {_shown(method)}; known methods: {', '.join(sorted(methods))}",
            request_id=request_id,
        )
    return Request(id=request_id, method=method, params=params)


def require_number(
    params: Mapping[str, Any],
    name: str,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    default: float | _Missing = _REQUIRED,
) -> float:
    """``params[name]`` as a finite float within ``[minimum, maximum]``; bools are refused.

    A missing parameter gives ``default`` (unchecked) or, without one, INVALID_PARAMS; so does
    any wrong value, with ``data={"field": "params.<name>"}``.
    """
    if name not in params:
        return _default_for(name, default)
    value = params[name]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _invalid(name, f"must be a number, got {_described(value)}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise _invalid(name, f"must be a finite number, got {_described(value)}")
    _check_range(name, number, minimum, maximum)
    return number


def require_int(
    params: Mapping[str, Any],
    name: str,
    *,
    minimum: int | None = None,
    maximum: int | None = None,
    default: int | _Missing = _REQUIRED,
) -> int:
    """``params[name]`` as an int within ``[minimum, maximum]``; bools and floats are refused."""
    if name not in params:
        return _default_for(name, default)
    value = params[name]
    if isinstance(value, bool) or not isinstance(value, int):
        raise _invalid(name, f"must be an integer, got {_described(value)}")
    _check_range(name, value, minimum, maximum)
    return value


def require_str(
    params: Mapping[str, Any],
    name: str,
    *,
    choices: Collection[str] | None = None,
    max_length: int | None = 256,
    default: str | _Missing = _REQUIRED,
) -> str:
    """``params[name]`` as a str of at most ``max_length`` characters, one of ``choices``."""
    if name not in params:
        return _default_for(name, default)
    value = params[name]
    if not isinstance(value, str):
        raise _invalid(name, f"must be a string, got {_described(value)}")
    if max_length is not None and len(value) > max_length:
        raise _invalid(name, f"must be at most {max_length} characters, got {len(value)}")
    if choices is not None and value not in choices:
        raise _invalid(name, f"must be one of {', '.join(sorted(choices))}, got {_shown(value)}")
    return value


def require_bool(
    params: Mapping[str, Any], name: str, *, default: bool | _Missing = _REQUIRED
) -> bool:
    """``params[name]`` as a bool; 0, 1 and strings are refused."""
    if name not in params:
        return _default_for(name, default)
    value = params[name]
    if not isinstance(value, bool):
        raise _invalid(name, f"must be true or false, got {_described(value)}")
    return value


def reject_unknown(params: Mapping[str, Any], allowed: Collection[str]) -> None:
    """Refuse, with INVALID_PARAMS naming it, any parameter not in ``allowed``."""
    unknown = sorted(set(params) - set(allowed))
    if unknown:
        names = ", ".join(_shown(name) for name in unknown)
        known = ", ".join(sorted(allowed)) or "none"
        raise ProtocolError(
            INVALID_PARAMS,
            f"unknown parameter {names}; allowed parameters: {known}",
            data={"field": f"params.{unknown[0]}"},
        )


def _default_for(name: str, default: T | _Missing) -> T:
    if isinstance(default, _Missing):
        raise _invalid(name, "is required")
    return default


def _check_range(name: str, value: float, minimum: float | None, maximum: float | None) -> None:
    if minimum is not None and value < minimum:
        raise _invalid(name, f"must be at least {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise _invalid(name, f"must be at most {maximum}, got {value}")


def _invalid(name: str, problem: str) -> ProtocolError:
    return ProtocolError(
        INVALID_PARAMS, f"parameter {_shown(name)} {problem}", data={"field": f"params.{name}"}
    )


def _shown(text: str) -> str:
    # Hostile names can be a megabyte long; the error reply quotes only the start.
    return repr(text) if len(text) <= _SHOWN_CHARS else repr(text[:_SHOWN_CHARS]) + "..."


def _described(value: object) -> str:
    if value is _REQUIRED:
        return "nothing"
    if value is None or isinstance(value, bool):
        return json.dumps(value)
    if isinstance(value, str):
        return f"the string {_shown(value)}"
    if isinstance(value, int | float):
        return f"the number {value}"
    return "an array" if isinstance(value, list) else "an object"


def reply_line(request_id: int | str | None, result: Any) -> bytes:
    """The success reply line; raises ValueError for NaN/infinity in ``result``."""
    return _line({"jsonrpc": "2.0", "id": request_id, "result": result})


def error_line(error: ProtocolError) -> bytes:
    """The error reply line for ``error`` (``"id": null`` when its id was not read)."""
    body: dict[str, Any] = {"code": error.code, "message": error.message}
    if error.data is not None:
        body["data"] = error.data
    return _line({"jsonrpc": "2.0", "id": error.id, "error": body})


def notification_line(method: str, params: dict[str, Any]) -> bytes:
    """A server-to-client stream event: a JSON-RPC notification (no id, no reply)."""
    return _line({"jsonrpc": "2.0", "method": method, "params": params})


def _line(message: dict[str, Any]) -> bytes:
    # ensure_ascii keeps lone surrogates (legal in JSON escapes) from breaking UTF-8 output.
    compact = json.dumps(message, separators=(",", ":"), allow_nan=False, ensure_ascii=True)
    return compact.encode("utf-8") + b"\n"
