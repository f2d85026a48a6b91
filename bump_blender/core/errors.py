"""The one error type of the core: a message tied to a place in a source file.

Every user-facing failure (syntax, unknown names, bad numbers, expression errors, limits, a
failing generator) is a :class:`UfoError`, so the command line and the Blender importer can show
``file:line:col: message`` and never a traceback.
"""

from __future__ import annotations


class UfoError(Exception):
    """An error in a UFO source, with its position when it is known.

    ``line`` and ``column`` are 1-based, like compilers print them.
    """

    def __init__(
        self,
        message: str,
        filename: str | None = None,
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.filename = filename
        self.line = line
        self.column = column

    def located(self, filename: str | None, line: int | None, column: int | None) -> UfoError:
        """Fill in the position if this error does not have one yet (returns self)."""
        if self.filename is None:
            self.filename = filename
        if self.line is None:
            self.line, self.column = line, column
        return self

    def __str__(self) -> str:
        where = self.filename or "<input>"
        if self.line is not None:
            where += f":{self.line}"
            if self.column is not None:
                where += f":{self.column}"
        return f"{where}: {self.message}"


class LimitError(UfoError):
    """A hostile size (array count, nesting depth, expansion product) passed a stated limit."""


class OptionError(ValueError):
    """An import option out of range (a ``ValueError``, as before), named as the user sees it
    (``Start Frame (frame_start) …``, :func:`.plan.options.option_error`): the operator reports
    it as an option, never as a place in the file; any other ``ValueError`` is a bug.
    ``option``: the option's name, where one is known."""

    def __init__(self, message: str, option: str | None = None) -> None:
        super().__init__(message)
        self.option = option
