"""Shipped names everywhere, ``vrteach list`` / ``init``, ``--help`` texts, the list options,
atomic writes with the umask, ``plan --commands-out`` → ``expand``, ``run``'s URL check."""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import stat
from pathlib import Path

import pytest

from vrteach.cli.help import EXAMPLES
from vrteach.cli.main import build_parser, main
from vrteach.lang.reader import read_file
from vrteach.resources import (
    ResourceError,
    atomic_write,
    catalogue,
    data_dir,
    resolve,
    shipped_cases,
)
from vrteach.teach import CASES

LAYOUTS = data_dir("rulesets") / "layouts"


def vrteach(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


# --- the resolver -------------------------------------------------------------------------


def test_resolve_names_every_kind_of_shipped_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # not the checkout: rulesets/… does not exist here
    assert resolve("bridge", "layout") == LAYOUTS / "bridge-teach.vrl"
    assert resolve("bridge-task", "layout") == LAYOUTS / "bridge-task.vrl"
    assert resolve("bridge-task.vrl", "layout") == LAYOUTS / "bridge-task.vrl"
    assert resolve("rulesets/layouts/bridge-task.vrl", "layout") == LAYOUTS / "bridge-task.vrl"
    assert resolve("assembly", "rules") == data_dir("rulesets") / "assembly.vrl"
    assert resolve("peg-in-hole", "script") == LAYOUTS / "peg-in-hole-teach.vrl"
    assert shipped_cases() == sorted(CASES)


def test_an_existing_path_wins_over_a_shipped_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("bridge-task").write_text("(deflayout mine (table (size 600 400)))")
    assert resolve("bridge-task", "layout") == Path("bridge-task")


def test_an_unknown_name_lists_what_is_shipped() -> None:
    with pytest.raises(ResourceError) as info:
        resolve("brige-task", "layout")
    text = info.value.render()
    assert text.startswith("brige-task: no such file, and no shipped layout of that name\n")
    assert "hint: shipped layouts: block-on-blocks, bridge, peg-in-hole, rings-on-pole," in text
    assert "bridge-task" in text and "`vrteach list`" in text


def test_a_missing_path_is_only_a_missing_file() -> None:
    with pytest.raises(ResourceError) as info:
        resolve("cells/nothing.vrl", "layout")
    assert info.value.render() == "cells/nothing.vrl: no such file"


@pytest.mark.parametrize(
    "argv",
    [
        ["expand", "--world", "peg-in-hole-task", "(pick_up peg green)"],
        ["expand", "--rules", "assembly", "--world", "bridge-task", "(pick_up block red)"],
        ["plan", "bridge", "--layout", "bridge-task", "--teach", "bridge"],
        ["check", "--base", "--world", "peg-in-hole-teach", "assembly"],
        ["read", "parts"],
    ],
    ids=["expand-world", "expand-rules", "plan", "check", "read"],
)
def test_commands_take_shipped_names(capsys: pytest.CaptureFixture[str], argv: list[str]) -> None:
    status, out, err = vrteach(capsys, *argv)
    assert (status, err) == (0, "")
    assert out


def test_render_cell_takes_a_name_and_writes_with_the_umask(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    old = os.umask(0o027)
    try:
        status, out, _ = vrteach(
            capsys, "render-cell", "bridge-task", "-o", str(tmp_path / "c.png"), "--seed", "1"
        )
    finally:
        os.umask(old)
    assert status == 0 and out.endswith(f"wrote {tmp_path / 'c.png'}\n")
    assert stat.S_IMODE((tmp_path / "c.png").stat().st_mode) == 0o640


def test_atomic_write_replaces_whole_and_leaves_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "out.txt"
    target.write_text("old")
    atomic_write(target, "new text\n")
    assert target.read_text() == "new text\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]
    with pytest.raises(ResourceError) as info:
        atomic_write(tmp_path / "no-dir" / "x.txt", b"x")
    assert info.value.render().startswith(f"{tmp_path / 'no-dir' / 'x.txt'}: cannot write: ")


# --- list and init ---------------------------------------------------------------------------


def test_list_prints_every_shipped_name_and_where(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = vrteach(capsys, "list")
    assert status == 0
    lines = out.splitlines()
    assert lines[0] == "cases (a teaching layout and the operator's script):"
    assert lines[-1] == f"in {data_dir('rulesets')}"
    for entry in catalogue():
        assert any(line.split()[:1] == [entry.name] for line in lines), entry.name
    status, out, _ = vrteach(capsys, "list", "--json", "--kind", "rules")
    data = json.loads(out)
    assert [d["name"] for d in data] == ["assembly", "movemaster", "parts"]
    assert all(Path(d["path"]).is_file() for d in data)


def test_init_copies_a_project_and_never_overwrites(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    project = tmp_path / "mine"
    status, out, _ = vrteach(capsys, "init", str(project))
    assert status == 0
    assert (
        out.splitlines()[0]
        == f"wrote teach.vrl, task.vrl, rules.vrl, README.md to {project}/; next:"
    )
    assert sorted(p.name for p in project.iterdir()) == [
        "README.md",
        "rules.vrl",
        "task.vrl",
        "teach.vrl",
    ]
    assert all(read_file(project / n) for n in ("teach.vrl", "task.vrl", "rules.vrl"))
    (project / "teach.vrl").write_text("; mine")
    status, _, err = vrteach(capsys, "init", str(project))
    assert status == 1
    assert err.startswith(f"{project}: already has teach.vrl, task.vrl, rules.vrl, README.md;")
    assert (project / "teach.vrl").read_text() == "; mine"


# --- the command line --------------------------------------------------------------------


def test_rules_does_not_swallow_the_command(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    rules = tmp_path / "r.vrl"
    rules.write_text('(defrule my_approach "x" (pattern (approach_twice ?A)) (into (SP ?A)))')
    status, out, err = vrteach(
        capsys, "expand", "--rules", "assembly", "--rules", str(rules), "(approach_twice 3)"
    )
    assert (status, err) == (0, "")
    assert out == "; vrteach program/1\nSP 3\n"


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


@pytest.mark.parametrize("name", sorted(_subcommands()))
def test_every_help_has_an_example_and_states_every_default(name: str) -> None:
    parser = _subcommands()[name]
    text = parser.format_help()
    assert "\nexample:\n  vrteach " in text, name
    for action in parser._actions:
        if not action.option_strings or action.help == argparse.SUPPRESS:
            continue
        assert action.help, f"{name} {action.option_strings[0]} has no help"
        trivial = action.default in (None, False, [], argparse.SUPPRESS)
        if action.option_strings[0] != "-h" and not trivial:
            shown = parser.formatter_class(name)._get_help_string(action)  # as --help has it
            assert "default" in shown, f"{name} {action.option_strings[0]}: {shown}"


def test_plan_writes_commands_that_expand_reads(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    planned = tmp_path / "planned.vrl"
    status, _, _ = vrteach(
        capsys,
        "plan",
        "bridge",
        "--layout",
        "bridge-task",
        "--teach",
        "bridge",
        "--commands-out",
        str(planned),
    )
    assert status == 0
    lines = planned.read_text().splitlines()
    assert lines[5] == "(put BLOCK YELLOW on TABLE at 0.0 300.0)"  # replanned before GREEN
    assert lines[7] == "(put BLOCK GREEN on BLOCK BLUE and BLOCK RED)"
    status, out, err = vrteach(capsys, "expand", "--world", "bridge-task", str(planned))
    assert (status, err) == (0, "")
    assert out.startswith("; vrteach program/1\nMP ")


def test_run_checks_the_robot_url_before_the_program(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    program = tmp_path / "p.rvm"
    program.write_text("this is not a program\n")
    status, _, err = vrteach(capsys, "run", str(program), "--robot", "foo://")
    assert status == 1
    assert err == (
        "unknown robot URL scheme 'foo'\n"
        "hint: use movemaster:///dev/ttyUSB0, movemaster+sim:// or sim://\n"
    )


# --- vrteach teach --out -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def project(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("teach") / "proj"
    assert main(["init", str(folder)]) == 0
    demo = str(folder / "demo.glove.jsonl")
    assert main(["simulate-demo", str(folder / "teach.vrl"), "-o", demo, "--seed", "1"]) == 0
    return folder


def _teach(project: Path, *extra: str) -> list[str]:
    return [
        "teach",
        "--demo",
        str(project / "demo.glove.jsonl"),
        "--layout",
        str(project / "teach.vrl"),
        "--task-layout",
        str(project / "task.vrl"),
        "--rules",
        str(project / "rules.vrl"),
        *extra,
    ]


def test_the_started_project_teaches_as_it_is(
    capsys: pytest.CaptureFixture[str], project: Path
) -> None:
    out_dir = project / "taught"
    status, out, err = vrteach(capsys, *_teach(project, "--out", str(out_dir)))
    assert status == 0, err
    assert "== run on movemaster+sim://?time_scale=0\n" in out
    assert "completed: 20 program lines, 265 wire commands confirmed, journal " in out
    assert "   ok   (put PEG GREEN into HOLE RED): peg green inserted in hole red\n" in out
    assert "[1/20] MP " in err  # the run's progress, as vrteach run shows it
    assert err.endswith(f"files and summary in {out_dir}/summary.md\n")
    assert (out_dir / "commands.txt").read_text().splitlines() == [
        "(pick_up PEG GREEN)",
        "(put PEG GREEN into HOLE RED)",
        "(pick_up BLOCK BLUE)",
        "(put BLOCK BLUE on TABLE at 200.0 329.0)",  # where the hand let it go (1 mm)
    ]
    summary = (out_dir / "summary.md").read_text()
    assert summary.startswith("# vrteach teach: demo.glove.jsonl\n\n2/2 checks pass; ")
    links = re.findall(r"\]\(([^)]+)\)", summary)
    assert {p.name for p in out_dir.glob("*.png")} <= set(links)
    assert all((out_dir / link).is_file() for link in links)


def test_teach_resume_needs_a_journal(capsys: pytest.CaptureFixture[str], project: Path) -> None:
    status, _, err = vrteach(capsys, *_teach(project, "--resume"))
    assert status == 1
    assert err == (
        "--resume needs --out or --journal\n"
        "hint: resume with the same --out DIR (or --journal FILE) as the interrupted run\n"
    )


def test_teach_checks_the_robot_url_first(capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = vrteach(
        capsys, "teach", "--demo", "none.jsonl", "--layout", "none.vrl", "--robot", "foo://"
    )
    assert status == 1
    assert err.startswith("unknown robot URL scheme 'foo'\n")


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_every_example_parses(name: str) -> None:
    parser = build_parser()
    for example in EXAMPLES[name]:
        argv = shlex.split(example, comments=True)
        assert argv[0] == "vrteach"
        if argv[1:] and argv[-1] != "--help":
            args = parser.parse_args(argv[1:])
            assert args.command == argv[1]


def test_a_resumed_simulated_run_meets_the_cell_the_journal_left(tmp_path: Path) -> None:
    from vrteach.pipeline import resumed_cell
    from vrteach.robot import run_program
    from vrteach.rules import Engine, default_ruleset
    from vrteach.world.layout import load_layout
    from vrteach.world.state import World

    layout = load_layout(resolve("peg-in-hole-task", "layout"))
    rules = default_ruleset()
    commands = ["(pick_up peg green)", "(put peg green into hole red)"]
    program = Engine(rules).expand(commands, World.from_layout(layout, rules)).program
    journal = tmp_path / "run.jsonl"
    done = run_program(program, "sim://", layout=layout, journal=journal)
    assert done.scene is not None and done.scene["parts"][0]["inserted_in"] == "hole red"
    options = resumed_cell(journal, "sim://", layout)
    assert options["controller"].scene_json() == done.scene
    assert resumed_cell(journal, "movemaster:///dev/ttyUSB0", layout) == {}


def test_an_interrupted_run_names_the_command_that_resumes_it(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from vrteach.cli import robot_commands
    from vrteach.robot.errors import InterruptedRun

    def interrupted(*args: object, **kwargs: object) -> None:
        raise InterruptedRun("interrupted after 'GC'; the journal is intact", code="x")

    monkeypatch.setattr(robot_commands, "run_program", interrupted)
    program = tmp_path / "p.rvm"
    program.write_text("; vrteach program/1\nGC\n")
    journal = str(tmp_path / "j.jsonl")
    status, _, err = vrteach(
        capsys,
        "run",
        str(program),
        "--robot",
        "sim://",
        "--layout",
        "bridge-task",
        "--journal",
        journal,
    )
    assert status == 1
    assert err.splitlines()[-1] == (
        f"hint: resume with: vrteach run {program} --robot sim:// --layout bridge-task "
        f"--resume {journal}"
    )
    status, _, err = vrteach(capsys, "run", str(program), "--robot", "sim://")
    assert err.splitlines()[-1] == (
        "hint: the journal was kept in memory only: give --journal FILE to resume"
    )
