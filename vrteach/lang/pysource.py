"""Generated Python source, kept safe: generated names and constants, never the user's text.

Compiled rules and methods (:mod:`vrteach.world.methodcode`) are Python
functions made from source text. A rule file is data, so its contents reach
that text only as

* identifiers the generator makes (:func:`identifier` checks each one),
* numbers written by :func:`literal` (ints, finite floats, booleans, ``None``),
* constants held in the function's globals under generated names
  (:meth:`Namespace.constant`): strings, symbols, forms, builtins;
* comments written with :func:`comment` (escaped by ``ascii``, on one line).

:func:`compile_function` checks the finished text token by token against
these rules before compiling it, and runs it with a globals dict that offers
no Python builtins but the few the generator uses, so a name that slipped
through still could not reach ``__import__`` or ``open``.
"""

from __future__ import annotations

import keyword
import math
import re
from collections.abc import Callable
from typing import Any

from vrteach.lang.errors import InternalError

__all__ = ["Namespace", "comment", "compile_function", "identifier", "literal"]

_IDENTIFIER = re.compile(r"[a-z][a-z0-9_]*\Z", re.ASCII)
_CONSTANT = re.compile(r"_[a-z]+[0-9]*\Z", re.ASCII)
_TEMPORARY = re.compile(r"[a-z][0-9]+\Z", re.ASCII)

ALLOWED_BUILTINS: dict[str, object] = {"type": type, "float": float, "Exception": Exception}
"""The only Python builtins generated code can name."""


def identifier(name: str) -> str:
    """``name`` when it is a plain generated identifier (lower case, no dunder); else a bug."""
    if not _IDENTIFIER.match(name) or keyword.iskeyword(name) or "__" in name:
        raise InternalError(f"not a generated identifier: {name!r}")
    return name


def literal(value: object) -> str:
    """Python source for an int, a finite float, a boolean or ``None``; else a bug."""
    kind = type(value)
    if value is None or kind is bool:
        return repr(value)
    if kind is int:
        text = repr(value)
        return f"({text})" if text.startswith("-") else text
    if kind is float and math.isfinite(value):  # type: ignore[arg-type]
        text = repr(value)
        return f"({text})" if text.startswith("-") else text
    raise InternalError(f"not a safe literal: {type(value).__name__}")


def comment(text: str) -> str:
    """A one-line comment showing ``text`` escaped (``ascii``: no newline can end it early)."""
    return "# " + ascii(text)[1:-1]


class Namespace:
    """The globals of one generated function: constants under generated names."""

    def __init__(self) -> None:
        self.values: dict[str, object] = {}
        self._names: dict[int, str] = {}
        self._keep: list[object] = []  # keeps ids stable while the namespace lives

    def constant(self, value: object, prefix: str = "k") -> str:
        """The generated name holding ``value`` (one name per object)."""
        known = self._names.get(id(value))
        if known is not None:
            return known
        name = f"_{identifier(prefix)}{len(self.values)}"
        self.values[name] = value
        self._names[id(value)] = name
        self._keep.append(value)
        return name

    def fixed(self, name: str, value: object) -> str:
        """Hold ``value`` under the generated name ``name`` (``_part``, ``_missing`` …)."""
        if not _CONSTANT.match(name):
            raise InternalError(f"not a generated constant name: {name!r}")
        self.values[name] = value
        return name


class SourceWriter:
    """What every generator of a function's source keeps: its namespace, its lines at an
    indent, numbered temporaries and the type known of each literal or constant."""

    def __init__(self, fixed: tuple[tuple[str, object], ...]) -> None:
        self.ns = Namespace()
        self.lines: list[str] = []
        self.indent = 1
        self.temps = 0
        self.known: dict[str, type] = {}
        for name, value in fixed:
            self.ns.fixed(name, value)

    def emit(self, line: str) -> None:
        """Add ``line`` at the current indent."""
        self.lines.append("    " * self.indent + line)

    def temp(self) -> str:
        """A new temporary's name."""
        self.temps += 1
        return f"v{self.temps}"


# The words of generated code: numbers as repr writes them (before names, so the
# exponent of 1e-05 is not read as a name), then names; operators and spaces lie between.
_WORD = re.compile(
    r"[0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?|\.[0-9]+(?:[eE][+-]?[0-9]+)?|([A-Za-z_][A-Za-z0-9_]*)"
)
# A comment runs to the next line break of any kind ``str.splitlines`` knows, a superset
# of Python's, so no comment can hide code from the scan.
_COMMENT = re.compile("#[^\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]*")


def _check_tokens(source: str, namespace: Namespace, names: frozenset[str]) -> None:
    """Every token is a keyword, an operator, a number, a comment or a generated name.

    A scan by regular expression, not :mod:`tokenize` (which cost most of a large
    ruleset's check): generated code holds no string, so a comment runs from any
    ``#`` to the line's end, and any quote or non-ASCII character outside comments
    is refused.
    """
    code = _COMMENT.sub("", source)
    if not code.isascii():
        raise InternalError("generated source holds a non-ASCII character")
    if "'" in code or '"' in code:
        raise InternalError("generated source holds a string literal")
    allowed = set(namespace.values) | set(ALLOWED_BUILTINS) | names
    for text in sorted(set(_WORD.findall(code))):
        known = text in allowed or keyword.iskeyword(text) or _TEMPORARY.match(text)
        if text and (not known or "__" in text):
            raise InternalError(f"generated source names {text!r}")


def compile_function(
    source: str, name: str, namespace: Namespace, names: frozenset[str] = frozenset()
) -> Callable[..., Any]:
    """Check ``source``, compile it and return its function ``name``.

    ``names`` are the fixed names the generator writes (its function, its
    parameters and locals, the attributes it reads); besides them and the
    namespace's, a name is a keyword, an allowed builtin or a temporary
    (a letter and digits: ``v12``).
    """
    _check_tokens(source, namespace, names | {name})
    code = compile(source, "<vrteach compiled>", "exec")
    scope: dict[str, Any] = {"__builtins__": dict(ALLOWED_BUILTINS)}
    scope.update(namespace.values)
    exec(code, scope)
    fn: Callable[..., Any] = scope[identifier(name)]
    return fn
