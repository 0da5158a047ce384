"""The REPL: completion, multi-line entries, :commands, errors that do not end the session."""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

from vrteach.lang.errors import UserError
from vrteach.repl import Repl, Session, Vocabulary, completions
from vrteach.rules import Engine
from vrteach.world.state import World

VOCAB = Vocabulary(
    heads=("pick_up", "put", "move_to", "MP", "MS", "GC", "GO"),
    parts={"peg": ("green",), "pole": ("green", "red"), "ring": ("blue", "yellow")},
    rules=("pick_up_part", "put_ring_to_pole", "move_to_pole"),
    keywords={"put": ("on", "into", "and", "table", "at")},
    messages=("position-get", "grasp-point", "height"),
    meta=(":rules", ":explain", ":world", ":load", ":trace", ":help", ":quit"),
    meta_arguments={":trace": ("on", "off"), ":world": ("reset",)},
)


def test_heads_complete_after_an_open_bracket() -> None:
    assert completions("(", "p", VOCAB) == ["pick_up", "put"]
    assert completions("  (", "m", VOCAB) == ["MP", "MS", "move_to"]
    assert completions("(put ring blue on (", "", VOCAB) == [
        "GC",
        "GO",
        "MP",
        "MS",
        "move_to",
        "pick_up",
        "put",
    ]


def test_colours_complete_after_a_kind() -> None:
    assert completions("(put ring blue on pole ", "", VOCAB) == ["green", "red"]
    assert completions("(pick_up POLE ", "R", VOCAB) == ["RED"]
    assert completions("(pick_up ring ", "b", VOCAB) == ["blue"]


def test_kinds_and_pattern_words_complete_inside_a_command() -> None:
    assert completions("(put ring blue ", "o", VOCAB) == ["on"]
    assert completions("(put ring blue ", "", VOCAB) == [
        "and",
        "at",
        "into",
        "on",
        "peg",
        "pole",
        "ring",
        "table",
    ]
    assert completions("(pick_up ", "P", VOCAB) == ["PEG", "POLE"]
    # pick_up has no pattern words: only kinds
    assert completions("(pick_up ", "o", VOCAB) == []


def test_messages_complete_as_the_second_word_of_a_send() -> None:
    assert completions("(x [?A ", "pos", VOCAB) == ["position-get"]
    assert completions("(x [?A position-get ", "", VOCAB) == []


def test_repl_commands_and_their_arguments() -> None:
    assert completions("", ":", VOCAB) == sorted(VOCAB.meta)
    assert completions("", ":e", VOCAB) == [":explain"]
    assert completions(":trace ", "o", VOCAB) == ["off", "on"]
    assert completions(":explain ", "put", VOCAB) == ["put_ring_to_pole"]
    assert completions(":world ", "", VOCAB) == ["reset"]
    assert completions(":help ", "", VOCAB) == []


def test_load_completes_file_names(tmp_path: Path) -> None:
    base = tmp_path
    (base / "rules.vrl").write_text("")
    (base / "sub").mkdir()
    assert completions(":load ", str(base) + "/r", VOCAB) == [str(base / "rules.vrl")]
    assert completions(":load ", str(base) + "/s", VOCAB) == [str(base / "sub") + "/"]


# --- the console, driven as a user would -----------------------------------------------


DATA = Path(__file__).parent / "data" / "repl"
RULES = str(DATA / "rules.vrl")
WORLD = str(DATA / "world.vrl")


def repl_run(stdin: str, *args: str) -> subprocess.CompletedProcess[str]:
    """Run ``vrteach repl`` on piped input, stderr merged into stdout (the order a user sees)."""
    env = {**os.environ, "VRTEACH_HISTORY": ""}
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "vrteach",
            "repl",
            "--bare",
            "--rules",
            RULES,
            "--world",
            WORLD,
            *args,
        ],
        input=stdin,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )


