"""Every code example in README.md and docs/ runs.

* ```python blocks are executed in order, one namespace per file, in a fresh
  temporary folder (so examples may write files).
* ```lisp / ```vrl blocks must read without error (they are DSL text); a block
  whose first line is ``; error`` must fail to read.
* ```sh / ```console blocks: every line starting with ``vrteach`` (or ``$ vrteach``)
  is run as a subprocess in the same folder (where ``rulesets/`` is the shipped
  folder, as in a checkout) and must exit 0, unless the line
  ends in ``# exits N``. ``make …`` lines are skipped (the suite runs make test
  itself, and the demo has its own test).
* In a ```console block the lines after a ``$ vrteach …`` line, up to the next
  ``$`` line, are that command's output as shown to the reader (stdout, then
  stderr) and must be what it prints, line by line and column by column (trailing
  blanks aside). A line ``…`` stands for any number of lines; a line ending in
  ``…`` for any line that starts with the text before it. A session whose lines
  start with a prompt (``vrteach>``, ``rv-m1>``) is interactive and only run.
  A ``cd DIR`` line changes the folder the following commands run in.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from vrteach.lang.errors import ReadError
from vrteach.lang.reader import read

ROOT = Path(__file__).resolve().parent.parent
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
SCRATCH = ("tutorial.md", "README.md")
FENCE = re.compile(r"^```(\w+)[^\n]*\n(.*?)^```", re.S | re.M)


def blocks(path: Path) -> list[tuple[str, str, int]]:
    text = path.read_text(encoding="utf-8")
    return [
        (m.group(1), m.group(2), text.count("\n", 0, m.start()) + 1) for m in FENCE.finditer(text)
    ]


@pytest.mark.parametrize("path", DOCS, ids=[p.name for p in DOCS])
def test_examples_run(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    # Examples may name the shipped files as a reader in a checkout would; the tutorial and
    # the README must work in a scratch folder (shipped files by name).
    if path.name not in SCRATCH:
        (tmp_path / "rulesets").symlink_to(ROOT / "rulesets", target_is_directory=True)
    namespace: dict[str, object] = {"__name__": f"docs_{path.stem}"}
    env = {**os.environ, "COLUMNS": "100"}
    for lang, code, line in blocks(path):
        where = f"{path.name}:{line}"
        if lang == "python":
            try:
                exec(compile(code, where, "exec"), namespace)
            except Exception as exc:  # pragma: no cover - the failure message is the point
                pytest.fail(f"{where}: the example raised {type(exc).__name__}: {exc}")
        elif lang in ("lisp", "vrl"):
            expect_error = code.lstrip().startswith("; error")
            try:
                read(code, where)
            except ReadError as exc:
                if not expect_error:
                    pytest.fail(f"{where}: the example does not read:\n{exc.render()}")
            else:
                if expect_error:
                    pytest.fail(f"{where}: the example was meant to fail to read")
        elif lang in ("sh", "console", "shell", "bash"):
            for offset, command, shown in commands(code, lang):
                where = f"{path.name}:{line + 1 + offset}"
                if command.startswith("cd "):
                    os.chdir(shlex.split(command)[1])  # monkeypatch.chdir restores the folder
                    continue
                expected = 0
                marker = re.search(r"#\s*exits\s+(\d+)\s*$", command)
                if marker:
                    expected = int(marker.group(1))
                    command = command[: marker.start()].strip()
                elif "#" in command:
                    command = command.split(" #", 1)[0].strip()
                argv = [sys.executable, "-m", "vrteach", *shlex.split(command)[1:]]
                done = subprocess.run(
                    argv, capture_output=True, text=True, env=env, timeout=300, check=False
                )
                if done.returncode != expected:
                    pytest.fail(
                        f"{where}: `{command}` exited {done.returncode}, expected {expected}\n"
                        f"stdout:\n{done.stdout[-2000:]}\nstderr:\n{done.stderr[-2000:]}"
                    )
                if shown and not any(s.startswith(PROMPTS) for s in shown):
                    problem = compare(shown, (done.stdout + done.stderr).splitlines())
                    if problem is not None:
                        pytest.fail(f"{where}: `{command}`: the output shown drifted: {problem}")


PROMPTS = ("vrteach> ", "rv-m1> ")


def commands(code: str, lang: str) -> list[tuple[int, str, list[str]]]:
    """The ``vrteach`` (and ``cd``) commands of a shell block: (line offset, command, output
    shown)."""
    out: list[tuple[int, str, list[str]]] = []
    shown: list[str] | None = None
    for offset, raw in enumerate(code.splitlines()):
        prompt = raw.startswith("$ ")
        command = raw.strip().removeprefix("$ ").strip()
        if command.startswith(("vrteach ", "cd ")) and (prompt or lang != "console"):
            shown = []
            out.append((offset, command, shown))
        elif prompt:
            shown = None
        elif lang == "console" and shown is not None:
            shown.append(raw.rstrip())
    return out


def compare(shown: list[str], real: list[str]) -> str | None:
    """Why ``real`` does not match ``shown`` (``…`` lines and line ends), or ``None``."""
    real = [r.rstrip() for r in real]

    def match(i: int, j: int) -> bool:
        if i == len(shown):
            return j == len(real)
        if shown[i] == "…":
            return any(match(i + 1, k) for k in range(j, len(real) + 1))
        if j == len(real):
            return False
        want = shown[i]
        ok = real[j].startswith(want[:-1]) if want.endswith("…") else real[j] == want
        return ok and match(i + 1, j + 1)

    if match(0, 0):
        return None
    for i, want in enumerate(shown):  # the first line that differs, for the message
        if want == "…" or i >= len(real):
            break
        ok = real[i].startswith(want[:-1]) if want.endswith("…") else real[i] == want
        if not ok:
            return f"line {i + 1} shown as\n  {want!r}\nbut is\n  {real[i]!r}"
    return "shown:\n" + "\n".join(shown) + "\nreal:\n" + "\n".join(real)


def test_compare_finds_a_drifting_line_or_column() -> None:
    real = ["a: 1", "b: 2", "c: 3"]
    assert compare(["a: 1", "b: 2", "c: 3"], real) is None
    assert compare(["a: 1", "…", "c: 3"], real) is None
    assert compare(["a: …", "b: 2", "c: 3"], real) is None
    assert compare(["…"], real) is None
    assert (
        compare(["a: 1", "b:  2", "c: 3"], real) == "line 2 shown as\n  'b:  2'\nbut is\n  'b: 2'"
    )
    assert compare(["a: 1", "b: 2"], real) is not None  # a line missing from what is shown
    assert compare(["a: 1", "…", "d: 4"], real) is not None


def test_commands_take_the_output_after_a_prompt_line() -> None:
    code = "$ vrteach eval 1\n1\n$ ls\nx\n$ vrteach eval 2  # exits 0\n2\n"
    assert commands(code, "console") == [
        (0, "vrteach eval 1", ["1"]),
        (4, "vrteach eval 2  # exits 0", ["2"]),
    ]
    assert commands("vrteach eval 1\nfoo\n", "sh") == [(0, "vrteach eval 1", [])]
