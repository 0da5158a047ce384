"""Task-level commands as forms, and their parsed shape.

The vocabulary (interfaces.md)::

    (pick_up KIND COLOR)
    (put KIND COLOR on KIND COLOR)
    (put KIND COLOR on KIND COLOR and KIND COLOR)
    (put KIND COLOR into KIND COLOR)
    (put KIND COLOR on TABLE at X Y)

Parts print upper-case (the paper's notation) and match case-insensitively;
table coordinates are table-frame floats at 0.1 mm resolution.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from vrteach.lang.forms import Float, Form, Int, List, Symbol
from vrteach.lang.printer import to_text
from vrteach.teach.errors import ScriptError

Key = tuple[str, str]


@dataclass(frozen=True, slots=True)
class Command:
    """A parsed task-level command.

    ``relation`` is ``"pick_up"``, ``"on"`` (parts), ``"into"`` or ``"table"``.
    """

    relation: str
    part: Key
    targets: tuple[Key, ...] = ()
    xy: tuple[float, float] | None = None

    @property
    def is_put(self) -> bool:
        """Whether this is a ``put``."""
        return self.relation != "pick_up"

    def to_form(self) -> List:
        """The command as a form (upper-case parts)."""
        if self.relation == "pick_up":
            return command_form("pick_up", *_ref(self.part))
        items: list[str | float] = ["put", *_ref(self.part)]
        if self.relation == "into":
            items += ["into", *_ref(self.targets[0])]
        elif self.relation == "table":
            assert self.xy is not None
            items += ["on", "TABLE", "at", round(self.xy[0], 1), round(self.xy[1], 1)]
        else:
            items.append("on")
            for i, k in enumerate(self.targets):
                if i:
                    items.append("and")
                items += _ref(k)
        return command_form(*items)

    def to_text(self) -> str:
        """The command as text: ``(pick_up PEG GREEN)``."""
        return to_text(self.to_form())


def _ref(k: Key) -> list[str | float]:
    return [k[0].upper(), k[1].upper()]


def command_form(*items: str | float) -> List:
    """A command form from words and numbers (floats rounded to 0.1)."""
    out: list[Form] = []
    for item in items:
        if isinstance(item, str):
            out.append(Symbol(item))
        else:
            out.append(Float(round(float(item), 1) + 0.0))
    return List(tuple(out))


def _word(form: Form) -> str | None:
    return form.key if isinstance(form, Symbol) else None


def parse_command(form: Form) -> Command:
    """The :class:`Command` a form states; :class:`ScriptError` at its span otherwise."""

    def fail(message: str) -> ScriptError:
        return ScriptError(
            f"{message}: {to_text(form) if isinstance(form, List) else form!r}",
            form.span,
            code="teach/bad-command",
            hint="commands are (pick_up KIND COLOR), (put KIND COLOR on KIND COLOR "
            "[and KIND COLOR]), (put KIND COLOR into KIND COLOR), "
            "(put KIND COLOR on TABLE at X Y)",
        )

    if not isinstance(form, List) or not form.items:
        raise fail("not a command")
    items = form.items
    words = [_word(i) for i in items]
    head = words[0]
    if head == "pick_up":
        if len(items) != 3 or None in words[1:]:
            raise fail("pick_up takes a part: KIND COLOR")
        return Command("pick_up", (str(words[1]), str(words[2])))
    if head != "put" or len(items) < 6 or None in words[1:4]:
        raise fail("unknown command")
    part = (str(words[1]), str(words[2]))
    rel = words[3]
    rest = items[4:]
    if rel == "into":
        if len(rest) != 2 or None in words[4:]:
            raise fail("into takes a part: KIND COLOR")
        return Command("into", part, ((str(words[4]), str(words[5])),))
    if rel != "on":
        raise fail("expected 'on' or 'into' after the part")
    if words[4] == "table":
        if len(rest) != 4 or words[5] != "at":
            raise fail("a table placement is 'on TABLE at X Y'")
        nums = []
        for n in rest[2:]:
            if not isinstance(n, (Int, Float)):
                raise fail("table coordinates must be numbers")
            nums.append(float(n.value))
        return Command("table", part, (), (nums[0], nums[1]))
    rw = [_word(r) for r in rest]
    if len(rest) % 3 != 2 or None in rw or any(rw[j] != "and" for j in range(2, len(rw), 3)):
        raise fail("targets are KIND COLOR, several joined by 'and'")
    targets = [(str(rw[j]), str(rw[j + 1])) for j in range(0, len(rw), 3)]
    return Command("on", part, tuple(targets))


def texts(commands: Sequence[Form]) -> list[str]:
    """Each command as one line of text."""
    return [to_text(c) for c in commands]


def same_commands(
    recognised: Sequence[Form], expected: Sequence[Form], xy_tolerance: float = 0.0
) -> bool:
    """Whether two command lists are the same task: the same commands in the same order,
    table positions (``put X on TABLE at x y``) within ``xy_tolerance`` mm of each other.

    Since table placements keep the operator's position (no grid), a demonstration is
    recognised exactly when its table positions are where the operator put the parts,
    which is the script's position plus the operator's aiming error.
    """
    if len(recognised) != len(expected):
        return False
    for a, b in zip(recognised, expected, strict=True):
        try:
            ca, cb = parse_command(a), parse_command(b)
        except ScriptError:
            return False
        if ca.xy is None or cb.xy is None:
            if ca != cb:
                return False
            continue
        if (ca.relation, ca.part, ca.targets) != (cb.relation, cb.part, cb.targets):
            return False
        if math.hypot(ca.xy[0] - cb.xy[0], ca.xy[1] - cb.xy[1]) > xy_tolerance + 1e-9:
            return False
    return True
