"""Exceptions for user mistakes.

Every error that a user can cause derives from :class:`SmockError` and carries a one-line message that
says what was wrong and how to fix it. The command line prints that line and exits with status 2; a
notebook shows it as is.
"""

from __future__ import annotations


class SmockError(ValueError):
    """A user-facing error with a one-line message."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(message.split()))


class PatternError(SmockError):
    """A unit or full smocking pattern is malformed or cannot be used."""


class ParameterError(SmockError):
    """A pipeline or stage parameter is unknown or out of range."""


class MeshError(SmockError):
    """A target mesh is unreadable or unsuitable."""


class NothingFitsError(MeshError):
    """No stitching line or lattice cell fits on the surface at the lines asked for (the Pipeline names a line
    count that covers it)."""


class StageNotAvailableError(SmockError):
    """A pipeline stage whose implementation is not part of this release."""


class ConvergenceError(SmockError):
    """A stage did not reach its tolerance."""


class LimitError(ParameterError):
    """A request above one of the size limits of :mod:`smocknb.limits` (it names the limit and the way around)."""


class OutputError(SmockError):
    """An output folder or file cannot be written safely (it exists with other files, holds the input, ...)."""


def clean_text(text: object, limit: int = 120) -> str:
    """``text`` as one printable line: control characters (newlines, escapes) become spaces, at most ``limit``
    characters. Use it wherever a user-given name reaches a file header or the terminal."""
    s = "".join(ch if ch.isprintable() else " " for ch in str(text))
    s = " ".join(s.split())
    return s if len(s) <= limit else s[: limit - 1] + "…"


def suggest(name: str, options: list[str] | tuple[str, ...]) -> str:
    """Return ' Did you mean 'x'?' for the closest option, or ''."""
    import difflib

    close = difflib.get_close_matches(name, list(options), n=1, cutoff=0.6)
    return f" Did you mean '{close[0]}'?" if close else ""
