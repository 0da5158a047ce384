"""A plain (non-editable) install ships the grammar and the rulesets inside the package."""

from __future__ import annotations

import os
import subprocess
import sys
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
