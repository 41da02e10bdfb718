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


class StageNotAvailableError(SmockError):
    """A pipeline stage whose implementation is not part of this release."""


class ConvergenceError(SmockError):
    """A stage did not reach its tolerance."""


def suggest(name: str, options: list[str] | tuple[str, ...]) -> str:
    """Return ' Did you mean 'x'?' for the closest option, or ''."""
    import difflib

    close = difflib.get_close_matches(name, list(options), n=1, cutoff=0.6)
    return f" Did you mean '{close[0]}'?" if close else ""
