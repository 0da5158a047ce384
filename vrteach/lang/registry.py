"""The tables of special forms and builtins, filled by decorators that state each shape.

A *special form* receives its argument forms unevaluated
(``fn(evaluator, form, env)``); a *builtin* receives evaluated values
(``fn(*values)``). Both declare their name, arity and a one-line syntax, and
builtins declare the type of each argument, so the evaluator rejects a
malformed call at its own span before the function runs. The same entries
are the source of the language reference (:func:`reference`,
``docs/language.md``).

Builtins report a failure by raising :class:`Fail`; the evaluator turns it
into an :class:`~vrteach.lang.errors.EvalError` at the span of the argument
it names (or of the whole call).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

from vrteach.lang.errors import InternalError
from vrteach.lang.forms import Symbol
from vrteach.lang.values import Vector, format_value

if TYPE_CHECKING:
    from vrteach.lang.evaluator import Environment, Evaluator
    from vrteach.lang.forms import List
    from vrteach.lang.values import Value


class ArgType(NamedTuple):
    """An argument type: its name in messages and the Python types it accepts."""

    name: str
    types: frozenset[type]


NUMBER = ArgType("a number", frozenset({int, float}))
INTEGER = ArgType("an integer", frozenset({int}))
STRING = ArgType("a string", frozenset({str}))
VECTOR = ArgType("a vector", frozenset({Vector}))
NUM_OR_VECTOR = ArgType("a number or a vector", frozenset({int, float, Vector}))
SEQUENCE = ArgType("a vector or a list", frozenset({Vector, tuple}))
SIZED = ArgType("a vector, a list or a string", frozenset({Vector, tuple, str}))
COMPARABLE = ArgType("a number", frozenset({int, float}))
ANY = ArgType("any value", frozenset())
"""Any value: no check."""


class Fail(Exception):
    """Raised by a builtin: ``arg`` is the 0-based argument to blame, ``None`` the call."""

    def __init__(
        self,
        message: str,
        *,
        code: str,
        arg: int | None = None,
        hint: str | None = None,
        bare: bool = False,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.code = code
        self.arg = arg
        self.hint = hint
        self.bare = bare  # the message stands alone, without the builtin's name


SpecialFn = Callable[["Evaluator", "List", "Environment"], "Value"]
BuiltinFn = Callable[..., "Value"]


@dataclass(frozen=True, slots=True)
class Special:
    """A special form: evaluates (some of) its argument forms itself."""

    name: str
    fn: SpecialFn
    min_args: int
    max_args: int | None
    syntax: str
    doc: str

    @property
    def max_count(self) -> int:
        """``max_args``, or a count no call reaches."""
        return _UNBOUNDED if self.max_args is None else self.max_args


_UNBOUNDED = 1 << 62


@dataclass(frozen=True, slots=True)
class Builtin:
    """A builtin function of evaluated arguments with declared types."""

    name: str
    fn: BuiltinFn
    min_args: int
    max_args: int | None
    types: tuple[ArgType | None, ...]
    rest: ArgType | None
    syntax: str
    doc: str
    declared: tuple[ArgType, ...]
    declared_rest: ArgType | None
    max_count: int  # max_args, or a count no call reaches: one comparison in the hot path
    uniform: frozenset[type] | None  # when every argument has this one type
    unchecked: bool  # when no argument is checked

    def arg_type(self, index: int) -> ArgType | None:
        """The declared type of argument ``index`` (0-based), ``None`` past the last."""
        if index < len(self.declared):
            return self.declared[index]
        return self.declared_rest if self.max_args is None or index < self.max_args else None


@dataclass(frozen=True, slots=True)
class Constant:
    """A symbol with a fixed value (``pi``), unless a binding shadows it."""

    name: str
    value: Value
    doc: str


def arity_text(min_args: int, max_args: int | None) -> str:
    """``"1 argument"``, ``"1 or 2 arguments"``, ``"at least 2 arguments"`` …"""

    def n(count: int) -> str:
        return f"{count} argument" + ("" if count == 1 else "s")

    if max_args is None:
        return f"at least {n(min_args)}" if min_args else "any number of arguments"
    if max_args == min_args:
        return n(min_args)
    if max_args == min_args + 1:
        return f"{min_args} or {n(max_args)}"
    return f"from {min_args} to {n(max_args)}"


class Registry:
    """Special forms, builtins and constants by lower-case name.

    :data:`CORE` holds the language's own; :meth:`extended` copies it so a
    host (the rule engine, a test) can add functions without changing the core.
    """

    def __init__(self) -> None:
        self.specials: dict[str, Special] = {}
        self.builtins: dict[str, Builtin] = {}
        self.constants: dict[str, Constant] = {}

    def _check_free(self, name: str) -> str:
        key = Symbol(name).key
        if key != name:
            raise InternalError(f"register {name!r} under its lower-case key")
        if key in self.specials or key in self.builtins or key in self.constants:
            raise InternalError(f"{name!r} is registered twice")
        return key

    def special(
        self, name: str, *, min_args: int, max_args: int | None, syntax: str, doc: str
    ) -> Callable[[SpecialFn], SpecialFn]:
        """Decorator: register a special form."""

        def register(fn: SpecialFn) -> SpecialFn:
            key = self._check_free(name)
            self.specials[key] = Special(name, fn, min_args, max_args, syntax, doc)
            return fn

        return register

    def builtin(
        self,
        name: str,
        *,
        args: tuple[ArgType, ...] = (),
        rest: ArgType | None = None,
        min_args: int | None = None,
        max_args: int | Any | None = ...,
        syntax: str,
        doc: str,
    ) -> Callable[[BuiltinFn], BuiltinFn]:
        """Decorator: register a builtin.

        ``args`` types the leading arguments; ``rest`` (when given) types
        any further ones. By default the arity is exactly ``len(args)``, or at
        least ``len(args)`` with ``rest``. :data:`ANY` accepts every value.
        """
        low = len(args) if min_args is None else min_args
        if max_args is ...:
            high: int | None = None if rest is not None else len(args)
        else:
            high = max_args

        # The evaluator skips the check where the type is None.
        checks = tuple(None if t is ANY else t for t in args)
        rest_check = None if rest is ANY else rest
        every = {*checks, rest_check} if rest is not None else set(checks)
        uniform = None
        if len(every) == 1 and None not in every:
            uniform = next(iter(every)).types  # type: ignore[union-attr]
        unchecked = every <= {None}

        def register(fn: BuiltinFn) -> BuiltinFn:
            key = self._check_free(name)
            self.builtins[key] = Builtin(
                name,
                fn,
                low,
                high,
                checks,
                rest_check,
                syntax,
                doc,
                args,
                rest,
                _UNBOUNDED if high is None else high,
                uniform,
                unchecked,
            )
            return fn

        return register

    def constant(self, name: str, value: Value, doc: str) -> None:
        """Register a constant symbol."""
        key = self._check_free(name)
        self.constants[key] = Constant(name, value, doc)

    def extended(self) -> Registry:
        """A copy that can be added to without touching this registry."""
        copy = Registry()
        copy.specials = dict(self.specials)
        copy.builtins = dict(self.builtins)
        copy.constants = dict(self.constants)
        return copy

    def names(self) -> list[str]:
        """Every registered name, sorted."""
        return sorted({*self.specials, *self.builtins, *self.constants})

    def __iter__(self) -> Iterator[Special | Builtin | Constant]:
        """Entries in the order the reference lists them: specials, builtins, constants."""
        yield from self.specials.values()
        yield from self.builtins.values()
        yield from self.constants.values()


CORE = Registry()
"""The language's own special forms, builtins and constants."""


