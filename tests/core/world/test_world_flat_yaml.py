"""The strict flat-YAML parser used for map files."""

from __future__ import annotations

import pytest

from fleetd.core.world.flat_yaml import FlatYamlError, format_scalar, parse_flat_yaml


def test_parses_a_map_server_yaml_with_comments_and_quotes() -> None:
    text = (
        "---\r\n"
        "# saved by map_saver\r\n"
        "image: 'my map #1.pgm'   # trailing comment\r\n"
        'note: "say \\"hi\\"\\tnow"\r\n'
        "mode: trinary\r\n"
        "resolution: 0.050000\r\n"
        "origin: [-3.2, -2.1e0, 0]\r\n"
        "negate: false\r\n"
        "occupied_thresh: .65\r\n"
        "count: -12\r\n"
        "empty:\r\n"
        "list: []\r\n"
        "\r\n"
    )
    values = parse_flat_yaml(text, "map.yaml")
    assert values == {
        "image": "my map #1.pgm",
        "note": 'say "hi"\tnow',
        "mode": "trinary",
        "resolution": 0.05,
        "origin": [-3.2, -2.1, 0],
        "negate": False,
        "occupied_thresh": 0.65,
        "count": -12,
        "empty": None,
        "list": [],
    }
    assert isinstance(values["origin"][2], int)


def test_a_hash_inside_a_plain_word_is_not_a_comment() -> None:
    assert parse_flat_yaml("image: map#2.pgm\n", "m.yaml") == {"image": "map#2.pgm"}


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("image: a.pgm\n  resolution: 1\n", "line 2"),
        ("origin:\n- 1\n", "line 2"),
        ("image: a.pgm\nimage: b.pgm\n", "duplicate key 'image'"),
        ("just some words\n", "expected 'key: value'"),
        ("origin:[1, 2, 3]\n", "expected 'key: value'"),
        ("origin: [1, 2, 3\n", "unterminated list"),
        ("origin: [1, [2], 3]\n", "nested"),
        ("origin: [1, , 3]\n", "empty item"),
        ('image: "a.pgm\n', "unterminated double-quoted"),
        ('image: "a" b\n', "after the closing quote"),
        ("image: 'a\n", "single-quoted"),
        ("image: {a: 1}\n", "unsupported YAML"),
        ('image: "a\\q"\n', "unsupported escape"),
    ],
)
def test_rejects_what_is_not_flat_yaml_naming_file_and_line(text: str, fragment: str) -> None:
    with pytest.raises(FlatYamlError) as caught:
        parse_flat_yaml(text, "/maps/bad.yaml")
    message = str(caught.value)
    assert "/maps/bad.yaml: line" in message
    assert fragment in message


@pytest.mark.parametrize("value", ["map.pgm", "my map.pgm", "true", "12", "a: b", "#x", 'q"uote'])
def test_format_scalar_round_trips(value: str) -> None:
    assert parse_flat_yaml(f"image: {format_scalar(value)}\n", "t.yaml") == {"image": value}
