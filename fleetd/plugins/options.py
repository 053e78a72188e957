"""Plugin options: the one check every built-in plugin runs on its ``[plugins.<name>]`` table."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from collections.abc import Iterable, Mapping


def checked_options(
    plugin: str, options: Mapping[str, Any] | None, valid: Iterable[str]
) -> dict[str, Any]:
    """A plugin's options as a plain dict, refusing keys it does not know.

    Raises
    ------
    ValueError
        ``"<plugin>: unknown option 'key'; valid options: a, b"`` for the first unknown key.
    """
    given = dict(options or {})
    names = sorted(valid)
    unknown = sorted(set(given) - set(names))
    if unknown:
        listing = ", ".join(names) if names else "none (it takes no options)"
        raise ValueError(f"{plugin}: unknown option {unknown[0]!r}; valid options: {listing}")
    return given
