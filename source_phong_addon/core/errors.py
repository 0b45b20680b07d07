"""The one error type for bad input: every file the user gives us that we refuse raises a
``SourcePhongError`` (or a subclass) naming the file and, where known, the line and column.

Operators and batch commands catch ``SourcePhongError`` and list the file; anything else is a
programming error and surfaces as the bug it is.
"""

from __future__ import annotations


class SourcePhongError(ValueError):
    """Bad input: ``path[:line[:column]]: message``."""

    def __init__(self, message: str, path: str = "", line: int | None = None, column: int | None = None) -> None:
        self.path = path
        self.line = line
        self.column = column
        self.message = message
        super().__init__(self.location() + message if path else message)

    def location(self) -> str:
        """``path:line:column: `` as far as it is known."""
        parts = [self.path]
        if self.line is not None:
            parts.append(str(self.line))
            if self.column is not None:
                parts.append(str(self.column))
        return ":".join(parts) + ": "


class UnreadableFileError(SourcePhongError, OSError):
    """A file the user named that cannot be read. Still an ``OSError``, so callers that catch the
    operating system's error for a file keep working."""


class MissingFileError(UnreadableFileError, FileNotFoundError):
    """A file or folder the user named that does not exist (also a ``FileNotFoundError``)."""
