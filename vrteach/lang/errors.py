"""The one exception tree of vrteach.

``VrteachError`` is the root. ``UserError`` and its children describe a
mistake in something a person wrote or asked for; they carry a ``Span`` and
render like a compiler's diagnostic::

    rules.vrl:3:5: unclosed '(': no ')' closes it before the end of the input
        (defrule move_to_pole
        ^

``InternalError`` is the other branch: it means vrteach itself is wrong.
"""

from __future__ import annotations

from collections.abc import Sequence

from vrteach.lang.span import Span


class VrteachError(Exception):
    """Root of every exception vrteach raises on purpose."""

    def render(self) -> str:
        """The message as a user should see it."""
        return str(self)


class UserError(VrteachError):
    """A mistake in input, with where it is and what to do about it.

    ``code`` is a stable identifier (``read/unclosed``, ``eval/unbound`` …)
    that documentation and tests refer to; ``hint`` says what to do;
    ``context`` lists enclosing places as ``(description, span)`` pairs,
    innermost first.

    Which text to use: ``str(error)`` is the one-line headline
    (``file:line:col: message``), for logs and one-line summaries;
    :meth:`render` is what to show a person — the headline, the source line
    with a caret, every ``context`` line (for ``rule/no-match`` these are the
    reasons each candidate rule did not apply) and the hint. :meth:`to_json`
    carries all of it as data.
    """

    kind = "error"

    def __init__(
        self,
        message: str,
        span: Span | None = None,
        *,
        code: str = "error",
        hint: str | None = None,
        context: Sequence[tuple[str, Span | None]] = (),
    ) -> None:
        super().__init__(message)
        self.message = message
        self.span = span
        self.code = code
        self.hint = hint
        self.context: list[tuple[str, Span | None]] = list(context)
        self.related: list[UserError] = []
        """More problems found with this one (the other mistakes of the same rule)."""

    def __str__(self) -> str:
        if self.span is None:
            return self.message
        return f"{self.span.location()}: {self.message}"

    def with_context(self, description: str, span: Span | None) -> UserError:
        """Add an enclosing place (outermost last) and return ``self``."""
        self.context.append((description, span))
        return self

    def render(self) -> str:
        """``file:line:col: message``, the line with a caret, then context and hint."""
        text = render_diagnostic(str(self), self.span, self.context, self.hint)
        return "\n".join([text, *(r.render() for r in self.related)])

    def to_json(self) -> dict[str, object]:
        """The error as a JSON-ready mapping (for ``--json`` output)."""
        out: dict[str, object] = {
            "error": self.code,
            "message": self.message,
            "span": self.span.to_json() if self.span is not None else None,
            "hint": self.hint,
            "context": [
                {"in": d, "span": s.to_json() if s is not None else None} for d, s in self.context
            ],
        }
        if self.related:
            out["related"] = [r.to_json() for r in self.related]
        return out


def render_diagnostic(
    headline: str,
    span: Span | None,
    context: Sequence[tuple[str, Span | None]] = (),
    hint: str | None = None,
) -> str:
    """A diagnostic as every vrteach tool prints it: the headline, the source line with a
    caret under ``span``, one ``in …`` line per enclosing place, and the hint."""
    lines = [headline]
    if span is not None:
        excerpt = span.excerpt()
        if excerpt:
            lines.append(excerpt)
    for description, where in context:
        at = f" at {where.location()}" if where is not None else ""
        lines.append(f"  in {description}{at}")
    if hint:
        lines.append(f"hint: {hint}")
    return "\n".join(lines)


class ReadError(UserError):
    """Text that cannot be read into forms."""


class PrintError(UserError):
    """A form that has no readable text (a NaN float, a symbol that reads as a number)."""


class EvalError(UserError):
    """An expression that cannot be evaluated."""


class LimitError(EvalError):
    """A configured bound (depth, steps, output size) was reached."""


class InternalError(VrteachError):
    """vrteach broke one of its own invariants: this is a bug, please report it."""

    def __str__(self) -> str:
        return f"internal error (this is a bug in vrteach, please report it): {self.args[0]}"
