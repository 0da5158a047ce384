"""Forms: the immutable values the reader produces and the printer writes.

Every form carries a ``span`` that takes no part in equality or hashing, so
``read("(a b)") == read("( a  b )")``. A form stores its span compactly (its
source and one integer packing the offsets) and makes the :class:`Span` when
asked: a large rule file has a form per token, and a span object per token was
most of the memory a read took.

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

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import TypeAlias

from vrteach.lang.span import Source, Span

_LENGTH_BITS = 32
_LENGTH_MASK = (1 << _LENGTH_BITS) - 1
_new_span = tuple.__new__
_set = object.__setattr__


class Located:
    """The base of every form: where it came from, kept in two slots.

    ``_src`` is the :class:`Source` and ``_at`` packs the offsets as
    ``start << 32 | length``; a span that does not pack (no source, a negative
    length, 4 GiB or longer) is kept as it is in ``_at`` with ``_src`` ``None``.
    """

    __slots__ = ("_at", "_src")

    _src: Source | None
    _at: int | Span | None

    @property
    def span(self) -> Span | None:
        """The form's :class:`Span` (``None`` for forms built in code)."""
        at = self._at
        if at.__class__ is int:
            start = at >> _LENGTH_BITS
            return _new_span(Span, (self._src, start, start + (at & _LENGTH_MASK)))
        return at  # type: ignore[return-value]

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        """Pickled and copied as the constructor call, span included."""
        values = [getattr(self, f.name) for f in fields(self) if f.init]  # type: ignore[arg-type]
        return type(self), (*values, self.span)


def _locate(form: Located, span: Span | None) -> None:
    """Store ``span`` in ``form``'s two slots (see :class:`Located`)."""
    if span is not None and span.source is not None:
        start, length = span.start, span.end - span.start
        if start >= 0 and 0 <= length <= _LENGTH_MASK:
            _set(form, "_src", span.source)
            _set(form, "_at", start << _LENGTH_BITS | length)
            return
    _set(form, "_src", None)
    _set(form, "_at", span)


@dataclass(frozen=True, slots=True, init=False)
class Symbol(Located):
    """A bare word: ``pick_up``, ``PEG``, ``v+``, ``<=``."""

    name: str

    def __init__(self, name: str, span: Span | None = None) -> None:
        _set(self, "name", name)
        _locate(self, span)

    @property
    def key(self) -> str:
        """The case-folded name used for matching."""
        return self.name.lower()


@dataclass(frozen=True, slots=True, init=False)
class Var(Located):
    """A single-element variable ``?X`` (``name`` is ``X``)."""

    name: str

    def __init__(self, name: str, span: Span | None = None) -> None:
        _set(self, "name", name)
        _locate(self, span)


@dataclass(frozen=True, slots=True, init=False)
class SegVar(Located):
    """A segment variable ``$?X`` that matches zero or more elements."""

    name: str

    def __init__(self, name: str, span: Span | None = None) -> None:
        _set(self, "name", name)
        _locate(self, span)


@dataclass(frozen=True, slots=True, init=False)
class Int(Located):
    """An integer literal."""

    value: int

    def __init__(self, value: int, span: Span | None = None) -> None:
        _set(self, "value", value)
        _locate(self, span)


@dataclass(frozen=True, slots=True, init=False)
class Float(Located):
    """A finite floating-point literal."""

    value: float

    def __init__(self, value: float, span: Span | None = None) -> None:
        _set(self, "value", value)
        _locate(self, span)


@dataclass(frozen=True, slots=True, init=False)
class Str(Located):
    """A double-quoted string literal."""

    value: str

    def __init__(self, value: str, span: Span | None = None) -> None:
        _set(self, "value", value)
        _locate(self, span)


@dataclass(frozen=True, slots=True, init=False)
class Bool(Located):
    """``true`` or ``false``."""

    value: bool

    def __init__(self, value: bool, span: Span | None = None) -> None:
        _set(self, "value", value)
        _locate(self, span)


@dataclass(frozen=True, slots=True, init=False)
class Nil(Located):
    """``nil``: the empty value."""

    def __init__(self, span: Span | None = None) -> None:
        _locate(self, span)


