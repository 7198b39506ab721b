"""Named layouts of state and command vectors, so no code slices a state with magic indices."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..validation import InputError


@dataclass(frozen=True)
class Layout:
    """The names of a vector's entries, in order, with optional named groups of them.

    Attributes:
        fields: entry names, in storage order.
        groups: group name -> names of consecutive entries (e.g. ``"position": ("x", "y", "z")``).
        units: entry name -> unit string, for documentation and CSV headers.
    """

    fields: tuple[str, ...]
    groups: dict[str, tuple[str, ...]] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(set(self.fields)) != len(self.fields):
            raise InputError(f"fields: duplicate names in {self.fields}")
        for name, members in self.groups.items():
            idx = [self.index(m) for m in members]
            if idx != list(range(idx[0], idx[0] + len(idx))):
                raise InputError(f"groups[{name!r}]: members {members} are not consecutive")

    @property
    def size(self) -> int:
        return len(self.fields)

    def index(self, name: str) -> int:
        try:
            return self.fields.index(name)
        except ValueError:
            raise KeyError(f"{name!r} is not a field; known: {', '.join(self.fields)}") from None

    def slice(self, group: str) -> slice:
        """The slice of a named group (or of a single field)."""
        members = self.groups.get(group, (group,))
        start = self.index(members[0])
        return slice(start, start + len(members))

    def zeros(self, shape: tuple[int, ...] = ()) -> np.ndarray:
        return np.zeros((*shape, self.size))
