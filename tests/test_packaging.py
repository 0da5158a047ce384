"""A plain (non-editable) install ships the grammar and the rulesets inside the package."""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import sysconfig
import time
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    (path,) = out.glob("vrteach-*.whl")
    return path


def test_wheel_contains_grammar_and_rulesets(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "vrteach/_data/grammar/vrteach.lark" in names
    for ruleset in ("parts.vrl", "movemaster.vrl", "assembly.vrl", "pick-and-place.vrl"):
        assert f"vrteach/_data/rulesets/{ruleset}" in names
    assert any(n.startswith("vrteach/_data/rulesets/layouts/") for n in names)
    assert "vrteach/py.typed" in names


def test_wheel_contains_the_workspace_page(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    static = "vrteach/workspace/static/"
    for name in ("index.html", "app.js", "scene.js", "style.css", "vendor/three/SHA256SUMS"):
        assert static + name in names, name
    assert static + "vendor/three/three.module.min.js" in names


def test_installed_copy_reads_and_expands_outside_the_checkout(wheel: Path, tmp_path: Path) -> None:
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    code = (
        "import vrteach, vrteach.resources as r\n"
        "from vrteach.rules import default_ruleset\n"
        f"assert str(r.grammar_path()).startswith({str(site)!r}), r.grammar_path()\n"
        "print(vrteach.to_text(vrteach.read_one('(pick_up PEG GREEN)')))\n"
        "print(len(default_ruleset().rules) > 5)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    done = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=env,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == "(pick_up PEG GREEN)\nTrue\n"


# --- the done-when test: a user's own task, end to end, from the installed wheel ----------

OWN_TEACH = """
(deflayout stack-teach
  (table (size 600 400))
  (gripper (position 0 150 200) (opening 60) (finger 10 20 40))
  (part block red (position -80 260 0) (size 40 40 40))
  (part block blue (position 80 300 0) (size 44 44 40)))

(defscript stack
  (layout stack-teach)
  (pick_up BLOCK RED)
  (put BLOCK RED on BLOCK BLUE))
"""

OWN_TASK = """
(deflayout stack-task
  (table (size 600 400))
  (part block red (position 100 240 0) (size 40 40 38))
  (part block blue (position -60 320 0) (size 46 46 40)))
"""

LINK = re.compile(r"\]\(([^)]+)\)")


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv outside the checkout holding the wheel (its dependencies: the test venv's)."""
    venv = tmp_path_factory.mktemp("venv") / "env"
    subprocess.run(
        [sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120
    )
    python = venv / "bin" / "python"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "-q",
            "--no-deps",
            str(wheel),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    # Dependencies (lark, numpy, OpenCV) come from the test venv as a plain path: its .pth
    # files are not run there, so the editable checkout does not come along.
    purelib = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    (Path(purelib) / "test-deps.pth").write_text(
        sysconfig.get_paths()["purelib"] + "\n", encoding="utf-8"
    )
    return venv


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return {**env, "COLUMNS": "100"}


def test_own_task_from_the_installed_wheel_interrupted_and_resumed(
    installed: Path, tmp_path: Path
) -> None:
    vrteach = str(installed / "bin" / "vrteach")

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [vrteach, *args],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            env=_env(),
            timeout=300,
            check=False,
        )

    listing = run("list")
    assert listing.returncode == 0, listing.stderr
    assert listing.stdout.splitlines()[-1].startswith(f"in {installed}/"), listing.stdout
    assert run("init", "proj").returncode == 0
    proj = tmp_path / "proj"
    (proj / "stack-teach.vrl").write_text(OWN_TEACH)
    (proj / "stack-task.vrl").write_text(OWN_TASK)
    demo = subprocess.run(
        [vrteach, "simulate-demo", "stack-teach.vrl", "-o", "stack.glove.jsonl", "--seed", "2"],
        capture_output=True,
        text=True,
        cwd=proj,
        env=_env(),
        timeout=120,
        check=False,
    )
    assert demo.returncode == 0, demo.stderr
    teach = [
        vrteach,
        "teach",
        "--demo",
        "stack.glove.jsonl",
        "--layout",
        "stack-teach.vrl",
        "--task-layout",
        "stack-task.vrl",
        "--rules",
        "rules.vrl",
        "--out",
        "taught",
    ]
    journal = proj / "taught" / "journal.jsonl"
    # Three times slower than the arm: on a loaded machine the run must still be moving when the
    # interrupt arrives (at real time the 9-line program sometimes ended first).
    slow_robot = "movemaster+sim://?time_scale=3"
    slow = subprocess.Popen(
        [*teach, "--robot", slow_robot],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=proj,
        env=_env(),
    )
    try:
        for _ in range(3000):  # until the first program line is confirmed (≤ 60 s)
            if journal.is_file() and '"index":0,"state":"complete"' in journal.read_text():
                break
            if slow.poll() is not None:
                pytest.fail(f"teach ended before the interrupt:\n{slow.communicate()[1]}")
            time.sleep(0.02)
        # The program the resume needs is on disk before the run sends anything.
        assert (proj / "taught" / "program.rvm").is_file()
        slow.send_signal(signal.SIGINT)
        _, err = slow.communicate(timeout=60)
    finally:
        if slow.poll() is None:
            slow.kill()
    assert slow.returncode == 1, err
    assert "stage run failed:\ninterrupted after " in err
    hint = next(line for line in err.splitlines() if line.startswith("hint: resume with: "))
    resume = shlex.split(hint.removeprefix("hint: resume with: "))
    assert resume[0] == "vrteach" and resume[-1] == "--resume"
    # The hint names a command that exists: run it (without the motion time).
    resume = [vrteach, *resume[1:]]
    resume[resume.index(slow_robot)] = "movemaster+sim://?time_scale=0"
    done = subprocess.run(
        resume, capture_output=True, text=True, cwd=proj, env=_env(), timeout=300, check=False
    )
    assert done.returncode == 0, done.stderr
    assert "== run on movemaster+sim://?time_scale=0 (resumed)" in done.stdout
    # The simulated cell is where the interrupted run left it: the resumed run finishes the task.
    assert "   ok   (put BLOCK RED on BLOCK BLUE): block red on block blue\n" in done.stdout
    events = [json.loads(line) for line in journal.read_text().splitlines()]
    starts = [e for e in events if e.get("event") == "start"]
    assert [s["resume"] for s in starts] == [False, True]
    summary = (proj / "taught" / "summary.md").read_text()
    links = LINK.findall(summary)
    for picture in ("storyboard.png", "cell.png", "cell-depth-preview.png", "network.png"):
        assert picture in links, picture
    for name in ("program.rvm", "program.json", "journal.jsonl", "network.dot", "plan.json"):
        assert name in links, name
    for link in links:
        assert (proj / "taught" / link).is_file(), link
