"""Registries: one name -> factory table per kind of component (Brax's ``register_environment``).

A new delay model, vehicle model or baseline is one class plus one ``register`` line; the
scenario's checks, the CLI's choices and the error messages all read the registry, so no list of
names is copied anywhere. Bottom layer: imports nothing from the package.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Generic, TypeVar

from .validation import InputError

T = TypeVar("T")


class Registry(Generic[T]):
    """Names -> factories of one kind of component, in registration order.

    ``what`` names the kind in messages (``"delay.kind"``); ``protocol``, a
    ``runtime_checkable`` Protocol or None, is what every built component satisfies.
    """

    def __init__(self, what: str, protocol: type | None = None):
        self.what = what
        self.protocol = protocol
        self._entries: dict[str, T] = {}

    def register(self, name: str, factory: T) -> T:
        """Add ``factory`` under ``name``; a name already taken is an error (no silent shadowing:
        unregister it first to replace it)."""
        if not isinstance(name, str) or not name:
            raise InputError(f"{self.what}: got name {name!r}; allowed: a non-empty string")
        if name in self._entries:
            raise InputError(f"{self.what}: {name!r} is registered already; allowed: a new name "
                             f"(registered: {', '.join(self._entries)})")
        self._entries[name] = factory
        return factory

    def unregister(self, name: str) -> None:
        """Remove ``name`` (tests and plug-ins that replace an entry)."""
        self.get(name)
        del self._entries[name]

    def get(self, name: str) -> T:
        """The factory called ``name``; ``ValueError`` listing the registered names otherwise."""
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise InputError(f"{self.what}: got {name!r}; allowed: "
                             f"{', '.join(self._entries)}") from None

    def names(self) -> tuple[str, ...]:
        return tuple(self._entries)

    def items(self):
        return self._entries.items()

    def values(self):
        return self._entries.values()

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __getitem__(self, name: str) -> T:
        return self.get(name)

    def __repr__(self) -> str:
        return f"Registry({self.what!r}: {', '.join(self._entries)})"
