"""``vrteach expand`` as a subprocess: its outputs pinned."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from rules_cases import CELL, FIGURE6


def vrteach(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vrteach", *args],
        capture_output=True,
        text=True,
        input=stdin,
        check=False,
    )


@pytest.fixture()
def cell(tmp_path: Path) -> Path:
    path = tmp_path / "cell.vrl"
    path.write_text(CELL)
    return path


def test_expand_a_command(cell: Path) -> None:
    out = vrteach("expand", "--world", str(cell), "(pick_up peg green)")
    assert out.returncode == 0, out.stderr
    assert out.stdout == (
        "; vrteach program/1\n"
        "MP 100.0,250.0,98.0,-90.0,21.8\n"
        "GO\n"
        "MS 100.0,250.0,48.0,-90.0,21.8  @mode fx=-10.0..10.0 fy=-10.0..10.0 fz=-10.0..10.0\n"
        "GC\n"
        "MS 100.0,250.0,98.0,-90.0,21.8\n"
    )


def test_expand_a_file_with_explain(cell: Path, tmp_path: Path) -> None:
    commands = tmp_path / "task.vrl"
    commands.write_text("(pick_up RING BLUE)\n(put RING BLUE on POLE GREEN)\n")
    out = vrteach("expand", "--world", str(cell), str(commands), "--explain")
    assert out.returncode == 0, out.stderr
    tree, program = out.stdout.split("; vrteach program/1\n")
    assert (
        tree.splitlines()[0] == "(pick_up RING BLUE)  <= pick_up  ?A=ring blue  assembly.vrl:15:1"
    )
    assert tree.splitlines()[11] == (
        "(put RING BLUE on POLE GREEN)  <= put_ring_on_pole  ?A=ring blue ?B=pole green"
        " ?R=(vec 0.0 300.0 0.0) ?Drop=(vec 0.0 300.0 125.0)  assembly.vrl:74:1"
    )
    assert program.splitlines()[5:7] == [
        "MP 0.0,300.0,180.0,-90.0,0.0",
        "MS 0.0,300.0,130.0,-90.0,0.0",
    ]


def test_expand_json(cell: Path) -> None:
    out = vrteach("expand", "--world", str(cell), "(move_to pole red)", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["format"] == "vrteach-expansion/1"
    assert data["program"]["primitives"][0]["text"] == "MP 120.0,330.0,158.0,-90.0,20.0"
    assert data["derivations"][0]["rule"] == "move_to"
    assert data["world"]["held"] is None


def test_expand_figure_6_rules(cell: Path, tmp_path: Path) -> None:
    rules = tmp_path / "figure6.vrl"
    rules.write_text(FIGURE6)
    out = vrteach("expand", "--rules", str(rules), "--world", str(cell), "(move_to pole red)")
    assert out.stdout == "; vrteach program/1\nMP 120.0,330.0,108.0,-90.0,20.0\n"


def test_expand_error_is_rendered_with_exit_1(cell: Path) -> None:
    out = vrteach("expand", "--world", str(cell), "(pick_up peg purple)")
    assert out.returncode == 1
    assert out.stdout == ""
    assert out.stderr.splitlines()[0] == "<command>:1:1: no rule matches (pick_up peg purple)"
    assert out.stderr.splitlines()[-1] == (
        "hint: the closest rule is pick_up (assembly.vrl:15:1): no part 'peg purple' in the world"
        " (the pattern wants a part)"
    )


def test_expand_reads_stdin_and_needs_a_command_or_file(cell: Path) -> None:
    out = vrteach("expand", "--world", str(cell), "-", stdin="(move_to peg green)")
    assert out.stdout.splitlines()[1] == "MP 100.0,250.0,98.0,-90.0,21.8"
    missing = vrteach("expand", "nothing-here.vrl")
    assert missing.returncode == 1
    assert missing.stderr.strip() == (
        "'nothing-here.vrl' is neither a command (it does not start with '(') nor a file"
    )


def test_a_compile_error_says_how_many_more_there_are(tmp_path: Path) -> None:
    bad = tmp_path / "bad.vrl"
    bad.write_text(
        "(defrule a (pattern (a part ?A)) (into (GO)) (bogus 1))\n"
        "(defrule b (pattern) (into (GO)))\n"
        "(defrule c (pattern (c part ?A)) (into (GC)))\n"
        "(defrule d (into (GO)))\n"
    )
    out = vrteach("expand", "(c peg green)", "--rules", str(bad))
    assert out.returncode == 1
    assert out.stderr == (
        f"{bad}:1:47: rule a: unknown clause 'bogus'\n"
        "    (defrule a (pattern (a part ?A)) (into (GO)) (bogus 1))\n"
        "                                                  ^~~~~\n"
        "hint: the clauses are pattern, where, into, mode, effect and replaces; "
        "2 more compile errors in these files; vrteach check lists every problem\n"
    )
    one = tmp_path / "one.vrl"
    one.write_text("(defrule d (into (GO)))\n")
    out = vrteach("expand", "(c peg green)", "--rules", str(one))
    assert out.returncode == 1 and "more compile error" not in out.stderr
