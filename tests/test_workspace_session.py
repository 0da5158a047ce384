"""The workspace session headless: the same commands as `recognise`, a recording written
as it goes, undo, save, the run on the arm twin, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vrteach.teach import demonstrate, recognise
from vrteach.teach.glove import read_glove
from vrteach.teach.session import CASES, load_case
from vrteach.workspace.errors import ProtocolError, WorkspaceError
from vrteach.workspace.session import Session, choose_layout
from vrteach.workspace.twin import run_task


def _session(case: str, tmp: Path) -> Session:
    return Session(choose_layout(case), tmp)


@pytest.mark.parametrize("case", CASES)
def test_streamed_commands_equal_recognise_on_the_recorded_file(case: str, tmp_path: Path) -> None:
    session = _session(case, tmp_path)
    stream = demonstrate(case, seed=4)
    live: list[str] = []
    for sample in stream:
        live += [m["text"] for m in session.push_sample(sample) if m["type"] == "command"]
    on_disk = read_glove(session.recording.path)
    assert len(on_disk) == len(stream)
    again = recognise(on_disk, load_case(case).layout)
    assert live == again.texts()
    assert len(live) == len(load_case(case).script.commands)
    session.close()


def test_recording_is_on_disk_after_every_sample(tmp_path: Path) -> None:
    session = _session("peg-in-hole", tmp_path)
    stream = demonstrate("peg-in-hole", seed=1)
    for i, sample in enumerate(stream):
        session.push_sample(sample)
        if i % 97 == 0:
            lines = session.recording.path.read_text("utf-8").splitlines()
            assert len(lines) == i + 2  # the header and every sample so far
            assert json.loads(lines[-1]) == sample.to_json()
    text = (session.folder / "commands.txt").read_text("utf-8")
    assert text == "pick_up PEG GREEN\nput PEG GREEN into HOLE RED\n"
    session.close()


def test_folders_are_numbered_per_session(tmp_path: Path) -> None:
    a, b = _session("bridge", tmp_path), _session("bridge", tmp_path)
    assert (a.folder.name, b.folder.name) == ("bridge-teach-001", "bridge-teach-002")
    a.close()
    b.close()


def test_undo_cuts_the_recording_back_and_restores_the_scene(tmp_path: Path) -> None:
    session = _session("bridge", tmp_path)
    stream = demonstrate("bridge", seed=3)
    before_last: dict[str, object] | None = None
    for sample in stream:
        session.push_sample(sample)
        if len(session.live.commands) == 7 and before_last is None:
            before_last = {st.name: st.position for st in session.scene}
    full = recognise(session.stream(), load_case("bridge").layout).texts()
    reply = session.undo()
    assert reply["removed"] == full[7][1:-1]  # the paper's notation of the last command
    assert full[7].startswith("(put BLOCK YELLOW on TABLE at ")
    assert [c["text"] for c in reply["commands"]] == full[:7]
    assert reply["epoch"] == 1 and reply["state"] == "q3"
    assert session.scene.holding == ("block", "yellow")
    # The parts other than the held one stand where they stood before the last command.
    for st_ in session.scene:
        if not st_.held:
            assert before_last is not None and st_.position == before_last[st_.name]
    on_disk = read_glove(session.recording.path)
    assert len(on_disk) == len(session.samples)
    assert reply["hand"] == session.samples[-1].to_json()
    assert recognise(on_disk, load_case("bridge").layout).texts()[:7] == full[:7]
    # Again: the put and then the pick-up of the yellow block are gone.
    assert session.undo()["removed"] == "pick_up BLOCK YELLOW"
    assert len(session.live.commands) == 6
    # A stale sample (sent before the undo took effect) is dropped without a reply.
    assert session.push(stream.sample(len(stream) - 1).to_json(), 0) == []
    session.close()


@settings(
    max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(undos=st.integers(1, 4), seed=st.integers(0, 50))
def test_undo_then_file_agrees_with_the_session(tmp_path: Path, undos: int, seed: int) -> None:
    session = Session(choose_layout("rings-on-pole"), tmp_path)
    for sample in demonstrate("rings-on-pole", seed=seed):
        session.push_sample(sample)
    for _ in range(undos):
        session.undo()
    kept = [c["text"] for c in session.welcome("watch")["commands"]]
    assert len(kept) == 4 - undos
    on_disk = read_glove(session.recording.path)
    assert [s.to_json() for s in on_disk] == [s.to_json() for s in session.samples]
    assert recognise(on_disk, load_case("rings-on-pole").layout).texts()[: len(kept)] == kept
    session.close()


def test_bad_samples_change_nothing(tmp_path: Path) -> None:
    session = _session("peg-in-hole", tmp_path)
    good = {"t": 0.0, "pos": [0, 150, 200], "rot": [1, 0, 0, 0], "fingers": [6] * 10}
    session.push(good, 0)
    hostile = [
        ({**good, "t": float("nan")}, "protocol/not-finite"),
        ({**good, "t": 0.01, "rot": [2, 0, 0, 0]}, "protocol/quaternion"),
        ({**good, "t": 0.01, "pos": [0, 150]}, "protocol/length"),
        ({**good, "t": 0.01, "fingers": "open"}, "protocol/not-a-number"),
        ({**good, "t": 0.01, "pos": [0, 1e400, 0]}, "protocol/not-finite"),
        ({"t": 0.01}, "protocol/missing-field"),
        ([1, 2, 3], "protocol/not-an-object"),
        ({**good, "t": 0.0}, "protocol/time-order"),
        ({**good, "t": 5.0}, "protocol/gap"),
    ]
    for obj, code in hostile:
        with pytest.raises(ProtocolError) as err:
            session.push(obj, 0)
        assert err.value.code == code, obj
    assert len(session.samples) == 1
    assert len(session.recording.path.read_text("utf-8").splitlines()) == 2
    session.close()


def test_save_writes_the_files(tmp_path: Path) -> None:
    session = _session("rings-on-pole", tmp_path)
    with pytest.raises(ProtocolError, match="nothing to save"):
        session.save()
    for sample in demonstrate("rings-on-pole", seed=1):
        session.push_sample(sample)
    saved = session.save()
    folder = Path(saved["dir"])
    assert saved["files"] == [
        "demo.glove.jsonl",
        "commands.txt",
        "recognition.json",
        "storyboard.png",
        "session.json",
    ]
    report = json.loads((folder / "recognition.json").read_text())
    assert report["complete"] and len(report["commands"]) == 4
    info = json.loads((folder / "session.json").read_text())
    assert info["case"] == "rings-on-pole" and info["cell"] == "rings-on-pole-task"
    assert (folder / "storyboard.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    session.close()


def test_the_bridge_runs_on_the_twin_in_the_replanned_order(tmp_path: Path) -> None:
    choice = choose_layout("bridge")
    assert choice.cell is not None
    done = run_task(demonstrate("bridge", seed=1), choice.layout, choice.cell)
    assert [s["stage"] for s in done.stages] == [
        "recognise",
        "locate",
        "bind",
        "plan",
        "expand",
        "run",
    ]
    r = done.result
    assert r["ok"] and r["failure"] is None
    assert r["reasons"][0] == "operator order op1-op2-op3-op4 → planned op1-op2-op4-op3"
    frames = r["frames"]
    assert frames[0]["command"] == "start" and len(frames[-1]["joints"]) == 5
    # The twin's frames carry the simulated scene: C ends on A and B, D under it.
    parts = {p["name"]: p for p in frames[-1]["parts"]}
    assert parts["block green"]["position"][2] == pytest.approx(40.0, abs=0.1)
    assert parts["block yellow"]["position"][2] == pytest.approx(0.0, abs=0.1)
    held = [f["i"] for f in frames if any(p["held"] for p in f["parts"])]
    assert held and all(f["hand_closed"] for f in frames if f["i"] in held[1:])


def test_a_failed_stage_is_reported_where_it_happened(tmp_path: Path) -> None:
    choice = choose_layout("peg-in-hole", "bridge")  # the bridge's cell has no peg
    assert choice.cell is not None
    done = run_task(demonstrate("peg-in-hole", seed=1), choice.layout, choice.cell)
    failure = done.result["failure"]
    assert failure["stage"] == "bind" and failure["frame"] is None
    assert "peg green" in failure["message"].lower()
    assert [s["ok"] for s in done.stages] == [True, True, False]


def test_unknown_layout_says_what_to_do(tmp_path: Path) -> None:
    with pytest.raises(WorkspaceError) as err:
        choose_layout("brdige")
    assert err.value.message == "no layout 'brdige': neither a shipped case nor a file"
    assert err.value.hint is not None and "bridge" in err.value.hint
    bad = tmp_path / "bad.vrl"
    bad.write_text("(deflayout broken (part peg))\n")
    with pytest.raises(Exception) as err2:
        choose_layout(str(bad))
    assert "bad.vrl:1:" in str(err2.value)


def test_a_stopped_motion_is_shown_at_the_frame_where_it_happened(tmp_path: Path) -> None:
    from vrteach.robot.movemaster.simulator import Fault, FaultKind

    choice = choose_layout("peg-in-hole")
    assert choice.cell is not None
    fault = Fault(FaultKind.ERROR, at=12, mode=2)
    done = run_task(demonstrate("peg-in-hole", seed=1), choice.layout, choice.cell, faults=[fault])
    r = done.result
    assert not r["ok"] and r["failure"]["stage"] == "run"
    frames = r["frames"]
    assert r["failure"]["frame"] == len(frames) - 1 and frames[-1]["command"] == "stopped"
    assert r["failure"]["message"].startswith("Error Mode II (command or position error) after 'MP")
    assert len(frames) == 4


@settings(max_examples=300, deadline=None)
@given(
    case=st.sampled_from(CASES),
    x=st.floats(-320, 320),
    y=st.floats(-20, 420),
    z=st.floats(0, 220),
    yaw=st.floats(-180, 180),
    grasp=st.booleans(),
)
def test_feedback_colours_equal_the_scenes_own(
    case: str, x: float, y: float, z: float, yaw: float, grasp: bool
) -> None:
    from vrteach.workspace.session import scene_json
    from vrteach.world.scene import Scene

    layout = load_case(case).layout
    scene = Scene.from_layout(layout)
    if grasp:
        first = layout.parts[0]
        scene.move_gripper(
            (first.position[0], first.position[1], first.position[2] + first.size[2] / 2)
        )
        scene.grasp(first.key)
    scene.move_gripper((x, y, z), yaw)
    assert scene_json(scene)["colours"] == scene.feedback()
