"""``vrteach simulate-demo`` and ``vrteach recognise``, run as a user would."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2

from vrteach.resources import ruleset_path
from vrteach.teach.storyboard import LEGEND_HEIGHT


def vrteach(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "vrteach", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=120,
    )


def test_simulate_then_recognise_a_case(tmp_path: Path) -> None:
    sim = vrteach(
        "simulate-demo", "rings-on-pole", "-o", "rings.glove.jsonl", "--seed", "4", cwd=tmp_path
    )
    assert sim.returncode == 0, sim.stderr
    assert sim.stdout.startswith("wrote ") and sim.stdout.endswith(
        " Hz) of rings-on-pole over rings-on-pole-teach to rings.glove.jsonl\n"
    )
    rec = vrteach(
        "recognise", "rings.glove.jsonl", "--layout", "rings-on-pole", "--storyboard", "rings.png",
        cwd=tmp_path,
    )  # fmt: skip
    assert (rec.returncode, rec.stderr) == (0, "")
    assert rec.stdout == (
        "(pick_up RING BLUE)\n"
        "(put RING BLUE on POLE GREEN)\n"
        "(pick_up RING RED)\n"
        "(put RING RED on POLE GREEN)\n"
    )
    image = cv2.imread(str(tmp_path / "rings.png"))
    assert image.shape == (428 + LEGEND_HEIGHT, 4 * 360 + 3 * 4, 3)  # frames, the legend


def test_script_file_with_its_layout_and_json_report(tmp_path: Path) -> None:
    path = str(ruleset_path("layouts/block-on-blocks-teach.vrl"))
    sim = vrteach("simulate-demo", path, "-o", "d.glove.jsonl", "--noise", "0.8", cwd=tmp_path)
    assert sim.returncode == 0, sim.stderr
    rec = vrteach(
        "recognise", "d.glove.jsonl", "--layout", path, "--json", "--recogniser", "centroid",
        cwd=tmp_path,
    )  # fmt: skip
    assert rec.returncode == 0, rec.stderr
    report = json.loads(rec.stdout)
    assert report["commands"] == [
        "(pick_up BLOCK YELLOW)",
        "(put BLOCK YELLOW on BLOCK RED and BLOCK GREEN)",
    ]
    assert (report["recogniser"], report["complete"], report["dropped"]) == ("centroid", True, 0)
    assert {e["symbol"] for e in report["events"]} == {"close", "open", "moving"}


def test_incomplete_and_malformed_streams_exit_1(tmp_path: Path) -> None:
    assert (
        vrteach("simulate-demo", "peg-in-hole", "-o", "p.glove.jsonl", cwd=tmp_path).returncode == 0
    )
    lines = (tmp_path / "p.glove.jsonl").read_text().splitlines()
    (tmp_path / "cut.glove.jsonl").write_text("\n".join(lines[:300]) + "\n")
    rec = vrteach("recognise", "cut.glove.jsonl", "--layout", "peg-in-hole", cwd=tmp_path)
    assert rec.returncode == 1
    assert rec.stdout == "(pick_up PEG GREEN)\n"
    t_end = json.loads(lines[299])["t"]
    assert rec.stderr == (
        f"cut.glove.jsonl: the demonstration ends at t = {t_end:.2f} s in state q2 "
        "(holding a part in open space), not in a final state (q0, q1)\n"
    )
    ok = vrteach(
        "recognise", "cut.glove.jsonl", "--layout", "peg-in-hole", "--allow-incomplete",
        cwd=tmp_path,
    )  # fmt: skip
    assert ok.returncode == 0

    bad = [*lines[:10], lines[10].replace('"fingers": [', '"fingers": [1.0, '), *lines[11:]]
    (tmp_path / "bad.glove.jsonl").write_text("\n".join(bad) + "\n")
    rec = vrteach("recognise", "bad.glove.jsonl", "--layout", "peg-in-hole", cwd=tmp_path)
    assert rec.returncode == 1 and rec.stdout == ""
    first = rec.stderr.splitlines()[0]
    column = bad[10].index('"fingers"') + 1
    assert first == f"bad.glove.jsonl:11:{column}: 'fingers' has 11 finger angles, expected 10"
    dropped = vrteach(
        "recognise", "bad.glove.jsonl", "--layout", "peg-in-hole", "--drop-bad-lines",
        cwd=tmp_path,
    )  # fmt: skip
    assert dropped.returncode == 0
    assert dropped.stdout == "(pick_up PEG GREEN)\n(put PEG GREEN into HOLE RED)\n"
    assert dropped.stderr == "note: dropped 1 malformed line(s)\n"


def test_unknown_names_are_user_errors(tmp_path: Path) -> None:
    rec = vrteach("recognise", "x.glove.jsonl", "--layout", "peg-in-hole", cwd=tmp_path)
    assert (rec.returncode, rec.stderr) == (1, "x.glove.jsonl: no such file\n")
    sim = vrteach("simulate-demo", "nothing.vrl", "-o", "x.jsonl", cwd=tmp_path)
    assert (sim.returncode, sim.stderr) == (1, "nothing.vrl: no such file\n")
