"""Replay a finished run in the workspace page (``vrteach view DIR``).

A folder written by ``vrteach demo`` (``demo-output/<case>/``), by ``vrteach
teach`` or by a workspace session holds ``demo.glove.jsonl``. :class:`Replay`
recognises it with the same streaming code as a live session, keeping a frame
of the scene every few samples (hand, parts, collision colours, automaton
state) and the commands with their times; the arm's execution is the session's
``run.json`` when there is one, else it is run again on the simulated
controller (deterministic: the same seed as ``vrteach demo``). The page shows
both with a time slider; a replay takes no input but ``ping``.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vrteach.demo import SEED
from vrteach.lang.printer import to_text
from vrteach.pipeline import paper_notation
from vrteach.teach.glove import GloveStream, read_glove
from vrteach.teach.recogniser import closure
from vrteach.teach.session import CASES, LiveRecognition
from vrteach.workspace.errors import ProtocolError, WorkspaceError
from vrteach.workspace.protocol import SCHEMA, Message, message
from vrteach.workspace.recording import STREAM
from vrteach.workspace.session import (
    LayoutChoice,
    choose_layout,
    layout_json,
    sample_yaw,
    scene_json,
)
from vrteach.workspace.twin import RUN_FILE, run_task

Reply = dict[str, Any]

FRAME_HZ = 20.0
"""Frames per second of the demonstration kept for the page."""


def _guess_layout(folder: Path, stream: GloveStream) -> str:
    info = folder / "session.json"
    if info.exists():
        data = json.loads(info.read_text("utf-8"))
        return str(data.get("case") or data["layout"])
    names = [folder.name.lower(), str(dict(stream.header.extra).get("layout", "")).lower()]
    for name in names:
        for case in CASES:
            if name in (case, f"{case}-teach") or name.startswith(case + "-teach-"):
                return case
    raise WorkspaceError(
        f"{folder}: which teaching layout is this?",
        code="workspace/no-layout",
        hint="give --layout NAME|FILE",
    )


@dataclass
class Replay:
    """The backend of ``vrteach view`` (see the module documentation)."""

    choice: LayoutChoice
    stream: GloveStream
    demo: dict[str, Any]
    run: dict[str, Any] | None

    @classmethod
    def load(cls, folder: Path, layout: str | None = None) -> Replay:
        """Read a run's folder (or one ``.glove.jsonl`` file) and compute what the page
        replays."""
        path = folder / STREAM
        if folder.is_file():
            path, folder = folder, folder.parent
        if not path.exists():
            raise WorkspaceError(
                f"{folder}: no {STREAM} here",
                code="workspace/no-stream",
                hint="give a folder `vrteach demo`, `vrteach teach` or a workspace session wrote",
            )
        stream = read_glove(path)
        choice = choose_layout(layout or _guess_layout(folder, stream))
        run: dict[str, Any] | None = None
        saved = folder / RUN_FILE
        if saved.exists() and path.name == STREAM:
            run = json.loads(saved.read_text("utf-8"))["result"]
        elif choice.cell is not None:
            run = run_task(stream, choice.layout, choice.cell, seed=SEED).result
        return cls(choice, stream, demonstration(stream, choice), run)

    def welcome(self, role: str) -> Reply:
        """The ``welcome`` of a replay: mode ``view`` with the frames and the run."""
        frames = self.demo["frames"]
        first = frames[0] if frames else None
        return message(
            "welcome",
            schema=SCHEMA,
            role="watch",
            epoch=0,
            layout=layout_json(self.choice.layout),
            rate_hz=self.stream.header.rate_hz,
            automaton=self.demo["automaton"],
            scene=first["scene"] if first else {"parts": [], "colours": {}},
            state=first["state"] if first else "",
            commands=[],
            hand=None,
            mode="view",
            replay={"demo": self.demo, "run": self.run},
            cell=None if self.choice.cell is None else self.choice.cell.name,
        )

    def handle(self, msg: Message) -> list[Reply]:
        """A replay takes no input."""
        raise ProtocolError(
            f"{msg.type}: this page replays a finished run",
            code="workspace/replay",
            in_reply_to=msg.type,
        )

    def prepare_run(self) -> Callable[[Callable[[Reply], None]], list[Reply]]:
        """A replay takes no input."""
        raise ProtocolError("run: this page replays a finished run", code="workspace/replay")


def demonstration(stream: GloveStream, choice: LayoutChoice) -> dict[str, Any]:
    """Frames of a demonstration (scene, state, closure at :data:`FRAME_HZ`) and its
    commands with their times, from the same streaming recognition as a live session."""
    live = LiveRecognition(choice.layout, stream.header)
    automaton = live.runner.automaton
    every = max(1, round(stream.header.rate_hz / FRAME_HZ))
    frames: list[dict[str, Any]] = []
    commands: list[dict[str, Any]] = []
    shut = closure(stream.fingers, stream.calibration)
    for i, sample in enumerate(stream):
        for c in live.push(sample):
            commands.append(
                {"t": round(sample.t, 3), "paper": paper_notation(c), "text": to_text(c)}
            )
        if i % every == 0 or i == len(stream) - 1:
            scene = live.runner.scene
            scene.move_gripper(sample.pos, sample_yaw(sample))
            frames.append(
                {
                    "t": round(sample.t, 3),
                    "scene": scene_json(scene),
                    "state": live.runner.state,
                    "closure": round(float(shut[i]), 3),
                    "commands": len(commands),
                }
            )
    return {
        "frames": frames,
        "commands": commands,
        "automaton": {
            "name": automaton.name,
            "states": {n: automaton.describe(n) for n, _ in automaton.states},
            "initial": automaton.initial,
            "final": list(automaton.final),
        },
    }
