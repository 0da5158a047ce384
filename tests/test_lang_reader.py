"""The reader: forms, spans, the paper's Figure 6, and every kind of broken input."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from vrteach.lang.errors import ReadError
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
    lst,
    sym,
)
from vrteach.lang.reader import read, read_file, read_one, read_source, read_source_lark
from vrteach.lang.span import Source

READERS = [read_source, read_source_lark]

FIGURE_6 = """\
(defrule move_to_pole
  ( pattern (move_to pole ?A))
  ( into (MP ?X))
  ( where (setq ?X [?A position-get])))

(defrule put_ring_to_pole
  ( pattern (put ring ?A to pole ?B))
  ( into (move_along_down ?B)
   (GO)
   (move_along_up ?B)))
"""


@pytest.mark.parametrize("reader", READERS)
def test_figure_6_reads_to_the_expected_forms(reader: object) -> None:
    forms = reader(Source("fig6.vrl", FIGURE_6))  # type: ignore[operator]
    assert forms == [
        lst(
            sym("defrule"),
            sym("move_to_pole"),
            lst(sym("pattern"), lst(sym("move_to"), sym("pole"), Var("A"))),
            lst(sym("into"), lst(sym("MP"), Var("X"))),
            lst(
                sym("where"),
                lst(sym("setq"), Var("X"), Send(Var("A"), sym("position-get"))),
            ),
        ),
        lst(
            sym("defrule"),
            sym("put_ring_to_pole"),
            lst(
                sym("pattern"),
                lst(sym("put"), sym("ring"), Var("A"), sym("to"), sym("pole"), Var("B")),
            ),
            lst(
                sym("into"),
                lst(sym("move_along_down"), Var("B")),
                lst(sym("GO")),
                lst(sym("move_along_up"), Var("B")),
            ),
        ),
    ]


def test_figure_6_spans_are_pinned() -> None:
    first, second = read(FIGURE_6, "fig6.vrl")
    assert (first.span.line, first.span.column, first.span.end_line, first.span.end_column) == (
        1,
        1,
        4,
        40,
    )
    assert isinstance(first, List)
    where = first.items[4]
    assert isinstance(where, List)
    assert where.span.location() == "fig6.vrl:4:3"
    setq = where.items[1]
    assert isinstance(setq, List)
    send = setq.items[2]
    assert isinstance(send, Send)
    assert send.span.text() == "[?A position-get]"
    assert (send.span.line, send.span.column, send.span.end_column) == (4, 20, 37)
    assert send.message.span.text() == "position-get"
    assert send.receiver.span.text() == "?A"
    assert isinstance(second, List)
    go = second.items[3].items[2]  # type: ignore[union-attr]
    assert go == lst(sym("GO"))
    assert (go.span.line, go.span.column, go.span.end_column) == (9, 4, 8)


@pytest.mark.parametrize("reader", READERS)
def test_every_atom_kind(reader: object) -> None:
    text = 'PEG green ?X $?rest 12 -3 +4 0.5 -1.5e3 .5 1e-3 "a \\"b\\"\\n" true false nil - <= v+'
    forms = reader(Source("t", text))  # type: ignore[operator]
    assert forms == [
        Symbol("PEG"),
        Symbol("green"),
        Var("X"),
        SegVar("rest"),
        Int(12),
        Int(-3),
        Int(4),
        Float(0.5),
        Float(-1500.0),
        Float(0.5),
        Float(0.001),
        Str('a "b"\n'),
        Bool(True),
        Bool(False),
        Nil(),
        Symbol("-"),
        Symbol("<="),
        Symbol("v+"),
    ]
    assert [f.span.text() for f in forms][:4] == ["PEG", "green", "?X", "$?rest"]


def test_symbols_keep_spelling_and_match_by_key() -> None:
    upper, lower = read("PEG peg")
    assert upper == Symbol("PEG") and upper != lower
    assert isinstance(upper, Symbol) and isinstance(lower, Symbol)
    assert upper.key == lower.key == "peg"


def test_literals_are_lower_case_only() -> None:
    assert read("True NIL") == [Symbol("True"), Symbol("NIL")]


def test_variables_are_case_sensitive() -> None:
    assert read("?A ?a") == [Var("A"), Var("a")]


def test_spans_of_atoms_and_brackets_on_several_lines() -> None:
    text = '; comment\n(a\n  [b c 1.5]\n  "s")'
    (form,) = read(text, "x.vrl")
    assert isinstance(form, List)
    assert form.span.location() == "x.vrl:2:1"
    assert (form.span.end_line, form.span.end_column) == (4, 7)
    a, send, s = form.items
    assert a.span.location() == "x.vrl:2:2"
    assert send.span.text() == "[b c 1.5]"
    assert isinstance(send, Send)
    assert send.args[0].span.location() == "x.vrl:3:8"
    assert s.span.text() == '"s"'


def test_spacing_inside_brackets_does_not_matter() -> None:
    assert read("( pattern  (move_to pole ?A ) )") == read("(pattern (move_to pole ?A))")


def test_read_one() -> None:
    assert read_one(" (a) ; c") == lst(sym("a"))


def test_read_one_needs_exactly_one_form() -> None:
    with pytest.raises(ReadError) as nothing:
        read_one("  ; only a comment", "<expr>")
    assert nothing.value.code == "read/expected-one"
    assert str(nothing.value) == "<expr>:1:1: expected one form, found nothing"
    with pytest.raises(ReadError) as two:
        read_one("(a) (b)", "<expr>")
    assert str(two.value) == "<expr>:1:5: expected one form, found 2"


def test_read_file(tmp_path: Path) -> None:
    path = tmp_path / "r.vrl"
    path.write_text("(a ?b)\n", encoding="utf-8")
    (form,) = read_file(path)
    assert form == lst(sym("a"), Var("b"))
    assert form.span.location() == f"{path}:1:1"


def test_read_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ReadError) as missing:
        read_file(tmp_path / "none.vrl")
    assert missing.value.code == "read/no-file"
    assert str(missing.value) == f"{tmp_path / 'none.vrl'}: no such file"
    binary = tmp_path / "b.vrl"
    binary.write_bytes(b"(a \xff)")
    with pytest.raises(ReadError) as bad:
        read_file(binary)
    assert bad.value.code == "read/not-utf8"
    assert str(bad.value) == f"{binary}: not UTF-8 text (byte 3: invalid start byte)"


# --- broken input: exact texts and spans, the same from both readers ----------

BROKEN: list[tuple[str, str, str, tuple[int, int]]] = [
    (
        "unclosed paren",
        "(defrule a\n  (pattern (x ?A))\n  (into (y))\n",
        "rules.vrl:1:1: unclosed '(': no ')' closes it before the end of the input\n"
        "    (defrule a\n"
        "    ^\n"
        "hint: add ')' where the form ends",
        (0, 1),
    ),
    (
        "unclosed paren, indentation names the culprit",
        "(defrule a\n  (pattern (x ?A)\n  (into (y)))\n",
        "rules.vrl:1:1: unclosed '(': no ')' closes it before the end of the input\n"
        "    (defrule a\n"
        "    ^\n"
        "  in the '(' that may lack its ')' at rules.vrl:2:3\n"
        "hint: the '(' at line 2, column 3 may be the one left open: line 3 starts at or "
        "left of its column but is inside it",
        (0, 1),
    ),
    (
        "unclosed paren before the next top-level form",
        "(defrule x\n  (into (b))\n\n(defrule y)\n",
        "rules.vrl:1:1: unclosed '(': no ')' closes it before the end of the input\n"
        "    (defrule x\n"
        "    ^\n"
        "hint: add ')' where the form ends: probably before line 4, which starts at or left "
        "of its column",
        (0, 1),
    ),
    (
        "unclosed bracket",
        "(where\n  [?A position-get",
        "rules.vrl:2:3: unclosed '[': no ']' closes it before the end of the input\n"
        "      [?A position-get\n"
        "      ^\n"
        "hint: add ']' where the form ends",
        (9, 10),
    ),
    (
        "stray close",
        "(a b))\n",
        "rules.vrl:1:6: stray ')': nothing is open here\n"
        "    (a b))\n"
        "         ^\n"
        "hint: delete it, or add the opening bracket it was meant to close",
        (5, 6),
    ),
    (
        "stray close bracket at the top",
        "a ]",
        "rules.vrl:1:3: stray ']': nothing is open here\n"
        "    a ]\n"
        "      ^\n"
        "hint: delete it, or add the opening bracket it was meant to close",
        (2, 3),
    ),
    (
        "mismatched",
        "(a [b c)",
        "rules.vrl:1:8: mismatched ')': the '[' opened at line 1, column 4 needs ']'\n"
        "    (a [b c)\n"
        "           ^\n"
        "  in the '[' opened here at rules.vrl:1:4",
        (7, 8),
    ),
    (
        "mismatched paren and bracket",
        "(]",
        "rules.vrl:1:2: mismatched ']': the '(' opened at line 1, column 1 needs ')'\n"
        "    (]\n"
        "     ^\n"
        "  in the '(' opened here at rules.vrl:1:1",
        (1, 2),
    ),
    (
        "bad number",
        "(move 12abc)",
        "rules.vrl:1:7: bad number '12abc'\n"
        "    (move 12abc)\n"
        "          ^~~~~\n"
        "hint: numbers look like 12, -3, 0.5, 1e-3; a symbol cannot start with a digit",
        (6, 11),
    ),
    (
        "bad number with two points",
        "1.2.3",
        "rules.vrl:1:1: bad number '1.2.3'\n"
        "    1.2.3\n"
        "    ^~~~~\n"
        "hint: numbers look like 12, -3, 0.5, 1e-3; a symbol cannot start with a digit",
        (0, 5),
    ),
    (
        "bad variable",
        "(p ?1x)",
        "rules.vrl:1:4: bad variable '?1x'\n"
        "    (p ?1x)\n"
        "       ^~~\n"
        "hint: a variable is ?x or $?rest: '?' (or '$?') then a letter or '_', then letters, "
        "digits, '_' or '-'",
        (3, 6),
    ),
    (
        "bad segment variable",
        "(p $x)",
        "rules.vrl:1:4: bad variable '$x'\n"
        "    (p $x)\n"
        "       ^~\n"
        "hint: a variable is ?x or $?rest: '?' (or '$?') then a letter or '_', then letters, "
        "digits, '_' or '-'",
        (3, 5),
    ),
    (
        "unterminated string",
        '(say "hello\n)',
        "rules.vrl:1:6: unterminated string: no closing '\"' on this line\n"
        '    (say "hello\n'
        "         ^\n"
        "hint: close the string on the same line; write a newline as \\n",
        (5, 6),
    ),
    (
        "empty send",
        "(where [])",
        "rules.vrl:1:8: an empty send '[]': a send is [receiver message argument…]\n"
        "    (where [])\n"
        "           ^~\n"
        "hint: write the receiver and the message, e.g. [?A position-get]",
        (7, 9),
    ),
    (
        "send without a message",
        "(where [?A])",
        "rules.vrl:1:8: a send with no message: a send is [receiver message argument…]\n"
        "    (where [?A])\n"
        "           ^~~~\n"
        "hint: write the receiver and the message, e.g. [?A position-get]",
        (7, 11),
    ),
    (
        "bad escape",
        '(say "a\\qb")',
        "rules.vrl:1:8: unknown escape '\\q' in a string\n"
        '    (say "a\\qb")\n'
        "           ^~\n"
        'hint: the escapes are \\n \\t \\r \\" \\\\ and \\uXXXX',
        (7, 9),
    ),
    (
        "unexpected character",
        "(a #b)",
        "rules.vrl:1:4: unexpected character '#'\n"
        "    (a #b)\n"
        "       ^\n"
        "hint: symbols use letters, digits and _ + - * / < > = ! % & ^ ~ . | : ?",
        (3, 4),
    ),
    (
        "unexpected character inside a word",
        "(pick peg{1})",
        "rules.vrl:1:10: unexpected character '{'\n"
        "    (pick peg{1})\n"
        "             ^\n"
        "hint: symbols use letters, digits and _ + - * / < > = ! % & ^ ~ . | : ?",
        (9, 10),
    ),
    (
        "the first problem wins over a later unclosed bracket",
        "(a ?1 (b",
        "rules.vrl:1:4: bad variable '?1'\n"
        "    (a ?1 (b\n"
        "       ^~\n"
        "hint: a variable is ?x or $?rest: '?' (or '$?') then a letter or '_', then letters, "
        "digits, '_' or '-'",
        (3, 5),
    ),
]

CODES = {
    "unclosed paren": "read/unclosed",
    "unclosed paren, indentation names the culprit": "read/unclosed",
    "unclosed paren before the next top-level form": "read/unclosed",
    "unclosed bracket": "read/unclosed",
    "stray close": "read/stray-close",
    "stray close bracket at the top": "read/stray-close",
    "mismatched": "read/mismatched",
    "mismatched paren and bracket": "read/mismatched",
    "bad number": "read/bad-number",
    "bad number with two points": "read/bad-number",
    "bad variable": "read/bad-variable",
    "bad segment variable": "read/bad-variable",
    "unterminated string": "read/unterminated-string",
    "empty send": "read/empty-send",
    "send without a message": "read/empty-send",
    "bad escape": "read/bad-escape",
    "unexpected character": "read/bad-character",
    "unexpected character inside a word": "read/bad-character",
    "the first problem wins over a later unclosed bracket": "read/bad-variable",
}


@pytest.mark.parametrize("reader", READERS, ids=["fast", "lark"])
@pytest.mark.parametrize(
    ("kind", "text", "rendered", "offsets"), BROKEN, ids=[b[0] for b in BROKEN]
)
def test_broken_input(
    reader: object, kind: str, text: str, rendered: str, offsets: tuple[int, int]
) -> None:
    with pytest.raises(ReadError) as caught:
        reader(Source("rules.vrl", text))  # type: ignore[operator]
    error = caught.value
    assert error.render() == rendered
    assert error.code == CODES[kind]
    assert error.span is not None
    assert (error.span.start, error.span.end) == offsets


def test_read_error_to_json() -> None:
    with pytest.raises(ReadError) as caught:
        read("(a]", "t.vrl")
    assert caught.value.to_json() == {
        "error": "read/mismatched",
        "message": "mismatched ']': the '(' opened at line 1, column 1 needs ')'",
        "span": {"file": "t.vrl", "line": 1, "column": 3, "end_line": 1, "end_column": 4},
        "hint": None,
        "context": [
            {
                "in": "the '(' opened here",
                "span": {"file": "t.vrl", "line": 1, "column": 1, "end_line": 1, "end_column": 2},
            }
        ],
    }


def test_unclosed_at_end_of_file_on_its_own_line_points_at_the_opener() -> None:
    with pytest.raises(ReadError) as caught:
        read("\n\n   (a\n", "t.vrl")
    assert (
        str(caught.value) == "t.vrl:3:4: unclosed '(': no ')' closes it before the end of the input"
    )


def _kinds(forms: list[Form]) -> list[str]:
    return [type(f).__name__ for f in forms]


def test_comments_and_empty_text() -> None:
    assert read("") == []
    assert read("; only\n;; comments") == []
    assert _kinds(read("a ; (not read\nb")) == ["Symbol", "Symbol"]


@pytest.mark.parametrize("reader", [read_source, read_source_lark])
def test_block_comments_and_unicode_escapes(reader: Any) -> None:
    forms = reader(Source("b.vrl", '(a #| x ) (\n ; |# "b\\u00e9\\u0041" #|c|#)'))
    assert forms == [List((Symbol("a"), Str("béA")))]
    with pytest.raises(ReadError) as caught:
        reader(Source("b.vrl", "(a) #| (b)"))
    assert caught.value.code == "read/unterminated-comment"
    assert caught.value.span is not None and caught.value.span.start == 4
    with pytest.raises(ReadError) as caught:
        reader(Source("b.vrl", '"\\ud800"'))
    assert caught.value.code == "read/bad-escape"
