"""Options given as strings or enum members, checked where they enter.

Every option of humoc with a fixed set of values is a :class:`enum.StrEnum`: its members are
strings (``Side.LEFT == "left"``), so a string still works wherever a member is expected and
``results.json`` holds the same text. :func:`choice` turns the value a user gave into a member
at the boundary (a settings dataclass, a public function) and refuses any other value with an
:class:`~humoc.errors.InputError` naming the option and the values allowed.
"""

from __future__ import annotations

from enum import StrEnum
from typing import TypeVar

from humoc.errors import InputError

Option = TypeVar("Option", bound=StrEnum)


def choice(
    kind: type[Option], value, field: str, source: str = "", also: tuple[str, ...] = ()
) -> Option | str:
    """``value`` (a member of ``kind`` or its string) as a member of ``kind``.

    Args:
        kind: the enum of the option.
        value: a member of ``kind`` or its value.
        field: the option's name, as the user wrote it (``"side"``, ``"--level"``).
        source: the file the value came from, if any.
        also: values accepted besides the members and returned unchanged (e.g. ``"all"``).

    Raises:
        InputError: naming ``field`` and the values allowed, if ``value`` is none of them.
    """
    if value in also and not isinstance(value, StrEnum):
        return value
    try:
        return kind(value)
    except ValueError:
        allowed = ", ".join(repr(str(m)) for m in (*kind, *also))
        raise InputError(field, f"unknown {value!r}", f"use one of {allowed}", source) from None
