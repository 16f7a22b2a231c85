"""Options given as strings or enum members, checked where they enter."""

from __future__ import annotations

from enum import StrEnum
from typing import TypeVar

from humoc.errors import InputError

Option = TypeVar("Option", bound=StrEnum)


def choice(kind: type[Option], value, field: str, source: str = "") -> Option:
    """``value`` (a member of ``kind`` or its string) as a member of ``kind``.

    Raises:
        InputError: naming ``field`` and the values allowed, if ``value`` is none of them.
    """
    try:
        return kind(value)
    except ValueError:
        allowed = ", ".join(repr(str(m)) for m in kind)
        raise InputError(field, f"unknown {value!r}", f"use one of {allowed}", source) from None
