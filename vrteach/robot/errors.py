"""Errors of the robot backends: every failure a user can meet at the arm.

All are :class:`RobotError` (a :class:`~vrteach.lang.errors.UserError`), with a
stable ``code`` under ``robot/``. Serial-port, OS and parsing exceptions are
translated into these at the module boundary that meets them.
"""

from __future__ import annotations

from collections.abc import Sequence

from vrteach.lang.errors import UserError
from vrteach.lang.span import Span


class RobotError(UserError):
    """Root of the robot package's user-facing errors."""


class CommandError(RobotError):
    """A command text or argument the RV-M1 would not accept (caught on the host)."""


class ReplyError(RobotError):
    """A reply line from the controller that does not have the expected format."""


class UnreachableError(RobotError):
    """A pose outside the arm's work envelope or past a joint limit."""


class LinkError(RobotError):
    """The serial link failed: port not opened, cut, timed out, or garbled replies.

    ``command`` is the command whose exchange failed (``None`` when the port
    could not be opened at all).
    """

    def __init__(
        self,
        message: str,
        *,
        command: str | None = None,
        code: str = "robot/link",
        hint: str | None = None,
    ) -> None:
        super().__init__(message, code=code, hint=hint)
        self.command = command


class ControllerError(RobotError):
    """The controller reported Error Mode I (1, hardware) or II (2, command/position).

    ``mode`` is the ``ER`` digit; ``command`` the command after which it was read.
    """

    def __init__(self, message: str, *, mode: int, command: str, hint: str | None = None) -> None:
        code = "robot/error-mode-1" if mode == 1 else "robot/error-mode-2"
        super().__init__(message, code=code, hint=hint)
        self.mode = mode
        self.command = command


class ForceLimitError(RobotError):
    """A force-torque reading left its ``mode`` range during a guarded motion."""

    def __init__(
        self,
        message: str,
        span: Span | None = None,
        *,
        command: str,
        axis: str,
        value: float,
        low: float,
        high: float,
        hint: str | None = None,
    ) -> None:
        super().__init__(message, span, code="robot/force-limit", hint=hint)
        self.command = command
        self.axis = axis
        self.value = value
        self.low = low
        self.high = high


class ProgramRejected(RobotError):
    """The whole-program check found violations; nothing was sent.

    ``violations`` lists one line per problem, each naming the command and its origin.
    """

    def __init__(self, violations: Sequence[str], span: Span | None = None) -> None:
        count = len(violations)
        head = f"program rejected: {count} violation{'s' if count != 1 else ''}, nothing was sent"
        super().__init__(
            head + "".join(f"\n  {v}" for v in violations),
            span,
            code="robot/rejected",
        )
        self.violations = list(violations)


class JournalError(RobotError):
    """A journal file that cannot be written, read or resumed from."""


class InterruptedRun(RobotError):
    """The run was stopped by the user (Ctrl-C); the journal is intact."""


class BackendError(RobotError):
    """An unknown URL scheme or a bad backend option."""
