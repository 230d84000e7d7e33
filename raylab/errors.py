"""Errors that reach the user as one line (the CLI prints them and exits with status 2)."""

from __future__ import annotations

__all__ = ["ConfigError", "UserError"]


class UserError(Exception):
    """Bad input from the user: printed as one line, exit status 2, nothing written."""


class ConfigError(UserError):
    """A config value is wrong.

    ``str(err)`` is one line: ``FILE: KEY.PATH = VALUE: reason``.

    Parameters
    ----------
    source : str
        The file (or other origin) the value came from.
    key_path : str
        Where in the document, e.g. ``objects[2].material.shininess``; empty for the whole file.
    value : object
        The offending value (shown with ``repr``, shortened).
    reason : str
        What is wrong and, where useful, what is allowed.
    """

    def __init__(self, source: str, key_path: str, value: object, reason: str):
        self.source = str(source)
        self.key_path = key_path
        self.value = value
        self.reason = reason
        super().__init__(self._line())

    def _line(self) -> str:
        shown = repr(self.value)
        if len(shown) > 80:
            shown = shown[:77] + "..."
        shown = shown.replace("\n", "\\n")
        where = f"{self.key_path} = {shown}: " if self.key_path else ""
        return f"{self.source}: {where}{self.reason}"
