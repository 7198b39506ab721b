"""Registries: one name -> factory table per kind of component (Brax's ``register_environment``).

A new delay model, vehicle model or baseline is one class plus one ``register`` line; the
scenario's checks, the CLI's choices and the error messages all read the registry, so no list of
names is copied anywhere. A part with a compiled twin registers both forms here, in its one
``register`` line (``compiled=``); :meth:`Registry.resolve` picks the form a backend runs through
the one seam, :func:`~auv_formation_env.backend.pick`. Bottom layer: imports only
:mod:`.validation` and :mod:`.backend` (which imports no kernel).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Generic, TypeVar

from .backend import Forms, pick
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
        self._compiled: dict[str, object] = {}
        self._examples: dict[str, dict] = {}

    def register(self, name: str, factory: T, compiled: T | str | None = None,
                 example: dict | None = None) -> T:
        """Add ``factory`` under ``name``, with its compiled twin ``compiled`` (the object or a
        ``"module:attribute"`` path, imported only on the numba backend; None: the numpy form
        runs on both) and, for an entry that needs settings its defaults lack, the ``example``
        settings it runs with (the agreement tests run every entry with them). A name already
        taken is an error (no silent shadowing: unregister it first to replace it)."""
        if not isinstance(name, str) or not name:
            raise InputError(f"{self.what}: got name {name!r}; allowed: a non-empty string")
        if name in self._entries:
            raise InputError(f"{self.what}: {name!r} is registered already; allowed: a new name "
                             f"(registered: {', '.join(self._entries)})")
        self._entries[name] = factory
        if compiled is not None:
            self._compiled[name] = compiled
        if example is not None:
            self._examples[name] = dict(example)
        return factory

    def unregister(self, name: str) -> None:
        """Remove ``name`` (tests and plug-ins that replace an entry)."""
        self.get(name)
        del self._entries[name]
        self._compiled.pop(name, None)
        self._examples.pop(name, None)

    def example(self, name: str) -> dict:
        """The settings ``name`` was registered to run with (empty: its defaults do)."""
        self.get(name)
        return dict(self._examples.get(name, {}))

    def forms(self, name: str) -> Forms[T]:
        """Both forms of the entry ``name`` (its compiled one None where it has none)."""
        return Forms(self.get(name), self._compiled.get(name))

    def resolve(self, name: str, backend: str) -> T:
        """The form of ``name`` that ``backend`` runs (:func:`~.backend.pick`)."""
        return pick(self.forms(name), backend, f"{self.what} {name!r}")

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
