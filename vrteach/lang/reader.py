"""The reader: text to forms, with exact spans and compiler-grade errors.

The grammar (``grammar/vrteach.lark``) is the one definition of the syntax and
is loaded once by lark. Two parsers read it:

* :func:`read_source_lark` — lark's LALR parser with positions, building forms
  inline while it parses (no tree). It is the reference.
* :func:`read_source` — the default, a single-pass scanner whose token
  patterns are taken from lark's compiled terminals and whose tree building
  is a bracket stack. The grammar is a plain s-expression grammar, so this is
  exactly the LALR automaton specialised by hand; it reads about five times
  as fast as lark's pure-Python LALR loop (``benchmarks/bench_lang.py``:
  about 1.7 against 0.3 MB/s on a generated rule file). The test-suite
  checks that both give identical forms, spans and errors on generated and
  mangled texts.

Lark's exceptions never leave this module: on any failure the text is
scanned again by :func:`_diagnose`, which names the first real problem (an
unclosed bracket at its *opening* position, a stray or mismatched closer, a
bad token, an unterminated string, an empty send) as a :class:`ReadError`.
"""

from __future__ import annotations

import re
import threading
from collections.abc import Iterator, Sequence
from functools import cache
from pathlib import Path
from sys import intern
from typing import Any, cast

from lark import Lark, Token, Transformer, UnexpectedInput

from vrteach.lang.collector import paused
from vrteach.lang.errors import InternalError, ReadError
from vrteach.lang.forms import (
    Bool,
    Float,
    Form,
    Int,
    List,
    Nil,
    SegVar,
    Send,
    Str,
    Symbol,
    Var,
    list_at,
    send_at,
    symbol_at,
    var_at,
)
from vrteach.lang.span import Source, Span, span_of_offsets
from vrteach.resources import grammar_path

_INT = re.compile(r"[+-]?[0-9]+\Z")
_FLOAT = re.compile(
    r"[+-]?(?:[0-9]+\.[0-9]*(?:[eE][+-]?[0-9]+)?|\.[0-9]+(?:[eE][+-]?[0-9]+)?|[0-9]+[eE][+-]?[0-9]+)\Z"
)
# How the grammar's NUMBER terminal starts: such a word is a number or an error.
_NUMBERISH = re.compile(r"[+-]?\.?[0-9]")
_VAR_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*\Z")
_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", '"': '"', "\\": "\\"}
_HEX = frozenset("0123456789abcdefABCDEF")
_LITERALS: dict[str, type[Bool] | type[Nil]] = {"true": Bool, "false": Bool, "nil": Nil}
_CLOSER = {"(": ")", "[": "]"}

MAX_NESTING = 100
"""The deepest nesting of lists and sends the reader accepts (``read/too-deep``).

Every later stage (checker, compiler, evaluator, printers) walks forms
recursively; bounding the nesting here keeps each of them far below Python's
own recursion limit, even when called from deep inside a caller's stack."""

MAX_INT_DIGITS = 4300
"""The most digits an integer literal may have (``read/number-range``): Python's own bound
on converting text to integers."""


def _span(source: Source, token: Token) -> Span:
    return Span(source, token.start_pos or 0, token.end_pos or 0)


class _Builder(Transformer[Token, Any]):
    """Builds forms while lark parses; one instance per read call (holds the source)."""

    def __init__(self, source: Source) -> None:
        super().__init__()
        self.source = source

    def start(self, items: list[Form]) -> list[Form]:
        return items

    def list(self, items: Sequence[Any]) -> List:
        span = Span(self.source, items[0].start_pos, items[-1].end_pos)
        return List(tuple(items[1:-1]), span)

    def send(self, items: Sequence[Any]) -> Send:
        span = Span(self.source, items[0].start_pos, items[-1].end_pos)
        body: Sequence[Form] = items[1:-1]
        if len(body) < 2:
            what = "an empty send '[]'" if not body else "a send with no message"
            raise ReadError(
                f"{what}: a send is [receiver message argument…]",
                span,
                code="read/empty-send",
                hint="write the receiver and the message, e.g. [?A position-get]",
            )
        return Send(body[0], body[1], tuple(body[2:]), span)

    def number(self, items: Sequence[Token]) -> Int | Float:
        return _number(str(items[0]), _span(self.source, items[0]))

    def variable(self, items: Sequence[Token]) -> Var | SegVar:
        return _variable(str(items[0]), _span(self.source, items[0]))

    def string(self, items: Sequence[Token]) -> Str:
        return _string(str(items[0]), _span(self.source, items[0]))

    def symbol(self, items: Sequence[Token]) -> Form:
        return _symbol(str(items[0]), _span(self.source, items[0]))


