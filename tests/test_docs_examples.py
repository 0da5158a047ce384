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
FENCE = re.compile(r"^```(\w+)[^\n]*\n(.*?)^```", re.S | re.M)


def blocks(path: Path) -> list[tuple[str, str, int]]:
    text = path.read_text(encoding="utf-8")
    return [
        (m.group(1), m.group(2), text.count("\n", 0, m.start()) + 1) for m in FENCE.finditer(text)
    ]


@pytest.mark.parametrize("path", DOCS, ids=[p.name for p in DOCS])
def test_examples_run(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    # Examples name the shipped files as a reader in a checkout would.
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
            for raw in code.splitlines():
                command = raw.strip().removeprefix("$ ").strip()
                if not command.startswith("vrteach "):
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
