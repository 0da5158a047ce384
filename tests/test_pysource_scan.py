"""The generated-source check: a regular-expression scan at least as strict as tokenize's."""

from __future__ import annotations

import io
import keyword
import tokenize
import warnings

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.lang.errors import InternalError
from vrteach.lang.pysource import _TEMPORARY as TEMPORARY
from vrteach.lang.pysource import ALLOWED_BUILTINS, Namespace, _check_tokens, compile_function
from vrteach.rules import load_ruleset
from vrteach.world.methodcode import _NAMES as METHOD_NAMES
from vrteach.world.methodcode import compile_method

NAMES = frozenset({"method", "ev", "s", "steps", "_max_steps", "ev__x"})


def _tokenize_check(source: str, namespace: Namespace, names: frozenset[str]) -> None:
    """The check as it was, by :mod:`tokenize` (the reference for strictness)."""
    allowed = set(namespace.values) | set(ALLOWED_BUILTINS) | names
    fstring = getattr(tokenize, "FSTRING_START", -1)
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        kind, text = token.type, token.string
        if kind == tokenize.NAME:
            known = keyword.iskeyword(text) or text in allowed or TEMPORARY.match(text)
            if known and "__" not in text:
                continue
            raise InternalError(f"generated source names {text!r}")
        if kind in (tokenize.STRING, fstring):
            raise InternalError("generated source holds a string literal")


def _refuses(check: object, source: str, namespace: Namespace) -> bool:
    """Whether ``check`` refuses ``source`` as unsafe (tokenize's own troubles are not that)."""
    try:
        check(source, namespace, NAMES)  # type: ignore[operator]
    except InternalError:
        return True
    except (tokenize.TokenError, SyntaxError):
        return False
    return False


def _compiles(source: str) -> bool:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            compile(source, "<test>", "exec")
    except (SyntaxError, ValueError):
        return False
    return True


FRAGMENTS = [
    "def method(ev, s):\n",
    "    return ",
    "\n",
    "\r",
    "\r\n",
    "\x0c",
    " ",
    "# note 'x' \"y\" __import__",
    "#",
    "'",
    '"',
    "'a'",
    "''",
    "'ev'",
    "ev__x",
    'b"x"',
    'f"{s}"',
    "v12",
    "_k0",
    "ev",
    "ev.steps",
    "s._max_steps",
    "__import__",
    "open",
    "x",
    "é",
    "1",
    "1e-05",
    "1.5e+20",
    "0b1",
    "1_000",
    "1j",
    "0x1f",
    ".5",
    "(",
    ")",
    "+",
    ".",
    "\\",
    "if ",
    "else ",
    "None",
    "type",
]


@settings(max_examples=600, deadline=None)
@given(st.lists(st.sampled_from(FRAGMENTS), max_size=16))
def test_what_the_scan_accepts_tokenize_accepts_too(pieces: list[str]) -> None:
    namespace = Namespace()
    namespace.constant(1.5)  # _k0
    source = "".join(pieces)
    if not _refuses(_check_tokens, source, namespace) and _compiles(source):
        assert not _refuses(_tokenize_check, source, namespace), source


@pytest.mark.parametrize(
    "source",
    [
        "def method(ev):\n    return 1 # 'ok'\r__import__\n",
        "def method(ev):\n    return 1 # ok\x0b__import__\n",
        "def method(ev):\n    return é\n",
        "def method(ev):\n    return 1e\n",
        "def method(ev):\n    return b'x'\n",
    ],
)
def test_the_scan_refuses_code_hidden_behind_odd_line_breaks_and_literals(source: str) -> None:
    with pytest.raises(InternalError):
        compile_function(source, "method", Namespace())


def test_every_generated_method_passes_both_checks() -> None:
    ruleset = load_ruleset(
        """
(defclass widget (object)
  (slots (f 0.25) (lip 2))
  (method m1 (?a) (if (<= ?a 1e-05) (* 1.5e20 [self f]) (vec (- ?a) 0.5 -3)))
  (method m2 (a) (let ((?t [self m1 a])) (v+ ?t (vec 0 0 [self lip])))))
"""
    )
    sources = []
    for method in ruleset.classes["widget"].own_methods.values():
        code = compile_method(method.name, "widget", method.params, method.body)
        assert code is not None
        namespace = Namespace()
        namespace.values.update(code.constants)
        _check_tokens(code.source, namespace, METHOD_NAMES | {"method"})
        _tokenize_check(code.source, namespace, METHOD_NAMES | {"method"})
        sources.append(code.source)
    assert len(sources) == 2 and "1e-05" in sources[0] and "1.5e+20" in sources[0]