def _number(text: str, span: Span) -> Int | Float:
    if _INT.match(text):
        if len(text) - (text[0] in "+-") <= MAX_INT_DIGITS:
            return Int(int(text), span)
        raise ReadError(
            f"integer literal of {len(text.lstrip('+-'))} digits: {_shorten(text)}",
            span,
            code="read/number-range",
            hint=f"an integer literal has at most {MAX_INT_DIGITS} digits (and the arithmetic "
            "keeps integers within ±2**63); write a float such as 1e30 for a large magnitude",
        )
    if _FLOAT.match(text):
        number = float(text)
        if number in (_INF, -_INF):
            raise ReadError(
                f"float literal out of range: {_shorten(text)} is too large for a float",
                span,
                code="read/number-range",
                hint="floats lie within about ±1.8e308",
            )
        return Float(number, span)
    raise ReadError(
        f"bad number {text!r}",
        span,
        code="read/bad-number",
        hint="numbers look like 12, -3, 0.5, 1e-3; a symbol cannot start with a digit",
    )


_INF = float("inf")


def _shorten(text: str) -> str:
    return text if len(text) <= 24 else f"{text[:12]}…{text[-6:]} ({len(text)} characters)"


def _variable(text: str, span: Span) -> Var | SegVar:
    segment = text.startswith("$")
    name = text[2:] if segment else text[1:]
    if not segment and _VAR_NAME.match(name):
        return Var(name, span)
    if segment and text.startswith("$?") and _VAR_NAME.match(name):
        return SegVar(name, span)
    raise ReadError(
        f"bad variable {text!r}",
        span,
        code="read/bad-variable",
        hint="a variable is ?x or $?rest: '?' (or '$?') then a letter or '_', "
        "then letters, digits, '_' or '-'",
    )


def _string(token: str, span: Span) -> Str:
    raw = token[1:-1]
    if "\\" not in raw:
        return Str(raw, span)
    out: list[str] = []
    i = 0
    while i < len(raw):
        ch = raw[i]
        if ch == "\\":
            nxt = raw[i + 1]
            if nxt == "u":
                digits = raw[i + 2 : i + 6]
                if len(digits) == 4 and all(c in _HEX for c in digits):
                    code = int(digits, 16)
                    if not 0xD800 <= code <= 0xDFFF:
                        out.append(chr(code))
                        i += 6
                        continue
                at = span.start + 1 + i
                raise ReadError(
                    f"bad escape '\\u{digits}' in a string: write \\u and four hex digits",
                    Span(span.source, at, at + 2 + len(digits)),
                    code="read/bad-escape",
                    hint="e.g. \\u00e9 for é; surrogates (D800–DFFF) are not characters",
                )
            if nxt not in _ESCAPES:
                at = span.start + 1 + i
                raise ReadError(
                    f"unknown escape '\\{nxt}' in a string",
                    Span(span.source, at, at + 2),
                    code="read/bad-escape",
                    hint='the escapes are \\n \\t \\r \\" \\\\ and \\uXXXX',
                )
            out.append(_ESCAPES[nxt])
            i += 2
        else:
            out.append(ch)
            i += 1
    return Str("".join(out), span)


def _symbol(text: str, span: Span) -> Form:
    literal = _LITERALS.get(text)
    if literal is Nil:
        return Nil(span)
    if literal is Bool:
        return Bool(text == "true", span)
    return Symbol(intern(text), span)


_NO_SOURCE = Source("<none>", "")
_BUILDER = _Builder(_NO_SOURCE)
_LOCK = threading.Lock()


@cache
def _parser() -> Lark:
    # Forms are built inline while parsing (no tree): lark calls the builder's
    # methods as rules reduce. The builder holds the current source, so reads
    # are serialised by _LOCK.
    return Lark(
        grammar_path().read_text(encoding="utf-8"),
        parser="lalr",
        lexer="contextual",
        transformer=_BUILDER,
        propagate_positions=False,
        maybe_placeholders=False,
    )


def read(text: str, name: str = "<string>") -> list[Form]:
    """Read every form in ``text``; ``name`` is the file name errors show."""
    source = Source(name, text)
    return read_source(source)