def test_multi_line_entry_error_and_commands_in_one_session() -> None:
    done = repl_run(
        "(pick_up ring blue)\n"
        "(put ring blue\n"
        "   on pole green)\n"
        "(bogus)\n"
        ":world\n"
        ":quit\n"
        "(never read)\n"
    )
    assert done.returncode == 0
    assert done.stdout == (
        f"vrteach repl: 3 rules from {RULES}; world little (2 parts). "
        ":help for help, :quit to leave.\n"
        f"vrteach> (pick_up ring blue)  <= pick_up  {RULES}:16:1\n"
        "├─ GO\n"
        f"├─ (move_to ring blue)  <= move_to_part  {RULES}:11:1\n"
        "│  └─ MP -100.0,240.0,50.0\n"
        "└─ GC\n"
        "; vrteach program/1\n"
        "GO\n"
        "MP -100.0,240.0,50.0\n"
        "GC\n"
        # the second entry spans two lines: the continuation prompt, then the result
        f"vrteach>    ...> (put ring blue on pole green)  <= put_ring_on_pole  {RULES}:21:1\n"
        f"├─ (move_to pole green)  <= move_to_part  {RULES}:11:1\n"
        "│  └─ MP 0.0,300.0,50.0\n"
        "└─ GO\n"
        "; vrteach program/1\n"
        "MP 0.0,300.0,50.0\n"
        "GO\n"
        "vrteach> <repl-3>:1:1: no rule matches (bogus)\n"
        "    (bogus)\n"
        "    ^~~~~~~\n"
        "hint: no rule rewrites 'bogus' and no primitive is called that\n"
        "vrteach> world little: holding nothing\n"
        "  pole green (pole) at 0.0 300.0 0.0\n"
        "  ring blue (ring) at 0.0 300.0 120.0 on pole green\n"
        "vrteach> "
    )


def test_trace_explain_rules_and_load() -> None:
    done = repl_run(
        ":trace on\n"
        "(move_to pole green)\n"
        ":explain\n"
        ":explain move_to_part\n"
        ":trace off\n"
        ":rules pick\n"
        f":load {DATA / 'more.vrl'}\n"
        "(wave)\n"
    )
    out = done.stdout.split("vrteach> ")
    assert out[1] == "trace on\n"
    assert out[2].splitlines()[0] == (
        f"(move_to pole green)  <= move_to_part  {RULES}:11:1  "
        "?A=pole green ?X=(vec 0.0 300.0 50.0)"
    )
    assert out[3] == (
        f"(move_to pole green)  <= move_to_part  {RULES}:11:1  "
        "?A=pole green ?X=(vec 0.0 300.0 50.0)\n"
        "└─ MP 0.0,300.0,50.0\n"
    )
    assert out[4].splitlines()[0] == (
        f"rule move_to_part at {RULES}:11:1, rewriting 'move_to' (tried 1st of 1)"
    )
    assert out[4].splitlines()[1] == "(defrule move_to_part"
    assert out[5] == "trace off\n"
    assert out[6] == f"pick_up  (pick_up part ?A)  {RULES}:16:1\n"
    assert out[7] == f"loaded 1 definition from {DATA / 'more.vrl'} (world reset)\n"
    assert out[8].startswith(f"(wave)  <= wave  {DATA / 'more.vrl'}:1:1\n├─ GO\n└─ GC\n")
    assert done.returncode == 0


def test_errors_in_commands_are_rendered_and_the_session_goes_on() -> None:
    done = repl_run(
        ":nope\n"
        ":trace maybe\n"
        ":explain no_such_rule\n"
        f":load {DATA / 'missing.vrl'}\n"
        "(pick_up ring blue))\n"
        "(pick_up ring blue)\n"
    )
    lines = done.stdout.splitlines()
    assert lines[1] == "vrteach> unknown REPL command ':nope'"
    assert (
        lines[2] == "hint: the commands are :rules, :explain, :world, :load, :trace, :help, :quit"
    )
    assert lines[3] == "vrteach> usage: :trace on|off"
    assert lines[4] == "vrteach> no rule named 'no_such_rule'"
    assert lines[5] == f"vrteach> {DATA / 'missing.vrl'}: no such file"
    assert lines[6] == "vrteach> <repl-1>:1:20: stray ')': nothing is open here"
    # the stray bracket's entry changed nothing; the next one still works
    assert "vrteach> (pick_up ring blue)  <= pick_up" in done.stdout
    assert done.stdout.endswith("GC\nvrteach> \n")
    assert done.returncode == 0


def test_help_lists_every_command() -> None:
    console = Repl(
        Session.open([RULES], WORLD, bare=True), stdout=io.StringIO(), stderr=io.StringIO()
    )
    console.push(":help")
    text = console.stdout.getvalue()  # type: ignore[attr-defined]
    for name in (":rules", ":explain", ":world", ":load", ":trace", ":help", ":quit"):
        assert f"\n  {name}" in text


