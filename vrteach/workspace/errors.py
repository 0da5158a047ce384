"""Errors of the live teaching workspace."""

from __future__ import annotations

from vrteach.lang.errors import UserError


class WorkspaceError(UserError):
    """A workspace problem: a layout that does not load, a bad session folder, a failed run."""


class ProtocolError(WorkspaceError):
    """A client message the session cannot take; answered with an ``error`` message."""

    def __init__(
        self,
        message: str,
        *,
        code: str = "protocol/error",
        hint: str | None = None,
        in_reply_to: str | None = None,
    ) -> None:
        super().__init__(message, code=code, hint=hint)
        self.in_reply_to = in_reply_to
