"""The one error type of scenario loading."""

from __future__ import annotations

import reprlib

_show_repr = reprlib.Repr()
_show_repr.maxstring = 60
_show_repr.maxother = 60
_show_repr.maxlist = _show_repr.maxtuple = _show_repr.maxdict = 8
_show_repr.maxlevel = 3


def show(value: object) -> str:
    """A short repr of a value for an error message (a huge or binary value stays one short line)."""
    return _show_repr.repr(value)


def _printable(text: str) -> str:
    # A key or value from the file may hold newlines or binary: escape them so every error is one line.
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class ConfigError(ValueError):
    """A scenario value is missing, of the wrong type or shape, or out of range.

    `key` is the dotted key (``arms.left.base.position[1]``), ``<file>`` for a file
    that cannot be read as YAML, ``<root>`` for a root that is not a mapping, or
    ``--set KEY`` for a bad override. ``str()`` is ``key: message``; `file`, when
    known, is the file the error is in, and `one_line()` adds it.
    """

    def __init__(self, key: str, message: str, file: str | None = None):
        key, message = _printable(str(key)), _printable(str(message))
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message
        self.file = file

    def __reduce__(self) -> tuple:  # picklable across processes despite the custom __init__
        return (type(self), (self.key, self.message, self.file))

    def in_file(self, file: str | None) -> ConfigError:
        """Record the file the error is in, unless already known; returns self for `raise`."""
        if self.file is None and file is not None:
            self.file = str(file)
        return self

    def one_line(self) -> str:
        """``FILE: key: message`` (FILE left out when unknown or when the message names it already)."""
        text = f"{self.key}: {self.message}"
        if self.file and self.file not in self.message:
            text = f"{_printable(self.file)}: {text}"
        return text
