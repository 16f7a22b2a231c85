"""Exceptions shared by every layer of humoc.

Every error raised because of what a user supplied is an :class:`InputError`: it names the
offending field (and the file, where there is one) and says how to fix it. The command line
turns it into a one-line message and exit status 2.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input from the user: a value, a file or a field that cannot be used.

    Args:
        field: name of the offending field or option (``"height"``, ``"--out"``, ...).
        problem: what is wrong with it.
        fix: what the user should do instead.
        source: the file the field came from, if any.
    """

    def __init__(self, field: str, problem: str, fix: str = "", source: str | None = None):
        self.field = field
        self.problem = problem
        self.fix = fix
        self.source = source
        where = f"{source}: " if source else ""
        message = f"{where}{field}: {problem}"
        if fix:
            message += f" ({fix})"
        super().__init__(message)
