"""Derivation trees: which rule rewrote which command, with what bindings, into what.

Every firing makes one :class:`Derivation`; its ``children`` are the child
derivations and the :class:`~vrteach.rules.program.Primitive` objects it
produced, in order. The tree prints for ``--explain`` and the REPL::

    (pick_up peg green)  <= pick_up  ?A=peg green  assembly.vrl:40:1
      (approach peg green)  <= approach  ?A=peg green  assembly.vrl:12:1
        MP 100.0,250.0,98.0,-90.0,0.0
      GO
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from vrteach.lang.errors import PrintError
from vrteach.lang.span import Span
from vrteach.lang.values import Value, format_value, value_to_json
from vrteach.rules.patterns import item_text, items_text
from vrteach.rules.program import Primitive
from vrteach.world.parts import Part

if TYPE_CHECKING:
    from vrteach.rules.compiler import Rule

__all__ = ["Derivation"]


class Derivation:
    """One rule firing: ``command`` (items, head first), ``rule``, ``bindings``, ``children``.

    ``span`` is the rule text; ``source`` is where the command came from (the
    ``into`` template of the parent rule, or the input command).
    """

    __slots__ = ("bindings", "children", "command", "parent", "rule", "source")

    def __init__(
        self,
        command: tuple[Value, ...],
        rule: Rule | None,
        bindings: dict[str, Value],
        parent: Derivation | None,
        source: Span | None,
    ) -> None:
        self.command = command
        self.rule = rule
        self.bindings = bindings
        self.children: list[Derivation | Primitive] = []
        self.parent = parent
        self.source = source

    @property
    def span(self) -> Span | None:
        """The span of the rule that fired."""
        return self.rule.span if self.rule is not None else None

    @property
    def rule_name(self) -> str | None:
        """The name of the rule that fired (``None`` for a command that is a primitive)."""
        return self.rule.name if self.rule is not None else None

    def command_text(self) -> str:
        """The command as text: ``(move_to pole red)``."""
        return items_text(self.command)

    def primitives(self) -> list[Primitive]:
        """Every primitive below this node, in program order."""
        out: list[Primitive] = []
        stack: list[Derivation | Primitive] = [self]
        while stack:
            node = stack.pop()
            if isinstance(node, Primitive):
                out.append(node)
            else:
                stack.extend(reversed(node.children))
        return out

    def path(self) -> list[Derivation]:
        """This node and its ancestors, outermost first."""
        out: list[Derivation] = []
        node: Derivation | None = self
        while node is not None:
            out.append(node)
            node = node.parent
        return out[::-1]

    def bindings_text(self) -> str:
        """``?A=pole red ?X=(vec 1.0 2.0)`` in the order the pattern bound them."""
        return " ".join(f"?{k}={_value_text(v)}" for k, v in self.bindings.items())

    def to_text(self, indent: int = 0) -> str:
        """The tree as indented text, one node a line."""
        lines: list[str] = []
        self._lines(indent, lines)
        return "\n".join(lines) + "\n"

    def _lines(self, depth: int, lines: list[str]) -> None:
        pad = "  " * depth
        head = f"{pad}{self.command_text()}"
        if self.rule is not None:
            head += f"  <= {self.rule.name}"
            binds = self.bindings_text()
            if binds:
                head += f"  {binds}"
            head += f"  {self.rule.location}"
        lines.append(head)
        for child in self.children:
            if isinstance(child, Primitive):
                lines.append(f"{pad}  {child.to_line()}")
            else:
                child._lines(depth + 1, lines)

    def to_json(self) -> dict[str, Any]:
        """The tree as JSON-ready mappings."""
        out: dict[str, Any] = {
            "command": self.command_text(),
            "rule": self.rule.name if self.rule is not None else None,
            "span": self.span.to_json() if self.span is not None else None,
            "bindings": {k: _value_text(v) for k, v in self.bindings.items()},
            "values": {k: _value_json(v) for k, v in self.bindings.items()},
            "children": [
                {"primitive": c.command(), "mode": c.mode.to_json() if c.mode else None}
                if isinstance(c, Primitive)
                else c.to_json()
                for c in self.children
            ],
        }
        return out


def _value_text(value: Value) -> str:
    return item_text(value)


def _part_json(value: object) -> object:
    if isinstance(value, Part):
        return {"part": value.name}
    return {"object": format_value(value)}  # type: ignore[arg-type]


def _value_json(value: Value) -> object:
    """A binding as a JSON value (numbers, lists…; a part as ``{"part": "peg green"}``);
    a value too large to write is its text, cut short, as ``{"text": …}``."""
    try:
        return value_to_json(value, 10_000, _part_json)
    except PrintError:
        return {"text": _value_text(value)}