@dataclass(frozen=True, slots=True)
class Entry:
    """One line of the language reference."""

    kind: str  # "special", "builtin" or "constant"
    name: str
    syntax: str
    arity: str
    doc: str


def reference(registry: Registry | None = None) -> list[Entry]:
    """The reference table of a registry (default: the core), in registration order."""
    table = registry if registry is not None else CORE
    out: list[Entry] = []
    for entry in table:
        if isinstance(entry, Special):
            out.append(
                Entry(
                    "special",
                    entry.name,
                    entry.syntax,
                    arity_text(entry.min_args, entry.max_args),
                    entry.doc,
                )
            )
        elif isinstance(entry, Builtin):
            out.append(
                Entry(
                    "builtin",
                    entry.name,
                    entry.syntax,
                    arity_text(entry.min_args, entry.max_args),
                    entry.doc,
                )
            )
        else:
            out.append(
                Entry("constant", entry.name, entry.name, format_value(entry.value), entry.doc)
            )
    return out


def reference_markdown(registry: Registry | None = None) -> str:
    """The reference as markdown tables (the generated part of ``docs/language.md``)."""
    sections = {"special": "Special forms", "builtin": "Builtins", "constant": "Constants"}
    rows = reference(registry)
    out: list[str] = []
    for kind, title in sections.items():
        chosen = [r for r in rows if r.kind == kind]
        if not chosen:
            continue
        second = "value" if kind == "constant" else "arguments"
        out.append(f"### {title}\n")
        out.append(f"| name | syntax | {second} | meaning |")
        out.append("|---|---|---|---|")
        for r in chosen:
            syntax = r.syntax.replace("|", "\\|")
            doc = r.doc.replace("|", "\\|")
            out.append(f"| `{r.name}` | `{syntax}` | {r.arity} | {doc} |")
        out.append("")
    return "\n".join(out)


def core() -> Registry:
    """The core registry (:data:`CORE`), with every special form and builtin loaded."""
    return CORE


# The core tables fill as the modules defining the entries load; loading them
# here means whoever imports CORE sees every entry.
from vrteach.lang import builtins as _builtins  # noqa: E402, F401
from vrteach.lang import specials as _specials  # noqa: E402, F401
