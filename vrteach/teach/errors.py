"""Errors of the teaching environment."""

from __future__ import annotations

from vrteach.lang.errors import UserError
from vrteach.lang.span import Span


class TeachError(UserError):
    """A problem with a demonstration: its glove stream, automaton, script or recogniser."""


class GloveError(TeachError):
    """A glove stream line that breaks the format (``line`` is 1-based, 0 for none)."""

    def __init__(
        self,
        message: str,
        span: Span | None = None,
        *,
        code: str = "glove/error",
        hint: str | None = None,
        line: int = 0,
    ) -> None:
        super().__init__(message, span, code=code, hint=hint)
        self.line = line


class AutomatonError(TeachError):
    """A ``defautomaton`` that is malformed, or a run that cannot go on."""


class ScriptError(TeachError):
    """A task script the scripted operator cannot perform."""
