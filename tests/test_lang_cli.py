"""``vrteach read`` and ``vrteach eval`` as a user runs them (subprocesses)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

FIGURE_6 = """\
; Figure 6 of the paper
(defrule move_to_pole
  ( pattern (move_to pole ?A))
  ( into (MP ?X))
  ( where (setq ?X [?A position-get])))
(defrule put_ring_to_pole ( pattern (put ring ?A to pole ?B))
  ( into (move_along_down ?B) (GO) (move_along_up ?B)))
"""


def vrteach(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vrteach", *args],
        capture_output=True,
        text=True,
        input=stdin,
        timeout=60,
        check=False,
    )


def test_read_pretty_prints(tmp_path: Path) -> None:
    path = tmp_path / "fig6.vrl"
    path.write_text(FIGURE_6, encoding="utf-8")
    result = vrteach("read", str(path))
    assert result.returncode == 0, result.stderr
    assert result.stdout == (
        "(defrule move_to_pole\n"
        "  (pattern (move_to pole ?A))\n"
        "  (into (MP ?X))\n"
        "  (where (setq ?X [?A position-get])))\n"
        "\n"
        "(defrule put_ring_to_pole\n"
        "  (pattern (put ring ?A to pole ?B))\n"
        "  (into (move_along_down ?B) (GO) (move_along_up ?B)))\n"
    )
    assert result.stderr == ""


def test_read_several_files_and_stdin(tmp_path: Path) -> None:
    path = tmp_path / "a.vrl"
    path.write_text("(a 1) b", encoding="utf-8")
    result = vrteach("read", str(path), "-", "--width", "20", stdin='(c "d")\n')
    assert result.returncode == 0, result.stderr
    assert result.stdout == f'; {path}\n(a 1)\nb\n; <stdin>\n(c "d")\n'


def test_read_narrow_width(tmp_path: Path) -> None:
    path = tmp_path / "fig6.vrl"
    path.write_text(FIGURE_6, encoding="utf-8")
    result = vrteach("read", "--width", "30", str(path))
    assert result.stdout.splitlines()[:6] == [
        "(defrule move_to_pole",
        "  (pattern (move_to pole ?A))",
        "  (into (MP ?X))",
        "  (where (setq ?X",
        "               [?A position-get])))",
        "",
    ]


def test_read_json_has_spans(tmp_path: Path) -> None:
    path = tmp_path / "r.vrl"
    path.write_text("(MP [?A position-get] 1.5)\n", encoding="utf-8")
    result = vrteach("read", "--json", str(path))
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    (entry,) = data["files"]
    assert entry["file"] == str(path)
    (form,) = entry["forms"]

    def span(line: int, column: int, end_line: int, end_column: int) -> dict[str, object]:
        return {
            "file": str(path),
            "line": line,
            "column": column,
            "end_line": end_line,
            "end_column": end_column,
        }

    assert form == {
        "type": "list",
        "span": span(1, 1, 1, 27),
        "items": [
            {"type": "symbol", "span": span(1, 2, 1, 4), "name": "MP"},
            {
                "type": "send",
                "span": span(1, 5, 1, 22),
                "receiver": {"type": "variable", "span": span(1, 6, 1, 8), "name": "A"},
                "message": {"type": "symbol", "span": span(1, 9, 1, 21), "name": "position-get"},
                "args": [],
            },
            {"type": "float", "span": span(1, 23, 1, 26), "value": 1.5},
        ],
    }


def test_read_error_exits_1_with_the_rendered_message(tmp_path: Path) -> None:
    path = tmp_path / "bad.vrl"
    path.write_text("(defrule a\n  (pattern (x ?A)\n  (into (y)))\n", encoding="utf-8")
    result = vrteach("read", str(path))
    assert result.returncode == 1
    assert result.stdout == ""
    assert result.stderr == (
        f"{path}:1:1: unclosed '(': no ')' closes it before the end of the input\n"
        "    (defrule a\n"
        "    ^\n"
        f"  in the '(' that may lack its ')' at {path}:2:3\n"
        "hint: the '(' at line 2, column 3 may be the one left open: line 3 starts at or "
        "left of its column but is inside it\n"
    )


def test_read_missing_file(tmp_path: Path) -> None:
    result = vrteach("read", str(tmp_path / "none.vrl"))
    assert result.returncode == 1
    assert result.stderr == f"{tmp_path / 'none.vrl'}: no such file\n"


def test_eval_prints_the_value() -> None:
    result = vrteach("eval", "(setq ?p (vec 1 2 3)) (v+ ?p (vec 0 0 (sin 30)))")
    assert result.returncode == 0, result.stderr
    assert result.stdout == "(vec 1.0 2.0 3.5)\n"


def test_eval_with_bindings_and_json() -> None:
    result = vrteach(
        "eval", "--bind", "X=(vec 3 4)", "--bind", "?n=2", "--json", '(list (norm ?X) ?n red "s")'
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout) == {
        "value": [5.0, 2, {"symbol": "red"}, "s"],
        "text": '(5.0 2 red "s")',
    }


def test_eval_json_of_a_vector_and_nil() -> None:
    assert json.loads(vrteach("eval", "--json", "(vec 1 2)").stdout) == {
        "value": {"vector": [1.0, 2.0]},
        "text": "(vec 1.0 2.0)",
    }
    assert json.loads(vrteach("eval", "--json", "nil").stdout) == {"value": None, "text": "nil"}


def test_eval_error() -> None:
    result = vrteach("eval", '(+ 1 "a")')
    assert result.returncode == 1
    assert result.stdout == ""
    assert result.stderr == (
        "<expr>:1:6: '+': argument 2 must be a number, not a string (\"a\")\n"
        '    (+ 1 "a")\n'
        "         ^~~\n"
        '  in (+ 1 "a") at <expr>:1:1\n'
        "hint: write (+ number…)\n"
    )


def test_eval_step_limit_option() -> None:
    result = vrteach("eval", "--max-steps", "50", "(while true 1)")
    assert result.returncode == 1
    assert result.stderr.splitlines()[0] == (
        "<expr>:1:13: evaluation took more than 50 steps (Limits.max_steps)"
    )


def test_eval_bad_bind() -> None:
    result = vrteach("eval", "--bind", "nothing", "1")
    assert result.returncode == 1
    assert result.stderr == "--bind 'nothing': write NAME=EXPR, e.g. --bind 'X=(vec 1 2 3)'\n"


def test_eval_error_in_a_binding_names_it() -> None:
    result = vrteach("eval", "--bind", "X=(sqrt -1)", "?X")
    assert result.returncode == 1
    assert result.stderr.splitlines()[0] == (
        "<bind 1>:1:7: 'sqrt': square root of a negative number"
    )
