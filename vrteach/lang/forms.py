"""Forms: the immutable values the reader produces and the printer writes.

Every form carries a ``span`` that takes no part in equality or hashing, so
``read("(a b)") == read("( a  b )")``.

Case rules
----------
Symbols keep their spelling (``PEG`` stays ``PEG`` when printed), but they
*match* case-insensitively: ``Symbol.key`` is the case-folded name, and the
rule engine, the part registry and primitive look-up compare keys. So
``PEG GREEN`` and ``peg green`` name the same part, and ``(mp …)`` is the
primitive ``MP``. Variables are case-sensitive (``?A`` and ``?a`` differ),
as are strings. The literals ``true``, ``false`` and ``nil`` are lower-case.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TypeAlias

from vrteach.lang.span import Span


@dataclass(frozen=True, slots=True)
class Symbol:
    """A bare word: ``pick_up``, ``PEG``, ``v+``, ``<=``."""

    name: str
    span: Span | None = field(default=None, compare=False, hash=False, repr=False)

    @property
    def key(self) -> str:
        """The case-folded name used for matching."""
        return self.name.lower()


@dataclass(frozen=True, slots=True)
class Var:
    """A single-element variable ``?X`` (``name`` is ``X``)."""

    name: str
    span: Span | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True, slots=True)
class SegVar:
    """A segment variable ``$?X`` that matches zero or more elements."""

    name: str
    span: Span | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True, slots=True)
class Int:
    """An integer literal."""

    value: int
    span: Span | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True, slots=True)
class Float:
    """A finite floating-point literal."""

    value: float
    span: Span | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True, slots=True)
class Str:
    """A double-quoted string literal."""

    value: str
    span: Span | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True, slots=True)
class Bool:
    """``true`` or ``false``."""

    value: bool
    span: Span | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True, slots=True)
class Nil:
    """``nil``: the empty value."""

    span: Span | None = field(default=None, compare=False, hash=False, repr=False)


@dataclass(frozen=True, slots=True)
class List:
    """A parenthesised list ``(a b c)``."""

    items: tuple[Form, ...]
    span: Span | None = field(default=None, compare=False, hash=False, repr=False)
    words: bool = field(init=False, compare=False, hash=False, repr=False)
    """Whether there are items and every one is a :class:`Symbol` (a command as typed)."""

    def __post_init__(self) -> None:
        # Known once, when read: the engine asks it of every command it expands.
        words = bool(self.items) and all(type(item) is Symbol for item in self.items)
        object.__setattr__(self, "words", words)

    @property
    def head(self) -> Form | None:
        """The first item, or ``None`` for ``()``."""
        return self.items[0] if self.items else None

    @property
    def head_key(self) -> str | None:
        """The case-folded name of a symbol head, else ``None``."""
        head = self.items[0] if self.items else None
        return head.name.lower() if isinstance(head, Symbol) else None


@dataclass(frozen=True, slots=True)
class Send:
    """A message send ``[receiver message arg…]``."""

    receiver: Form
    message: Form
    args: tuple[Form, ...] = ()
    span: Span | None = field(default=None, compare=False, hash=False, repr=False)


Atom: TypeAlias = Symbol | Var | SegVar | Int | Float | Str | Bool | Nil
Form: TypeAlias = Atom | List | Send

FORM_TYPES: tuple[type, ...] = (Symbol, Var, SegVar, Int, Float, Str, Bool, Nil, List, Send)


def span_of(form: Form) -> Span | None:
    """The span of any form (``None`` for forms built in code)."""
    return form.span


def sym(name: str) -> Symbol:
    """A symbol built in code (no span)."""
    return Symbol(name)


def lst(*items: Form) -> List:
    """A list built in code (no span)."""
    return List(tuple(items))
