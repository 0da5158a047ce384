"""Errors of the task environment: calibration, localisation, binding and planning.

Every one is a :class:`~vrteach.lang.errors.UserError` with a stable ``code``
(``task/...``, ``locate/...``, ``bind/...``, ``plan/...``). A localisation
error carries the debug overlay (masks, blobs, labels) so a caller can save
it next to the message.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from vrteach.lang.errors import UserError
from vrteach.lang.span import Span


class TaskError(UserError):
    """Root of the task environment's user-facing errors."""


class CalibrationError(TaskError):
    """A camera calibration that cannot be built, read or used."""


class LocateError(TaskError):
    """The parts could not be located in a camera image.

    ``overlay`` is the BGR debug picture (the image with each colour's mask,
    the blobs found and their labels); ``problems`` lists one line per part
    in trouble.
    """

    def __init__(
        self,
        message: str,
        span: Span | None = None,
        *,
        code: str = "locate/failed",
        hint: str | None = None,
        context: Sequence[tuple[str, Span | None]] = (),
        overlay: npt.NDArray[np.uint8] | None = None,
        problems: Sequence[str] = (),
    ) -> None:
        super().__init__(message, span, code=code, hint=hint, context=context)
        self.overlay = overlay
        self.problems = list(problems)


class BindError(TaskError):
    """Commands that cannot be bound to the parts of the task environment."""


class PlanError(TaskError):
    """An operation sequence that cannot be planned (bad commands, a cycle, a static blocker)."""