def read_source_lark(source: Source) -> list[Form]:
    """Read a :class:`Source` with lark's LALR parser (the reference reader)."""
    parser = _parser()
    with _LOCK:
        _BUILDER.source = source
        try:
            forms = cast("list[Form]", parser.parse(source.text))
            deep = _diagnose(source, None)
            if deep.code == "read/too-deep":
                raise deep
        except ReadError:
            raise
        except UnexpectedInput as exc:
            raise _diagnose(source, getattr(exc, "pos_in_stream", None)) from None
        finally:
            _BUILDER.source = _NO_SOURCE
    return forms


def _too_deep(source: Source, opened: Sequence[int]) -> ReadError:
    """The error for the bracket that opens level ``MAX_NESTING + 1`` (``opened``: offsets)."""
    at = opened[MAX_NESTING]
    return ReadError(
        f"nesting too deep: this bracket opens level {MAX_NESTING + 1}, and the reader "
        f"accepts at most {MAX_NESTING} levels of lists and sends",
        span_of_offsets(source, at, at + 1),
        code="read/too-deep",
        hint="flatten the form: name an intermediate value with let or setq",
        context=[("the outermost form", span_of_offsets(source, opened[0], opened[0] + 1))],
    )


@cache
def _scanner() -> re.Pattern[str]:
    """The token scanner, built from lark's compiled terminals.

    Each match is the whitespace before one token and the token, in one of
    the numbered groups below; a word is classified by the grammar's own
    NUMBER, VARIABLE and SYMBOL patterns (followed by a delimiter), so the
    grammar file stays the one definition and the classifying runs in C.
    """
    terminals = {t.name: t.pattern.to_regexp() for t in _parser().terminals}
    for name in ("STRING", "SYMBOL", "NUMBER", "VARIABLE", "COMMENT"):
        if name not in terminals:
            raise InternalError(f"grammar lacks the terminal {name}")
    end = r"(?=[\s()\[\];\"]|\Z)"
    return re.compile(
        r"[ \t\f\r\n]*(?:"
        rf"({terminals['NUMBER']}){end}"  # 1 number: before symbols, which may start with - or .
        r"|(\()|(\))|(\[)|(\])"  # 2-5 brackets
        rf"|({terminals['SYMBOL']}){end}"  # 6 symbol
        rf"|({terminals['VARIABLE']}){end}"  # 7 variable
        rf"|({terminals['STRING']})"  # 8 string
        rf"|({terminals['COMMENT']})"  # 9 comment
        r"|([^ \t\f\r\n]))",  # 10 anything else (odd whitespace such as NBSP too)
        re.DOTALL,
    )


def read_source(source: Source) -> list[Form]:
    """Read every form of a :class:`Source` (the fast scanner; see the module doc)."""
    # Forms are acyclic, so the cyclic garbage collector has nothing to find
    # while they are built; pausing it halves the time of a large read.
    with paused():
        return _scan(source)


def _scan(source: Source) -> list[Form]:
    text = source.text
    top: list[Form] = []
    items = top
    # Each open bracket pushes (items of the parent, bracket, offset).
    stack: list[tuple[list[Form], int, int]] = []
    literals = _LITERALS
    var_name = _VAR_NAME.match
    try:
        for match in _scanner().finditer(text):
            group = match.lastindex
            if group == 6:
                value = match.group(6)
                if value in literals:
                    items.append(_symbol(value, Span(source, *match.span(6))))
                else:
                    # Interned: a command's words are looked up by the engine and the world,
                    # and equal keys that are one object compare without reading them.
                    items.append(symbol_at(intern(value), source, *match.span(6)))
            elif group == 2 or group == 4:
                stack.append((items, group, match.start(group)))
                items = []
                if len(stack) > MAX_NESTING:
                    raise _too_deep(source, [at for _, _, at in stack])
            elif group == 3 or group == 5:
                end = match.end(group)
                if not stack:
                    raise _diagnose(source, end - 1)
                parent, opener, open_at = stack.pop()
                if group == 3 and opener == 2:
                    form: Form = list_at(tuple(items), source, open_at, end)
                elif group == 5 and opener == 4 and len(items) >= 2:
                    form = send_at(items, source, open_at, end)
                else:
                    raise _diagnose(source, end - 1)
                items = parent
                items.append(form)
            elif group == 1:
                items.append(_number(match.group(1), Span(source, *match.span(1))))
            elif group == 7:
                value = match.group(7)
                if value[0] == "?" and var_name(value, 1):
                    # Interned like symbols: a large file names few distinct variables.
                    items.append(var_at(intern(value[1:]), source, *match.span(7)))
                else:
                    items.append(_variable(value, Span(source, *match.span(7))))
            elif group == 8:
                items.append(_string(match.group(8), Span(source, *match.span(8))))
            elif group != 9:
                raise _diagnose(source, match.start(group or 0))
    except ReadError as exc:
        # Report the first problem in the text, which may precede this one
        # (e.g. a bad token inside a bracket that is never closed).
        first = _diagnose(source, None)
        raise (first if first.code != "read/syntax" else exc) from None
    if stack:
        raise _diagnose(source, len(text))
    return top


