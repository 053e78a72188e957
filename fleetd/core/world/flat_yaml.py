"""A strict parser for the flat ``key: value`` YAML that map files use (no PyYAML needed)."""

from __future__ import annotations

import re
from typing import Any

_KEY_LINE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\s*:(?:[ \t]+(.*))?$")
_INT = re.compile(r"[-+]?[0-9]+$")
_FLOAT = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?$")
_SAFE_PLAIN = re.compile(r"[A-Za-z0-9_./-][A-Za-z0-9_./ -]*[A-Za-z0-9_./-]$|[A-Za-z0-9_./-]$")


class FlatYamlError(ValueError):
    """The text is not flat YAML; the message names the source, the line and what was wrong."""


def _parse_double_quoted(text: str, where: str) -> str:
    """Parse a double-quoted scalar with the escapes ``\\\\``, ``\\"``, ``\\n`` and ``\\t``."""
    escapes = {"\\": "\\", '"': '"', "n": "\n", "t": "\t"}
    chars: list[str] = []
    index = 1
    while index < len(text):
        char = text[index]
        if char == "\\":
            escaped = text[index + 1 : index + 2]
            if escaped not in escapes:
                raise FlatYamlError(f"{where}: unsupported escape \\{escaped} in {text!r}")
            chars.append(escapes[escaped])
            index += 2
            continue
        if char == '"':
            if index != len(text) - 1:
                raise FlatYamlError(f"{where}: text after the closing quote in {text!r}")
            return "".join(chars)
        chars.append(char)
        index += 1
    raise FlatYamlError(f"{where}: unterminated double-quoted string {text!r}")


def _parse_scalar(text: str, where: str) -> Any:
    """Parse one flat-YAML scalar: quoted string, int, float, bool, null or plain string."""
    if not text:
        return None
    if text[0] == '"':
        return _parse_double_quoted(text, where)
    if text[0] == "'":
        if len(text) < 2 or not text.endswith("'") or "'" in text[1:-1].replace("''", ""):
            raise FlatYamlError(f"{where}: malformed single-quoted string {text!r}")
        return text[1:-1].replace("''", "'")
    if _INT.match(text):
        return int(text)
    if _FLOAT.match(text):
        return float(text)
    lowered = text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    if lowered in ("null", "~"):
        return None
    if text[0] in "[]{}&*!|>%@`,":
        raise FlatYamlError(f"{where}: unsupported YAML syntax {text!r}")
    return text


def _strip_comment(text: str) -> str:
    """Drop a ``#`` comment that starts the text or follows whitespace, outside quotes."""
    quote = ""
    for index, char in enumerate(text):
        if quote:
            if char == quote:
                quote = ""
        elif char in "\"'":
            quote = char
        elif char == "#" and (index == 0 or text[index - 1] in " \t"):
            return text[:index].rstrip()
    return text.rstrip()


def _split_list(body: str, where: str) -> list[str]:
    """Split the inside of ``[a, b, c]`` at commas outside quotes."""
    items: list[str] = []
    current: list[str] = []
    quote = ""
    for char in body:
        if quote:
            quote = "" if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char == ",":
            items.append("".join(current).strip())
            current = []
            continue
        elif char in "[]{}":
            raise FlatYamlError(f"{where}: nested collections are not supported in [{body}]")
        current.append(char)
    items.append("".join(current).strip())
    if items == [""]:
        return []
    if any(not item for item in items):
        raise FlatYamlError(f"{where}: empty item in list [{body}]")
    return items


def parse_flat_yaml(text: str, source: str) -> dict[str, Any]:
    """Parse the flat ``key: value`` YAML subset map files use.

    Accepted: ``#`` comments, blank lines, a leading ``---``, plain, single- and double-quoted
    scalars, ints, floats, ``true``/``false``, and one-line ``[a, b, c]`` lists of scalars.
    Rejected with :class:`FlatYamlError`: indentation (nested mappings, block lists), flow
    mappings, duplicate keys and lines that are not ``key: value``.

    Parameters
    ----------
    text : str
        The YAML document.
    source : str
        Name of the file, used in error messages.

    Returns
    -------
    dict
        Key to parsed value (``None`` for an empty value).
    """
    values: dict[str, Any] = {}
    for number, raw_line in enumerate(text.splitlines(), start=1):
        line = _strip_comment(raw_line)
        where = f"{source}: line {number}"
        if not line.strip() or (not values and line.strip() == "---") or line.strip() == "...":
            continue
        if line[0] in " \t":
            raise FlatYamlError(
                f"{where}: indented line {raw_line.strip()!r}; map YAML must be flat "
                "'key: value' lines"
            )
        match = _KEY_LINE.match(line)
        if match is None:
            raise FlatYamlError(f"{where}: expected 'key: value', got {raw_line.strip()!r}")
        key, value_text = match.group(1), (match.group(2) or "").strip()
        if key in values:
            raise FlatYamlError(f"{where}: duplicate key '{key}'")
        where = f"{source}: line {number}, key '{key}'"
        if value_text.startswith("["):
            if not value_text.endswith("]"):
                raise FlatYamlError(f"{where}: unterminated list {value_text!r}")
            values[key] = [
                _parse_scalar(item, where) for item in _split_list(value_text[1:-1], where)
            ]
        else:
            values[key] = _parse_scalar(value_text, where)
    return values


def format_scalar(value: str) -> str:
    """Return ``value`` as a flat-YAML scalar, double-quoted unless it reads back unchanged."""
    if _SAFE_PLAIN.match(value) and _parse_scalar(value, "") == value:
        return value
    return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