def test_an_unclosed_entry_waits_for_more_lines() -> None:
    out, err = io.StringIO(), io.StringIO()
    console = Repl(Session.open([RULES], WORLD, bare=True), stdout=out, stderr=err)
    assert console.push("(pick_up") is True
    assert console.push("  ring") is True
    assert console.push("  blue)") is False
    assert "MP -100.0,240.0,50.0" in out.getvalue()
    assert err.getvalue() == ""
    # a failed entry leaves the world as it was: the ring is still held
    assert console.push("(put ring blue on pole purple)") is False
    assert "no part 'pole purple'" in err.getvalue() or "pole purple" in err.getvalue()
    assert console.session.world.held is not None  # type: ignore[attr-defined]


def test_session_vocabulary_feeds_completion() -> None:
    session = Session.open([RULES], WORLD, bare=True)
    console = Repl(session, stdout=io.StringIO(), stderr=io.StringIO())
    vocab = console.vocabulary()
    assert completions("(", "", vocab) == ["GC", "GO", "MP", "move_to", "pick_up", "put"]
    assert completions("(put ring blue ", "o", vocab) == ["on"]
    assert completions("(put ring blue on pole ", "", vocab) == ["green"]
    assert completions(":explain ", "p", vocab) == ["pick_up", "put_ring_on_pole"]
    assert completions("(put RING BLUE on ", "T", vocab) == ["TABLE"]
    assert completions("(put RING BLUE on TABLE ", "", vocab) == ["on", "pole", "ring", "table"]
    assert completions("(x [?A ", "ab", vocab) == ["above"]


def test_a_terminal_session_completes_and_keeps_history(tmp_path: Path) -> None:
    pty = pytest.importorskip("pty")
    import select

    history = tmp_path / "history"
    env = {**os.environ, "VRTEACH_HISTORY": str(history), "TERM": "dumb"}
    pid, fd = pty.fork()
    if pid == 0:  # pragma: no cover - the child process
        os.execve(
            sys.executable,
            [sys.executable, "-m", "vrteach", "repl", "--bare", "--rules", RULES, "--world", WORLD],
            env,
        )
    seen = b""

    def read_until(marker: bytes) -> bytes:
        nonlocal seen
        while marker not in seen:
            ready, _, _ = select.select([fd], [], [], 60)
            if not ready:
                raise AssertionError(f"no {marker!r} in {seen!r}")
            try:
                chunk = os.read(fd, 4096)
            except OSError:
                break
            if not chunk:
                break
            seen += chunk
        found, seen = seen.partition(marker)[0::2]
        return found

    try:
        read_until(b"vrteach> ")
        os.write(fd, b"(pick_up ri\t")
        read_until(b"ring")  # the completion is echoed
        os.write(fd, b" bl\t)\r")
        shown = read_until(b"vrteach> ")
        assert b"MP -100.0,240.0,50.0" in shown
        os.write(fd, b":quit\r")
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0
        pid = 0
    finally:
        if pid:  # a failed step must not leave the REPL waiting on a terminal
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        os.close(fd)
    assert history.read_text().splitlines()[-2:] == ["(pick_up ring blue)", ":quit"]