def read_one(text: str, name: str = "<string>") -> Form:
    """Read exactly one form (a REPL line, a command-line expression)."""
    forms = read(text, name)
    if len(forms) != 1:
        source = Source(name, text)
        if not forms:
            raise ReadError(
                "expected one form, found nothing",
                span_of_offsets(source, 0, len(text)),
                code="read/expected-one",
            )
        extra = forms[1].span
        raise ReadError(
            f"expected one form, found {len(forms)}",
            extra,
            code="read/expected-one",
            hint="wrap several commands in a list, or give them one at a time",
        )
    return forms[0]


def read_file(path: str | Path) -> list[Form]:
    """Read a source file (UTF-8)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ReadError(f"{p}: no such file", code="read/no-file") from None
    except UnicodeDecodeError as exc:
        raise ReadError(
            f"{p}: not UTF-8 text (byte {exc.start}: {exc.reason})",
            None,
            code="read/not-utf8",
        ) from None
    except OSError as exc:
        raise ReadError(f"{p}: cannot read: {exc.strerror}", code="read/no-file") from None
    return read_source(Source(str(p), text))


# --- diagnosis -------------------------------------------------------------

_TOKEN = re.compile(
    r"""(?P<ws>[ \t\f\r\n]+)
      |(?P<comment>;[^\n]*|\#\|(?s:.)*?\|\#)
      |(?P<badcomment>\#\|)
      |(?P<open>[(\[])
      |(?P<close>[)\]])
      |(?P<string>"[^"\\\n]*+(?:\\.[^"\\\n]*+)*+")
      |(?P<badstring>")
      |(?P<word>[^\s()\[\];"]+)
      |(?P<other>.)
    """,
    re.VERBOSE | re.DOTALL,
)
_SYMBOL = re.compile(r"[A-Za-z_+\-*/<>=!%&^~.|][A-Za-z0-9_+\-*/<>=!%&^~.|:?]*\Z")


def _tokens(text: str) -> Iterator[re.Match[str]]:
    pos = 0
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        if match is None:  # pragma: no cover - the pattern matches any character
            return
        yield match
        pos = match.end()


def _diagnose(source: Source, hint_pos: int | None) -> ReadError:
    """Find the first real problem in a text lark refused."""
    text = source.text
    stack: list[tuple[str, int, int]] = []  # (bracket, offset, items so far)
    # The first bracket still open when a later line starts at or left of
    # its column: where an indenting author most likely forgot the closer.
    suspect: tuple[int, int] | None = None  # (offset of the bracket, line that exposed it)
    last_line = 0
    for match in _tokens(text):
        kind = match.lastgroup
        start, end = match.start(), match.end()
        if kind in ("ws", "comment"):
            continue
        if suspect is None and stack:
            line, column = source.position(start)
            if line != last_line:
                last_line = line
                for _, open_at, _ in reversed(stack):
                    open_line, open_column = source.position(open_at)
                    if open_line < line and open_column >= column:
                        suspect = (open_at, line)
                        break
        if kind == "open":
            if stack:
                stack[-1] = (stack[-1][0], stack[-1][1], stack[-1][2] + 1)
            stack.append((match.group(), start, 0))
            if len(stack) > MAX_NESTING:
                return _too_deep(source, [at for _, at, _ in stack])
            continue
        if kind == "close":
            closer = match.group()
            if not stack:
                return ReadError(
                    f"stray '{closer}': nothing is open here",
                    span_of_offsets(source, start, end),
                    code="read/stray-close",
                    hint="delete it, or add the opening bracket it was meant to close",
                )
            opener, open_at, count = stack.pop()
            if _CLOSER[opener] != closer:
                open_line, open_col = source.position(open_at)
                return ReadError(
                    f"mismatched '{closer}': the '{opener}' opened at line {open_line}, "
                    f"column {open_col} needs '{_CLOSER[opener]}'",
                    span_of_offsets(source, start, end),
                    code="read/mismatched",
                    context=[
                        (
                            f"the '{opener}' opened here",
                            span_of_offsets(source, open_at, open_at + 1),
                        )
                    ],
                )
            if opener == "[" and count < 2:
                what = "an empty send '[]'" if count == 0 else "a send with no message"
                return ReadError(
                    f"{what}: a send is [receiver message argument…]",
                    span_of_offsets(source, open_at, end),
                    code="read/empty-send",
                    hint="write the receiver and the message, e.g. [?A position-get]",
                )
            continue
        if stack:
            stack[-1] = (stack[-1][0], stack[-1][1], stack[-1][2] + 1)
        if kind == "other":
            return _bad_character(source, match.group(), start)
        if kind == "badcomment":
            return ReadError(
                "unterminated block comment: no '|#' closes this '#|'",
                span_of_offsets(source, start, end),
                code="read/unterminated-comment",
                hint="close the comment with |# (block comments do not nest)",
            )
        if kind == "badstring":
            return ReadError(
                "unterminated string: no closing '\"' on this line",
                span_of_offsets(source, start, end),
                code="read/unterminated-string",
                hint="close the string on the same line; write a newline as \\n",
            )
        if kind == "string":
            try:
                _string(match.group(), Span(source, start, end))
            except ReadError as escape:
                return escape
            continue
        word = match.group()
        err = _bad_word(source, word, start, end)
        if err is not None:
            return err
    if stack:
        opener, open_at, _ = stack[-1]
        hint = f"add '{_CLOSER[opener]}' where the form ends"
        context: list[tuple[str, Span | None]] = []
        if suspect is not None and suspect[0] == open_at:
            hint = (
                f"add '{_CLOSER[opener]}' where the form ends: probably before line "
                f"{suspect[1]}, which starts at or left of its column"
            )
        elif suspect is not None and suspect[0] > open_at:
            at, line = suspect
            bracket = text[at]
            at_line, at_column = source.position(at)
            hint = (
                f"the '{bracket}' at line {at_line}, column {at_column} may be the one left "
                f"open: line {line} starts at or left of its column but is inside it"
            )
            context.append(
                (
                    f"the '{bracket}' that may lack its '{_CLOSER[bracket]}'",
                    span_of_offsets(source, at, at + 1),
                )
            )
        return ReadError(
            f"unclosed '{opener}': no '{_CLOSER[opener]}' closes it before the end of the input",
            span_of_offsets(source, open_at, open_at + 1),
            code="read/unclosed",
            hint=hint,
            context=context,
        )
    pos = hint_pos if hint_pos is not None else 0
    return ReadError(
        "cannot read this text",
        span_of_offsets(source, pos, pos + 1),
        code="read/syntax",
    )


def _bad_word(source: Source, word: str, start: int, end: int) -> ReadError | None:
    span = span_of_offsets(source, start, end)
    first = word[0]
    if first in "?$":
        name = word[2:] if word.startswith("$?") else word[1:]
        if (word.startswith("$") and not word.startswith("$?")) or not _VAR_NAME.match(name):
            return ReadError(
                f"bad variable {word!r}",
                span,
                code="read/bad-variable",
                hint="a variable is ?x or $?rest: '?' (or '$?') then a letter or '_', "
                "then letters, digits, '_' or '-'",
            )
        return None
    if _NUMBERISH.match(word):  # the grammar's NUMBER claims it
        if _INT.match(word) or _FLOAT.match(word):
            # A literal out of range is the problem here, met before any bracket after it.
            try:
                _number(word, span)
            except ReadError as error:
                return error
            return None
        return ReadError(
            f"bad number {word!r}",
            span,
            code="read/bad-number",
            hint="numbers look like 12, -3, 0.5, 1e-3; a symbol cannot start with a digit",
        )
    if _SYMBOL.match(word):
        return None
    for i, ch in enumerate(word):
        if not _SYMBOL.match("a" + ch):
            return _bad_character(source, ch, start + i)
    # Every character may continue a symbol, so the first cannot start one (':').
    return _bad_character(source, first, start, f"a symbol cannot start with {first!r}")


def _bad_character(source: Source, char: str, at: int, hint: str | None = None) -> ReadError:
    if hint is None and (char.isspace() or not char.isprintable()):
        hint = (
            f"an invisible character (U+{ord(char):04X}) is here; replace it by a plain space "
            "or delete it"
        )
    elif hint is None:
        hint = "symbols use letters, digits and _ + - * / < > = ! % & ^ ~ . | : ?"
    return ReadError(
        f"unexpected character {char!r}",
        span_of_offsets(source, at, at + 1),
        code="read/bad-character",
        hint=hint,
    )
