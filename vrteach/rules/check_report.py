"""Findings of the static check and how a report of them prints.

A :class:`Finding` is one thing ``vrteach check`` has to say about a ruleset:
a stable ``code`` (``check/unexpandable-head`` …), a :class:`Severity`, a
message, the :class:`~vrteach.lang.span.Span` it is about, and optional
context and hint. A finding renders the way vrteach's errors do::

    rules.vrl:4:10: error: nothing expands 'approach' [check/unexpandable-head]
        ( into (approach ?A))
                ^~~~~~~~
      in rule move_to at rules.vrl:1:1
    hint: define a rule whose pattern starts with 'approach', or declare it with defprimitive

A :class:`Report` orders findings by file, position and code, so output is
the same on every run, and decides the exit status (1 when any error).
"""

from __future__ import annotations

import enum
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from vrteach.lang.errors import UserError, render_diagnostic
from vrteach.lang.span import Span


class Severity(enum.Enum):
    """How bad a finding is."""

    ERROR = "error"
    """The ruleset is wrong: expanding some command will fail (exit status 1)."""

    WARNING = "warning"
    """Probably a mistake, but every expansion that works today still works (exit 0)."""

    INFO = "info"
    """How the ruleset was put together (which rule replaced which); never a problem (exit 0)."""


@dataclass(frozen=True, slots=True)
class Finding:
    """One diagnostic of the static check."""

    code: str
    severity: Severity
    message: str
    span: Span | None = None
    hint: str | None = None
    context: tuple[tuple[str, Span | None], ...] = ()

    @classmethod
    def from_error(cls, error: UserError, severity: Severity = Severity.ERROR) -> Finding:
        """A finding that reports a read or compile error as it stands."""
        return cls(
            error.code,
            severity,
            error.message,
            error.span,
            error.hint,
            tuple(error.context),
        )

    def sort_key(self) -> tuple[str, int, int, str, str]:
        """File, offset, code and message: the report order."""
        if self.span is None:
            return ("", -1, -1, self.code, self.message)
        return (self.span.file, self.span.start, self.span.end, self.code, self.message)

    def location(self) -> str:
        """``file:line:col`` of the finding (``<ruleset>`` when it has no span)."""
        return self.span.location() if self.span is not None else "<ruleset>"

    def render(self) -> str:
        """``file:line:col: severity: message [code]``, the line with a caret, context, hint."""
        where = f"{self.span.location()}: " if self.span is not None else ""
        headline = f"{where}{self.severity.value}: {self.message} [{self.code}]"
        return render_diagnostic(headline, self.span, self.context, self.hint)

    def to_json(self) -> dict[str, Any]:
        """The finding as a JSON-ready mapping."""
        return {
            "code": self.code,
            "severity": self.severity.value,
            "message": self.message,
            "span": self.span.to_json() if self.span is not None else None,
            "hint": self.hint,
            "context": [
                {"in": d, "span": s.to_json() if s is not None else None} for d, s in self.context
            ],
        }


@dataclass(frozen=True, slots=True)
class Report:
    """The findings of one check run, in a deterministic order."""

    findings: tuple[Finding, ...] = ()
    files: tuple[str, ...] = field(default=())

    @classmethod
    def of(cls, findings: Iterable[Finding], files: Sequence[str] = ()) -> Report:
        """A report with ``findings`` sorted and exact duplicates dropped."""
        unique = {(f.sort_key(), f.severity.value): f for f in findings}
        ordered = sorted(unique.values(), key=Finding.sort_key)
        return cls(tuple(ordered), tuple(files))

    @property
    def errors(self) -> tuple[Finding, ...]:
        """The findings of severity error."""
        return tuple(f for f in self.findings if f.severity is Severity.ERROR)

    @property
    def warnings(self) -> tuple[Finding, ...]:
        """The findings of severity warning."""
        return tuple(f for f in self.findings if f.severity is Severity.WARNING)

    @property
    def infos(self) -> tuple[Finding, ...]:
        """The findings of severity info."""
        return tuple(f for f in self.findings if f.severity is Severity.INFO)

    @property
    def exit_status(self) -> int:
        """1 when there is an error, else 0."""
        return 1 if self.errors else 0

    def codes(self) -> list[str]:
        """The codes of the findings, in report order (handy in tests)."""
        return [f.code for f in self.findings]

    def summary(self) -> str:
        """``2 errors, 1 warning in 3 files`` (or ``no problems in 3 files``; ``, 1 note``)."""
        n_files = len(self.files)
        where = f" in {n_files} file{'s' if n_files != 1 else ''}"
        e, w, i = len(self.errors), len(self.warnings), len(self.infos)
        parts = []
        if e:
            parts.append(f"{e} error{'s' if e != 1 else ''}")
        if w:
            parts.append(f"{w} warning{'s' if w != 1 else ''}")
        if not parts:
            parts.append("no problems")
        if i:
            parts.append(f"{i} note{'s' if i != 1 else ''}")
        return ", ".join(parts) + where

    def render(self) -> str:
        """Every finding rendered, a blank line between them, then the summary line."""
        blocks = [f.render() for f in self.findings]
        blocks.append(self.summary())
        return "\n\n".join(blocks) + "\n"

    def to_json(self) -> dict[str, Any]:
        """``{"format": "vrteach-check/1", "files": […], "findings": […], "errors": n, …}``."""
        return {
            "format": "vrteach-check/1",
            "files": list(self.files),
            "errors": len(self.errors),
            "warnings": len(self.warnings),
            "findings": [f.to_json() for f in self.findings],
        }

    def dumps(self) -> str:
        """The JSON document as deterministic text."""
        return json.dumps(self.to_json(), indent=2, sort_keys=True) + "\n"
