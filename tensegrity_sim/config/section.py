"""The base of a scenario section: a declared settings class named after its table.

A section is a frozen dataclass of ``setting(default, spec)`` fields (the mechanism of the laws'
settings, ``controllers.laws.settings``): each key's type, default, range, unit and meaning is
declared once, ``from_mapping`` reads and validates the table (file, key, value and the allowed
range in every message), ``to_dict`` writes it back. On top of that a section has

* ``section``: its table's name, e.g. ``"sim"``;
* ``check(sections, where)``: the checks that involve several keys, of this section or of the
  sections read before it;
* ``omit_default``: the whole section is written to the resolved scenario only when it differs
  from its defaults (a key declared ``setting(..., omit_default=True)`` likewise), so that a
  section or key added later leaves the files and hashes of older scenarios as they were.

``tensegrity_sim.config.sections.SECTIONS`` lists the sections a scenario reads, in order.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from controllers.laws.settings import Settings

__all__ = ["Section"]


@dataclass(frozen=True)
class Section(Settings):
    """Base of the scenario's sections (module docstring)."""

    section: ClassVar[str] = ""
    """The table's name in a scenario file."""

    omit_default: ClassVar[bool] = False
    """Write the section only when it differs from its defaults."""

    def check(self, sections: Mapping[str, Section], where: str) -> None:
        """Checks between keys; raises ConfigError naming file, key, value and what is allowed.

        Args:
            sections: The sections read before this one, by name.
            where: The file, for messages.
        """

    def written(self) -> dict[str, Any] | None:
        """The table as written to the resolved scenario, or None when it is left out."""
        if self.omit_default and self == type(self)():
            return None
        return self.to_dict()
