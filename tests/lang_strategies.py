"""Hypothesis strategies for forms and source texts (shared by the language tests).

Every generated form is printable: symbol names follow the reader's SYMBOL
pattern without looking like a number or a literal, variable names follow
the variable pattern, floats are finite.
"""

from __future__ import annotations

import re

from hypothesis import strategies as st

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
)
from vrteach.lang.printer import to_text

_NUMBERISH = re.compile(r"[+-]?\.?[0-9]")
_RESERVED = {"true", "false", "nil"}

symbol_names = st.from_regex(
    r"[A-Za-z_+\-*/<>=!%&^~.|][A-Za-z0-9_+\-*/<>=!%&^~.|:?]{0,10}", fullmatch=True
).filter(lambda name: not _NUMBERISH.match(name) and name not in _RESERVED)
"""Names the printer can write and the reader reads back as a symbol."""

word_names = st.from_regex(r"[A-Za-z][A-Za-z0-9_\-]{0,8}", fullmatch=True).filter(
    lambda name: name not in _RESERVED
)
"""Plain word-like symbol names (``pick_up``, ``MP``): the common case."""

var_names = st.from_regex(r"[A-Za-z_][A-Za-z0-9_\-]{0,8}", fullmatch=True)

symbols = st.builds(Symbol, st.one_of(word_names, symbol_names))
variables = st.builds(Var, var_names)
segment_variables = st.builds(SegVar, var_names)
ints = st.builds(Int, st.one_of(st.integers(-1000, 1000), st.integers()))
floats = st.builds(Float, st.floats(allow_nan=False, allow_infinity=False))
strings = st.builds(Str, st.text(max_size=12))
bools = st.builds(Bool, st.booleans())
nils = st.builds(Nil)

atoms: st.SearchStrategy[Form] = st.one_of(
    symbols, variables, segment_variables, ints, floats, strings, bools, nils
)


def _compound(children: st.SearchStrategy[Form]) -> st.SearchStrategy[Form]:
    lists = st.lists(children, max_size=5).map(lambda items: List(tuple(items)))
    sends = st.builds(Send, children, children, st.lists(children, max_size=3).map(tuple))
    return st.one_of(lists, sends)


forms: st.SearchStrategy[Form] = st.recursive(atoms, _compound, max_leaves=25)
"""Any form, nested lists and sends included."""

form_lists = st.lists(forms, max_size=4)


@st.composite
def texts(draw: st.DrawFn) -> str:
    """Source text of generated forms with random layout and comments between tokens."""
    items = draw(form_lists)
    separators = st.sampled_from([" ", "\n", "  ", "\t", " ; note\n", "\r\n", "\n\n"])
    out: list[str] = []
    for form in items:
        text = to_text(form)
        # Re-space the tokens of the printed text without touching strings.
        pieces = re.split(r'("(?:[^"\\]|\\.)*")', text)
        spaced: list[str] = []
        for i, piece in enumerate(pieces):
            if i % 2:
                spaced.append(piece)
                continue
            for char in piece:
                if char == " ":
                    spaced.append(draw(separators))
                elif char in "()[]" and draw(st.booleans()):
                    spaced.append(draw(st.sampled_from(["", " "])) + char)
                else:
                    spaced.append(char)
        out.append("".join(spaced))
        out.append(draw(separators))
    return "".join(out)


@st.composite
def near_miss_texts(draw: st.DrawFn) -> str:
    """Text of generated forms with one slip: a bracket dropped, added or swapped,
    a token mangled, a quote or a stray character inserted."""
    text = draw(texts())
    slip = draw(st.sampled_from(["drop", "add", "swap", "mangle", "quote", "junk", "truncate"]))
    if not text:
        text = "(a b)"
    position = draw(st.integers(0, len(text)))
    if slip == "drop":
        brackets = [i for i, c in enumerate(text) if c in "()[]"]
        if brackets:
            i = draw(st.sampled_from(brackets))
            return text[:i] + text[i + 1 :]
        return text[:position]
    if slip == "add":
        return text[:position] + draw(st.sampled_from("()[]")) + text[position:]
    if slip == "swap":
        brackets = [i for i, c in enumerate(text) if c in "()[]"]
        if brackets:
            i = draw(st.sampled_from(brackets))
            other = {"(": "[", "[": "(", ")": "]", "]": ")"}[text[i]]
            return text[:i] + other + text[i + 1 :]
    if slip == "mangle":
        mangled = draw(st.sampled_from(["1x", "?1", "$x", "$?", "?", "1.2.3", "#", "{", "\\q"]))
        return text[:position] + mangled + text[position:]
    if slip == "quote":
        return text[:position] + '"' + text[position:]
    if slip == "junk":
        junk = draw(st.text(min_size=1, max_size=3))
        return text[:position] + junk + text[position:]
    return text[:position]
