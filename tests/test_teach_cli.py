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


def test_regrips_are_noted_with_their_line_and_the_grid_is_an_option(tmp_path: Path) -> None:
    sim = vrteach(
        "simulate-demo", "bridge", "-o", "b.glove.jsonl", "--operator", "hard",
        "--regrasp", "1", "--seed", "2", cwd=tmp_path,
    )  # fmt: skip
    assert sim.returncode == 0, sim.stderr
    rec = vrteach("recognise", "b.glove.jsonl", "--layout", "bridge", cwd=tmp_path)
    assert rec.returncode == 0, rec.stderr
    commands = rec.stdout.splitlines()
    assert len(commands) == 8 and commands[0] == "(pick_up BLOCK BLUE)"
    notes = rec.stderr.splitlines()
    assert notes and all(n.startswith("note: b.glove.jsonl: line ") for n in notes)
    regrips = [n for n in notes if n.endswith("gripped again: a re-grip, no command")]
    assert regrips, notes
    # The line named is the sample's line in the file.
    lines = (tmp_path / "b.glove.jsonl").read_text().splitlines()
    number = int(regrips[0].split("line ")[1].split(" ")[0])
    t = float(regrips[0].split("(t = ")[1].split(" s)")[0])
    assert abs(json.loads(lines[number - 1])["t"] - t) < 0.006
    table = [c for c in commands if " on TABLE at " in c]
    assert table and any(not c.endswith("0.0)") for c in table)  # 1 mm, not a 10 mm grid
    snapped = vrteach(
        "recognise", "b.glove.jsonl", "--layout", "bridge", "--grid", "10", cwd=tmp_path
    )
    assert snapped.returncode == 0, snapped.stderr
    for c in snapped.stdout.splitlines():
        if " on TABLE at " in c:
            x, y = (float(v) for v in c.rstrip(")").split()[-2:])
            assert x % 10 == 0 and y % 10 == 0
    bad = vrteach(
        "recognise", "b.glove.jsonl", "--layout", "bridge", "--tracker-noise", "-1", cwd=tmp_path
    )
    assert (bad.returncode, bad.stderr) == (
        1,
        "the tracker noise must be a non-negative number of mm, not -1.0\n",
    )


def test_a_byte_that_is_not_utf8_is_a_bad_line(tmp_path: Path) -> None:
    assert (
        vrteach("simulate-demo", "peg-in-hole", "-o", "p.glove.jsonl", cwd=tmp_path).returncode == 0
    )
    raw = (tmp_path / "p.glove.jsonl").read_bytes().split(b"\n")
    raw[20] = raw[20].replace(b'"pos"', b'"p\xf6s"')
    (tmp_path / "latin.glove.jsonl").write_bytes(b"\n".join(raw))
    rec = vrteach("recognise", "latin.glove.jsonl", "--layout", "peg-in-hole", cwd=tmp_path)
    assert rec.returncode == 1 and rec.stdout == ""
    column = raw[20].index(b"\xf6") + 1
    assert rec.stderr.splitlines()[0] == (
        f"latin.glove.jsonl:21:{column}: line 21 is not UTF-8 text (a bad byte at column {column})"
    )
    dropped = vrteach(
        "recognise", "latin.glove.jsonl", "--layout", "peg-in-hole", "--drop-bad-lines",
        cwd=tmp_path,
    )  # fmt: skip
    assert dropped.returncode == 0
    assert dropped.stdout == "(pick_up PEG GREEN)\n(put PEG GREEN into HOLE RED)\n"
    assert dropped.stderr.splitlines()[0] == "note: dropped 1 malformed line(s)"