@dataclass(frozen=True, slots=True, init=False)
class List(Located):
    """A parenthesised list ``(a b c)``."""

    items: tuple[Form, ...]
    words: bool = field(init=False, compare=False, hash=False, repr=False)
    """Whether there are items and every one is a :class:`Symbol` (a command as typed)."""

    def __init__(self, items: tuple[Form, ...], span: Span | None = None) -> None:
        _set(self, "items", items)
        # Known once, when read: the engine asks it of every command it expands.
        _set(self, "words", bool(items) and all(type(item) is Symbol for item in items))
        _locate(self, span)

    @property
    def head(self) -> Form | None:
        """The first item, or ``None`` for ``()``."""
        return self.items[0] if self.items else None

    @property
    def head_key(self) -> str | None:
        """The case-folded name of a symbol head, else ``None``."""
        head = self.items[0] if self.items else None
        return head.name.lower() if isinstance(head, Symbol) else None


@dataclass(frozen=True, slots=True, init=False)
class Send(Located):
    """A message send ``[receiver message arg…]``."""

    receiver: Form
    message: Form
    args: tuple[Form, ...]

    def __init__(
        self, receiver: Form, message: Form, args: tuple[Form, ...] = (), span: Span | None = None
    ) -> None:
        _set(self, "receiver", receiver)
        _set(self, "message", message)
        _set(self, "args", args)
        _locate(self, span)


Atom: TypeAlias = Symbol | Var | SegVar | Int | Float | Str | Bool | Nil
Form: TypeAlias = Atom | List | Send

FORM_TYPES: tuple[type, ...] = (Symbol, Var, SegVar, Int, Float, Str, Bool, Nil, List, Send)


# --- the reader's fast path ---------------------------------------------------------
# Slot setters taken from the classes themselves: a form per token is the reader's
# largest cost, and these skip both the frozen __setattr__ and any Span object.


def _setter(cls: type, name: str) -> Callable[[object, object], None]:
    setter: Callable[[object, object], None] = cls.__dict__[name].__set__
    return setter


_new = object.__new__
_put_src = _setter(Located, "_src")
_put_at = _setter(Located, "_at")
_put_symbol = _setter(Symbol, "name")
_put_var = _setter(Var, "name")
_put_items = _setter(List, "items")
_put_words = _setter(List, "words")
_put_receiver = _setter(Send, "receiver")
_put_message = _setter(Send, "message")
_put_args = _setter(Send, "args")


def symbol_at(name: str, source: Source, start: int, end: int) -> Symbol:
    """The symbol read at ``source.text[start:end]`` (equal to ``Symbol(name, span)``)."""
    if end - start > _LENGTH_MASK:
        return Symbol(name, Span(source, start, end))
    form: Symbol = _new(Symbol)
    _put_symbol(form, name)
    _put_src(form, source)
    _put_at(form, start << _LENGTH_BITS | (end - start))
    return form


def var_at(name: str, source: Source, start: int, end: int) -> Var:
    """The variable read at ``source.text[start:end]`` (equal to ``Var(name, span)``)."""
    if end - start > _LENGTH_MASK:
        return Var(name, Span(source, start, end))
    form: Var = _new(Var)
    _put_var(form, name)
    _put_src(form, source)
    _put_at(form, start << _LENGTH_BITS | (end - start))
    return form


def list_at(items: tuple[Form, ...], source: Source, start: int, end: int) -> List:
    """The list read at ``source.text[start:end]`` (equal to ``List(items, span)``)."""
    if end - start > _LENGTH_MASK:
        return List(items, Span(source, start, end))
    form: List = _new(List)
    _put_items(form, items)
    _put_words(form, bool(items) and all(type(item) is Symbol for item in items))
    _put_src(form, source)
    _put_at(form, start << _LENGTH_BITS | (end - start))
    return form


def send_at(items: list[Form], source: Source, start: int, end: int) -> Send:
    """The send read at ``source.text[start:end]`` from its items (two or more)."""
    if end - start > _LENGTH_MASK:
        return Send(items[0], items[1], tuple(items[2:]), Span(source, start, end))
    form: Send = _new(Send)
    _put_receiver(form, items[0])
    _put_message(form, items[1])
    _put_args(form, tuple(items[2:]))
    _put_src(form, source)
    _put_at(form, start << _LENGTH_BITS | (end - start))
    return form


def span_of(form: Form) -> Span | None:
    """The span of any form (``None`` for forms built in code)."""
    return form.span


def sym(name: str) -> Symbol:
    """A symbol built in code (no span)."""
    return Symbol(name)


def lst(*items: Form) -> List:
    """A list built in code (no span)."""
    return List(tuple(items))
