"""The one base of every choice in the config (``env.kind``, ``reward.objective``, ``dynamics.inactive``, ...).

A member is a ``str`` whose ``str()``, ``format()`` (f-strings) and JSON are its value, so records, result.json,
the configuration key and the report's grouping write the plain value, as they did when the fields were strings.
OmegaConf checks a structured config's Enum field against the member names: every member's name is its value.
"""

from __future__ import annotations

from enum import Enum


class Choice(str, Enum):
    """A str-valued Enum that reads and writes as its value (Python 3.10's ``StrEnum`` is 3.11's)."""

    def __str__(self) -> str:
        return str(self.value)

    def __format__(self, spec: str) -> str:
        return format(str(self.value), spec)

    @classmethod
    def values(cls) -> tuple[str, ...]:
        """The allowed values, in definition order."""
        return tuple(str(m.value) for m in cls)


def unknown(key: str, value: object, choice: type[Choice]) -> str:
    """The one line of a value outside ``choice``: ``env.kind='magic' is unknown: choose one of auto, paper, ...``."""
    return f"{key}={value!r} is unknown: choose one of {', '.join(choice.values())}"