def test_the_shipped_rules_on_the_workbench_and_a_users_file_on_the_base() -> None:
    env = {**os.environ, "VRTEACH_HISTORY": ""}
    done = subprocess.run(
        [sys.executable, "-m", "vrteach", "repl"],
        input="(pick_up RING BLUE)\n(put RING BLUE on POLE GREEN)\n:world\n",
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    banner = done.stdout.splitlines()[0]
    assert banner.endswith(
        " rules from parts.vrl, movemaster.vrl, assembly.vrl; world workbench (8 parts). "
        ":help for help, :quit to leave."
    )
    assert "(put RING BLUE on POLE GREEN)  <= put_ring_on_pole  assembly.vrl:" in done.stdout
    assert "  ring blue (ring) at 20.0 220.0 0.0 on pole green\n" in done.stdout
    mine = subprocess.run(
        [sys.executable, "-m", "vrteach", "repl", "--rules", str(DATA / "more.vrl")],
        input="(wave)\n(pick_up ring blue)\n",
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    # more.vrl's wave uses the shipped primitives; assembly.vrl's pick_up is not loaded
    assert "(wave)  <= wave" in mine.stdout
    assert "GO\nGC\n" in mine.stdout
    assert "no rule matches (pick_up ring blue)" in mine.stdout


class ConsoleAgainstAModel(RuleBasedStateMachine):
    """Entries pushed into a console vs. a plain list of the commands that succeeded.

    The console's world must always be the world the accepted commands
    lead to, whatever failed in between; a failed entry prints an error and
    nothing else.
    """

    def __init__(self) -> None:
        super().__init__()
        self.out, self.err = io.StringIO(), io.StringIO()
        self.console = Repl(
            Session.open([RULES], WORLD, bare=True), stdout=self.out, stderr=self.err
        )
        self.accepted: list[str] = []

    @rule(
        command=st.sampled_from(
            [
                "(pick_up ring blue)",
                "(pick_up pole green)",
                "(put ring blue on pole green)",
                "(move_to ring blue)",
                "(put pole green on ring blue)",
                "(pick_up ring purple)",
                "(fly)",
                "(pick_up ring blue))",
            ]
        )
    )
    def enter(self, command: str) -> None:
        session = self.console.session
        assert isinstance(session, Session)
        try:
            expected = Engine(session.ruleset).expand([*self.accepted, command], self.start())
        except UserError:
            expected = None
        self.err.seek(0)
        self.err.truncate(0)
        self.console.push(command)
        if expected is None:
            assert self.err.getvalue() != ""
        else:
            assert self.err.getvalue() == ""
            self.accepted.append(command)

    @rule()
    def reset(self) -> None:
        self.console.push(":world reset")
        self.accepted = []

    def start(self) -> World:
        session = self.console.session
        assert isinstance(session, Session)
        return World.from_layout(session.layout, session.ruleset)

    @invariant()
    def the_world_is_what_the_accepted_commands_make(self) -> None:
        session = self.console.session
        assert isinstance(session, Session)
        expected = Engine(session.ruleset).expand(self.accepted, self.start()).world
        assert session.world.to_json() == expected.to_json()
        assert not self.console.done


ConsoleAgainstAModel.TestCase.settings = settings(
    max_examples=25, stateful_step_count=10, deadline=None
)
test_console_against_a_model = ConsoleAgainstAModel.TestCase


def test_the_repl_evaluates_expressions_and_sends_beside_commands() -> None:
    from vrteach.repl import Session
    from vrteach.rules import DEFAULT_RULESETS, shipped_sources
    from vrteach.world.layout import read_layouts

    layout = read_layouts("(deflayout t (part peg green (position 10 200 0) (size 20 20 60)))")[0]
    session = Session(shipped_sources(DEFAULT_RULESETS), [], layout)
    out, err = io.StringIO(), io.StringIO()
    repl = Repl(session, stdout=out, stderr=err)
    for line in ["(+ 1 2)", "[?peg_green position]", "(setq ?x 5)", "(* ?x 2)", "(GO)"]:
        repl.push(line)
    assert err.getvalue() == ""
    assert out.getvalue().splitlines()[:4] == ["3", "(vec 10.0 200.0 0.0)", "5", "10"]
    assert out.getvalue().splitlines()[4:] == ["(GO)", "└─ GO", "; vrteach program/1", "GO"]


def test_a_long_entry_is_read_once_its_brackets_balance() -> None:
    class Counting:
        def __init__(self) -> None:
            self.entered: list[int] = []

        def enter(self, forms: object) -> str:
            self.entered.append(len(forms))  # type: ignore[arg-type]
            return "done"

    session = Counting()
    out, err = io.StringIO(), io.StringIO()
    repl = Repl(session, stdout=out, stderr=err)  # type: ignore[arg-type]
    assert repl.push("(a")
    for i in range(300):
        assert repl.push(f'  (b {i} "x)") #|(|# ; )')
    assert not repl.push(")")
    assert session.entered == [1] and out.getvalue() == "done\n" and err.getvalue() == ""


def test_load_takes_a_file_of_only_defun_and_extend_class(tmp_path: Path) -> None:
    from vrteach.repl import Session
    from vrteach.rules import DEFAULT_RULESETS, shipped_sources
    from vrteach.world.layout import read_layouts

    layout = read_layouts("(deflayout t (part peg green (position 10 200 0) (size 20 20 60)))")[0]
    session = Session(shipped_sources(DEFAULT_RULESETS), [], layout)
    helpers = tmp_path / "helpers.vrl"
    helpers.write_text("(defun twice (x) (* 2 x))\n(extend-class peg (slots (tag 7)))\n")
    assert session.load(str(helpers)) == f"loaded 2 definitions from {helpers} (world reset)"
    out, err = io.StringIO(), io.StringIO()
    repl = Repl(session, stdout=out, stderr=err)
    for line in ["(twice 4)", "[?peg_green tag]"]:
        repl.push(line)
    assert (out.getvalue().splitlines(), err.getvalue()) == (["8", "7"], "")
    empty = tmp_path / "empty.vrl"
    empty.write_text("; nothing\n")
    with pytest.raises(UserError) as info:
        session.load(str(empty))
    assert info.value.message == (
        f"{empty}: no defrule, defclass, extend-class, defprimitive, defun or deflayout here"
    )
