"""Source texts and the spans that point into them."""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from typing import NamedTuple


@dataclass(frozen=True, eq=False)
class Source:
    """A named source text (a rule file, a REPL entry, a command-line argument).

    Spans keep a reference to their source so that an error can show the
    offending line long after the text was read.
    """

    name: str
    text: str
    _line_starts: list[int] = field(default_factory=list, repr=False, compare=False)

    def line(self, number: int) -> str:
        """Return line ``number`` (1-based) without its line ending; ``""`` past the end."""
        starts = self._starts()
        if number < 1 or number > len(starts):
            return ""
        start = starts[number - 1]
        end = starts[number] - 1 if number < len(starts) else len(self.text)
        return self.text[start:end].rstrip("\r")

    def offset(self, line: int, column: int) -> int:
        """The character offset of a 1-based (line, column)."""
        starts = self._starts()
        line = min(max(line, 1), len(starts))
        return min(starts[line - 1] + column - 1, len(self.text))

    def position(self, offset: int) -> tuple[int, int]:
        """Return the 1-based (line, column) of a character offset."""
        starts = self._starts()
        index = bisect.bisect_right(starts, offset) - 1
        return index + 1, offset - starts[index] + 1

    def _starts(self) -> list[int]:
        if not self._line_starts:
            starts = [0]
            find = self.text.find
            i = find("\n")
            while i >= 0:
                starts.append(i + 1)
                i = find("\n", i + 1)
            self._line_starts.extend(starts)
        return self._line_starts


EXCERPT_WIDTH = 240
"""The most characters of a source line an error excerpt shows (cut with ``…``)."""


class Span(NamedTuple):
    """Where a form came from: character offsets into its source.

    ``start``/``end`` are offsets (end exclusive); the 1-based ``line``,
    ``column``, ``end_line`` and ``end_column`` are computed from them on
    demand, ``end_column`` pointing just past the last character as Python's
    ``SyntaxError.end_offset`` does. A named tuple of three fields, because
    the reader makes one per token and that is the cheapest immutable record.
    """

    source: Source | None
    start: int
    end: int

    @classmethod
    def at(cls, source: Source, line: int, column: int, end_line: int, end_column: int) -> Span:
        """The span between two 1-based (line, column) positions of ``source``."""
        return cls(source, source.offset(line, column), source.offset(end_line, end_column))

    @property
    def line(self) -> int:
        """1-based line of the first character."""
        return self.source.position(self.start)[0] if self.source is not None else 0

    @property
    def column(self) -> int:
        """1-based column of the first character."""
        return self.source.position(self.start)[1] if self.source is not None else 0

    @property
    def end_line(self) -> int:
        """1-based line of the position just past the span."""
        return self.source.position(self.end)[0] if self.source is not None else 0

    @property
    def end_column(self) -> int:
        """1-based column just past the last character."""
        return self.source.position(self.end)[1] if self.source is not None else 0

    def text(self) -> str:
        """The source text the span covers."""
        return self.source.text[self.start : self.end] if self.source is not None else ""

    @property
    def file(self) -> str:
        """The source's name, or ``"<unknown>"`` for synthetic spans."""
        return self.source.name if self.source is not None else "<unknown>"

    def location(self) -> str:
        """``file:line:col``, the prefix of every rendered error."""
        return f"{self.file}:{self.line}:{self.column}"

    def to(self, other: Span) -> Span:
        """The span that covers this one and ``other``."""
        return Span(self.source, self.start, other.end)

    def to_json(self) -> dict[str, object]:
        """The span as a JSON-ready mapping."""
        return {
            "file": self.file,
            "line": self.line,
            "column": self.column,
            "end_line": self.end_line,
            "end_column": self.end_column,
        }

    def excerpt(self) -> str:
        """The source line with a caret under the span (``""`` when the text is unknown)."""
        if self.source is None:
            return ""
        text = self.source.line(self.line)
        if not text and self.line > 1 and self.column == 1:
            return ""
        expanded = text.expandtabs(1)
        start = max(self.column - 1, 0)
        if self.end_line == self.line:
            width = max(self.end_column - self.column, 1)
        else:
            width = max(len(expanded) - start, 1)
        if len(expanded) > EXCERPT_WIDTH:
            # A long line (a generated file, a huge literal) is shown around the span only.
            left = max(start - EXCERPT_WIDTH // 4, 0)
            right = left + EXCERPT_WIDTH
            shown = expanded[left:right]
            prefix = "…" if left else ""
            suffix = "…" if right < len(expanded) else ""
            start = start - left + len(prefix)
            width = min(width, EXCERPT_WIDTH - (start - len(prefix)))
            expanded = prefix + shown + suffix
        marker = " " * start + "^" + "~" * (max(width, 1) - 1)
        return f"    {expanded}\n    {marker}"


def span_of_offsets(source: Source, start: int, end: int) -> Span:
    """The span of ``source.text[start:end]`` (at least one character wide)."""
    return Span(source, start, max(end, start + 1) if start < len(source.text) else start)
