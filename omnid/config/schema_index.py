"""Index of the registered config sections: which dataclass and field serve each key."""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from omnid.config.values import field_default, has_default


@dataclass(frozen=True)
class KeyInfo:
    """One configuration key: ``section.name``, the dataclass serving it and its field."""

    section: str
    name: str
    cls: type
    field: dataclasses.Field[Any]

    @property
    def key(self) -> str:
        return f"{self.section}.{self.name}"

    @property
    def default(self) -> Any:
        return field_default(self.field)

    @property
    def is_string(self) -> bool:
        return isinstance(self.default, str)

    @property
    def unit(self) -> str:
        return str(self.field.metadata.get("unit", ""))

    @property
    def doc(self) -> str:
        return str(self.field.metadata.get("doc", ""))


class SchemaIndex:
    """Lookup of sections and keys, in registration order, with did-you-mean suggestions."""

    def __init__(self, sections: Sequence[tuple[str, type]]) -> None:
        self.keys: dict[str, KeyInfo] = {}
        self.classes: list[tuple[str, type]] = []
        self.sections: dict[str, list[KeyInfo]] = {}
        for section, cls in sections:
            if not dataclasses.is_dataclass(cls):
                raise TypeError(f"config section {section!r}: {cls!r} is not a dataclass")
            self.classes.append((section, cls))
            entries = self.sections.setdefault(section, [])
            for f in dataclasses.fields(cls):
                if not f.init:
                    continue
                info = KeyInfo(section, f.name, cls, f)
                if info.key in self.keys:
                    other = self.keys[info.key].cls.__name__
                    raise TypeError(
                        f"config key {info.key} is served by both {other} and {cls.__name__}"
                    )
                if not has_default(f):
                    raise TypeError(f"config key {info.key} ({cls.__name__}) has no default")
                self.keys[info.key] = info
                entries.append(info)

    def section_of(self, cls: type) -> str | None:
        """The section a registered dataclass serves, or None."""
        for section, registered in self.classes:
            if registered is cls:
                return section
        return None

    def suggest_section(self, name: str) -> str:
        """A ``; did you mean [x]?`` suffix (or a list of sections) for an unknown section."""
        close = difflib.get_close_matches(name, list(self.sections), n=1, cutoff=0.6)
        if close:
            return f"; did you mean [{close[0]}]?"
        return "; known sections: " + ", ".join(self.sections) if self.sections else ""

    def suggest_key(self, section: str, name: str) -> str:
        """A did-you-mean suffix for unknown key ``name`` in a known ``section``."""
        names = [k.name for k in self.sections.get(section, [])]
        close = difflib.get_close_matches(name, names, n=1, cutoff=0.6)
        if close:
            return f"; did you mean {section}.{close[0]}?"
        elsewhere = [k.key for k in self.keys.values() if k.name == name]
        if elsewhere:
            return f"; did you mean {elsewhere[0]}?"
        return f"; keys of [{section}]: " + ", ".join(names)
