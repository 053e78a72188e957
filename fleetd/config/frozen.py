"""FrozenMapping: the read-only, hashable, picklable mapping plugin option tables are kept in."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any


class FrozenMapping(Mapping[str, Any]):
    """An immutable ``str``-keyed mapping.

    Unlike ``types.MappingProxyType`` it can be hashed (so a frozen config stays hashable) and
    pickled (so a config can be sent to a worker process).

    Parameters
    ----------
    items : Mapping[str, Any], optional
        The contents, copied. Values should already be immutable; use :func:`freeze` to convert
        nested TOML tables and arrays.
    """

    __slots__ = ("_items",)

    def __init__(self, items: Mapping[str, Any] | None = None) -> None:
        self._items: dict[str, Any] = dict(items) if items is not None else {}

    def __getitem__(self, key: str) -> Any:
        return self._items[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __hash__(self) -> int:
        return hash(frozenset(self._items.items()))

    def __repr__(self) -> str:
        return f"FrozenMapping({self._items!r})"

    def __reduce__(self) -> tuple[object, ...]:
        return (FrozenMapping, (self._items,))


def freeze(value: Any) -> Any:
    """Return ``value`` with tables made FrozenMappings and arrays tuples, recursively."""
    if isinstance(value, Mapping):
        return FrozenMapping({str(key): freeze(item) for key, item in value.items()})
    if isinstance(value, list | tuple):
        return tuple(freeze(item) for item in value)
    return value


def thaw(value: Any) -> Any:
    """Inverse of :func:`freeze`: tables become dicts and tuples become lists, recursively."""
    if isinstance(value, Mapping):
        return {key: thaw(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [thaw(item) for item in value]
    return value
