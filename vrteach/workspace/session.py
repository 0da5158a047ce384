"""One teaching session: the truth behind a workspace page.

A :class:`Session` owns the layout, the scene, the recogniser and the automaton
and runs the same streaming code as ``vrteach recognise`` (a
:class:`~vrteach.teach.session.LiveRecognition`): each sample is validated as a
file line would be, rounded to the file's resolution, appended to the
recording and pushed through the online recogniser and the automaton runner.
What comes back are protocol messages (dicts): a ``feedback`` per sample, an
``event`` per Σ event, a ``command`` per recognised command. The page only
draws them. The session knows nothing of sockets: tests drive it directly.

Between events the runner's scene follows the hand too (``move_gripper`` is a
pure function of the pose, and the runner moves the gripper to each event's
pose before a transition), so the held part and the collision colours are
live while the commands stay exactly those of ``recognise`` on the saved file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vrteach.lang.errors import UserError
from vrteach.lang.printer import to_text
from vrteach.pipeline import paper_notation
from vrteach.resources import ruleset_path
from vrteach.teach.automaton import get_automaton
from vrteach.teach.errors import GloveError
from vrteach.teach.glove import (
    DEFAULT_CALIBRATION,
    GloveHeader,
    GloveStream,
    LineRef,
    Sample,
    Validator,
)
from vrteach.teach.recogniser import Event, closure, pose_of
from vrteach.teach.session import CASES, LiveRecognition, load_case, recognise
from vrteach.workspace import handjoints
from vrteach.workspace.errors import ProtocolError, WorkspaceError
from vrteach.workspace.protocol import SCHEMA, Message, message
from vrteach.workspace.recording import COMMANDS, Recording, session_dir, write_atomic
from vrteach.world.layout import Layout, load_layout
from vrteach.world.scene import Scene

Reply = dict[str, Any]


@dataclass(frozen=True, slots=True)
class LayoutChoice:
    """A teaching layout, its case name (when shipped) and the task cell ``run`` uses."""

    layout: Layout
    case: str | None
    cell: Layout | None


def choose_layout(spec: str, cell: str | None = None) -> LayoutChoice:
    """The layout named by ``spec``: a shipped case (``bridge``) or a ``.vrl`` file; the
    task cell is ``cell`` (a case or file) or, for a case, its shipped task cell."""
    case: str | None = None
    path = Path(spec)
    if spec.lower() in CASES and not path.exists():
        case = spec.lower()
        layout = load_case(case).layout
    elif path.exists():
        layout = load_layout(path)
    else:
        raise WorkspaceError(
            f"no layout {spec!r}: neither a shipped case nor a file",
            code="workspace/no-layout",
            hint="cases: " + ", ".join(CASES) + "; or give a .vrl file with a (deflayout …)",
        )
    task: Layout | None = None
    if cell is not None:
        if cell.lower() in CASES and not Path(cell).exists():
            task = load_layout(ruleset_path(f"layouts/{cell.lower()}-task.vrl"))
        else:
            task = load_layout(cell)
    elif case is not None:
        task = load_layout(ruleset_path(f"layouts/{case}-task.vrl"))
    return LayoutChoice(layout, case, task)


def layout_json(layout: Layout) -> dict[str, Any]:
    """What the page needs to draw a layout: table, robot base, gripper, parts."""
    g = layout.gripper
    return {
        "name": layout.name,
        "table": list(layout.table_size),
        "robot_base": list(layout.robot_base),
        "gripper": None
        if g is None
        else {"position": list(g.position), "opening": g.opening, "finger": list(g.finger)},
        "parts": [
            {
                "name": p.name,
                "kind": p.kind,
                "color": p.color,
                "position": list(p.position),
                "yaw": p.yaw,
                "size": list(p.size),
                "bore": (p.attr("bore") or (None,))[0],
                "inner": (p.attr("inner") or (None,))[0],
            }
            for p in layout.parts
        ],
    }


def _colours(scene: Scene) -> dict[str, str]:
    """``scene.feedback()``, skipping the exact test when nothing is close enough to touch
    (every gripper solid lies within ``reach`` of the tool tip; a held part that touches
    nothing and is above the table collides with nothing)."""
    g = scene.gripper
    fw, fd, fl = g.spec.finger
    reach = math.hypot(g.spec.opening / 2 + fw, fd / 2, fl + 15.0) + 1.0
    tol = scene.config.collision_tolerance
    if not scene.near_gripper(reach):
        held = g.holding
        if held is None:
            return {}
        if scene.parts[held].position[2] >= -tol and not scene.near_held(tol):
            return {}
    return scene.feedback()


def scene_json(scene: Scene) -> dict[str, Any]:
    """The scene as ``feedback`` carries it: gripper, part poses, collision colours."""
    g = scene.gripper
    return {
        "gripper": {
            "position": [round(v, 2) for v in g.position],
            "yaw": round(g.yaw, 2),
            "opening": round(g.opening, 2),
            "holding": None if g.holding is None else f"{g.holding[0]} {g.holding[1]}",
        },
        "parts": [
            {
                "name": st.name,
                "position": [round(v, 2) for v in st.position],
                "yaw": round(st.yaw, 2),
                "held": st.held,
            }
            for st in scene.parts.values()
        ],
        "colours": _colours(scene),
    }


def sample_yaw(sample: Sample) -> float:
    """The hand's yaw about the vertical (degrees) in a sample, as the recogniser has it."""
    return pose_of([(*sample.pos, *sample.rot)])[1]


class Session:
    """The server's truth for one page (see the module documentation)."""

    def __init__(
        self,
        choice: LayoutChoice,
        out: Path,
        *,
        automaton: str | Path = "pick-and-place",
        recogniser: str = "threshold",
        rate_hz: float = 60.0,
        device: str = "vrteach-workspace",
        folder: Path | None = None,
    ) -> None:
        self.choice = choice
        self.layout = choice.layout
        self.automaton_spec = automaton
        self.recogniser_name = recogniser
        self.automaton = get_automaton(automaton)
        self.header = GloveHeader(rate_hz=rate_hz, device=device)
        self.calibration = DEFAULT_CALIBRATION
        # The recogniser's closure is linear in the ten angles: c(f) = c(0) + Σ w_j f_j.
        basis = np.vstack([np.zeros(10), np.eye(10)])
        values = closure(basis, self.calibration)
        self._closure0 = float(values[0])
        self._closure_w = [float(v - values[0]) for v in values[1:]]
        self.folder = folder or session_dir(out, self.layout.name)
        self.recording = Recording(self.folder, self.header)
        self.epoch = 0
        self.source = "keyboard"
        self.xr_hand: str | None = None
        """The handedness that teaches in WebXR (the first one seen)."""
        self.xr_frame: handjoints.XRTableFrame = handjoints.DEFAULT_FRAME
        """Where the table lies in the XR space."""
        self._xr_offset: float | None = None
        self._xr_epoch = 0
        """Where samples come from: ``keyboard`` (the page) or a server-side source."""
        self.samples: list[Sample] = []
        self._start()
        self.recording.commands([])

    def _start(self) -> None:
        self.live = LiveRecognition(self.layout, self.header, self.automaton, self.recogniser_name)
        self.incoming = Validator(name="<page>")
        self.reread = Validator(name=self.recording.path.name)

    # --- what the page is told ----------------------------------------------------------

    @property
    def scene(self) -> Scene:
        """The scene the automaton runs over (it follows the hand)."""
        return self.live.runner.scene

    @property
    def state(self) -> str:
        """The automaton's current state."""
        return self.live.runner.state

    def command_json(self, index: int) -> dict[str, Any]:
        """The ``command`` body of the ``index``-th recognised command."""
        c = self.live.commands[index]
        emission = self.live.runner.emissions[index]
        return {
            "index": index,
            "text": to_text(c),
            "paper": paper_notation(c),
            "t": round(emission.event.t, 4),
        }

    def _hand(self) -> dict[str, Any] | None:
        return self.samples[-1].to_json() if self.samples else None

    def welcome(self, role: str) -> Reply:
        """The ``welcome`` message for a client granted ``role``."""
        a = self.automaton
        return message(
            "welcome",
            schema=SCHEMA,
            role=role,
            epoch=self.epoch,
            layout=layout_json(self.layout),
            rate_hz=self.header.rate_hz,
            automaton={
                "name": a.name,
                "states": {n: a.describe(n) for n, _ in a.states},
                "initial": a.initial,
                "final": list(a.final),
            },
            scene=scene_json(self.scene),
            state=self.state,
            commands=[self.command_json(i) for i in range(len(self.live.commands))],
            hand=self._hand(),
            mode="teach",
            source=self.source,
            xr_frame=self._xr_frame_json(),
            cell=None if self.choice.cell is None else self.choice.cell.name,
        )

    def _xr_frame_json(self) -> dict[str, Any]:
        return self.xr_frame.to_json()

    # --- input ----------------------------------------------------------------------------

    def handle(self, msg: Message) -> list[Reply]:
        """The replies to a validated ``sample``, ``undo`` or ``save`` message."""
        if msg.type in ("sample", "xr_hand") and self.source != "keyboard":
            raise ProtocolError(
                f"{msg.type}: this session's samples come from the {self.source}",
                code="workspace/source",
                in_reply_to=msg.type,
            )
        if msg.type == "sample":
            return self.push(msg.body["sample"], msg.body["epoch"])
        if msg.type == "undo":
            return [self.undo()]
        if msg.type == "save":
            return [self.save()]
        if msg.type == "xr_hand":
            return self.push_xr(msg.body["hand"], msg.body["epoch"])
        raise AssertionError(f"Session.handle: {msg.type}")  # the server routes the rest

    def push(self, obj: Any, epoch: int) -> list[Reply]:
        """One sample object from the page: its events, commands and feedback.

        A sample of an older epoch is dropped (it was sent before an undo took effect);
        an invalid one raises :class:`ProtocolError` and changes nothing."""
        if epoch != self.epoch:
            if epoch < self.epoch:
                return []
            raise ProtocolError(
                f"sample of epoch {epoch}, the session is at epoch {self.epoch}",
                code="protocol/epoch",
                in_reply_to="sample",
            )
        line = len(self.samples) + 2
        try:
            checked = self.incoming.check(obj, LineRef("<page>", line, json.dumps(obj)[:200], None))
        except GloveError as exc:
            raise ProtocolError(
                f"sample {line - 1}: {exc.message}",
                code="protocol/" + exc.code.split("/")[-1],
                hint="samples follow vrteach-glove/1 (docs/workspace.md)",
                in_reply_to="sample",
            ) from None
        assert checked is not None  # the raise policy never drops
        text = json.dumps(checked.to_json())
        # Exactly what `vrteach recognise` will read back from the file.
        sample = self.reread.check(json.loads(text), LineRef("<file>", line, text, None))
        assert sample is not None
        self.recording.append(text)
        self.samples.append(sample)
        return self._feed(sample)

    def _closure(self, fingers: tuple[float, ...]) -> float:
        return self._closure0 + sum(w * f for w, f in zip(self._closure_w, fingers, strict=True))

    def push_xr(self, hand: Mapping[str, Any], epoch: int) -> list[Reply]:
        """One WebXR hand frame, mapped to a glove sample, then as :meth:`push`.

        The first hand seen teaches (frames of the other are dropped); frames come at the
        headset's rate and are thinned to about the session's; their clock is re-based
        like a glove's (it starts where the recording is and continues after an undo); a
        frame with a joint missing or a degenerate bone is skipped, as the mapping says."""
        t, side = hand.get("t"), hand.get("handedness")
        if not isinstance(t, (int, float)) or isinstance(t, bool) or not math.isfinite(t):
            raise ProtocolError(
                "xr_hand: 't' must be a number", code="protocol/bad-field", in_reply_to="xr_hand"
            )
        if epoch < self.epoch:
            return []
        if self.xr_hand is None:
            self.xr_hand = str(side)
        elif side != self.xr_hand:
            return []
        try:
            joints = handjoints.joints_from_json(hand.get("joints"))
            # The palm point, not the thumb-index pinch: the pinch slides ~76 mm toward the
            # palm as the fingers close, so a grasp registered 40-50 mm from where the open
            # hand aimed (docs/workspace-xr.md).
            sample = handjoints.sample_from_joints(joints, 0.0, self.xr_frame, point="grip")
        except UserError as exc:
            if exc.code in ("xr/missing-joint", "xr/degenerate-bone"):
                return []
            raise ProtocolError(
                f"xr_hand: {exc.message}", code=exc.code, hint=exc.hint, in_reply_to="xr_hand"
            ) from None
        step = 1.0 / self.header.rate_hz
        if self._xr_offset is None or self._xr_epoch != self.epoch:
            last = self.samples[-1].t if self.samples else -step
            self._xr_offset = float(t) - (last + step)
            self._xr_epoch = self.epoch
        stamped = round(float(t) - self._xr_offset, 4)
        if self.samples and stamped - self.samples[-1].t < 0.75 * step:
            return []  # faster than the session's rate: thinned
        obj = Sample(stamped, sample.pos, sample.rot, sample.fingers).to_json()
        return self.push(obj, epoch)

    def push_sample(self, sample: Sample) -> list[Reply]:
        """Push a :class:`Sample` (a glove source on the server side, a benchmark)."""
        return self.push(sample.to_json(), self.epoch)

    def _feed(self, sample: Sample) -> list[Reply]:
        live = self.live
        n_events = len(live.events)
        n_commands = len(live.commands)
        steps_before = len(live.runner.steps)
        try:
            live.push(sample)
        except UserError as exc:
            # A guard of the automaton failed on this scene: say so, keep the recording.
            raise ProtocolError(
                f"the automaton stopped at t = {sample.t:g}: {exc.message}",
                code="workspace/automaton",
                in_reply_to="sample",
            ) from None
        out: list[Reply] = []
        for k, event in enumerate(live.events[n_events:]):
            step = live.runner.steps[steps_before + k]
            out.append(_event_json(event, step.source, step.target))
        for i in range(n_commands, len(live.commands)):
            out.append(message("command", **self.command_json(i)))
        if n_commands != len(live.commands):
            self.recording.commands(paper_notation(c) for c in live.commands)
        self.scene.move_gripper(sample.pos, sample_yaw(sample))
        out.append(
            message(
                "feedback",
                t=sample.t,
                state=self.state,
                scene=scene_json(self.scene),
                closure=round(self._closure(sample.fingers), 3),
            )
        )
        return out

    # --- undo, save ---------------------------------------------------------------------------

    def undo(self) -> Reply:
        """Take back the last command (see the ``undo`` message)."""
        live = self.live
        if not live.commands:
            raise ProtocolError(
                "nothing to undo: no command recognised yet",
                code="workspace/undo-empty",
                in_reply_to="undo",
            )
        last = live.runner.emissions[-1]
        # What one step emitted goes together; a pick_up the step committed (deferred
        # until the part moved) goes back to its grasp, so the replay holds nothing.
        group = [e for e in live.runner.emissions if e.emitted_step == last.emitted_step]
        keep = min(e.event.index for e in group)
        removed = [paper_notation(e.command) for e in group]
        expected = len(live.commands) - len(removed)
        kept = self.samples[:keep]
        self.recording.truncate(keep)
        self.samples = []
        self._start()
        for s in kept:
            self.samples.append(s)
            self.live.push(s)
        self.incoming.last_t = self.reread.last_t = kept[-1].t if kept else None
        if len(self.live.commands) != expected:
            raise AssertionError("undo: replaying the kept samples gave other commands")  # a bug
        if kept:
            self.scene.move_gripper(kept[-1].pos, sample_yaw(kept[-1]))
        self.epoch += 1
        self.recording.commands(paper_notation(c) for c in self.live.commands)
        return message(
            "undone",
            removed="; ".join(removed),
            commands=[self.command_json(i) for i in range(len(self.live.commands))],
            epoch=self.epoch,
            hand=self._hand(),
            state=self.state,
            scene=scene_json(self.scene),
        )

    def stream(self) -> GloveStream:
        """The recorded stream so far (what the file holds)."""
        return GloveStream.from_samples(self.header, self.samples, str(self.recording.path))

    def save(self) -> Reply:
        """Write commands, the recognition report and the storyboard (the stream is on disk)."""
        if not self.samples:
            raise ProtocolError(
                "nothing to save: no sample recorded yet",
                code="workspace/save-empty",
                in_reply_to="save",
            )
        result = recognise(self.stream(), self.layout, self.automaton, self.recogniser_name)
        files = [self.recording.path.name, COMMANDS, "recognition.json", "storyboard.png"]
        self.recording.commands(paper_notation(c) for c in result.commands)
        write_atomic(
            self.folder / "recognition.json", json.dumps(result.to_json(), indent=2) + "\n"
        )
        tmp = self.folder / "storyboard.tmp.png"
        result.storyboard(tmp)
        tmp.replace(self.folder / "storyboard.png")
        write_atomic(
            self.folder / "session.json",
            json.dumps(
                {
                    "schema": SCHEMA,
                    "layout": self.layout.name,
                    "case": self.choice.case,
                    "cell": None if self.choice.cell is None else self.choice.cell.name,
                    "automaton": self.automaton.name,
                    "recogniser": self.recogniser_name,
                    "samples": len(self.samples),
                    "commands": [paper_notation(c) for c in result.commands],
                },
                indent=2,
            )
            + "\n",
        )
        files.append("session.json")
        return message("saved", dir=str(self.folder), files=files)

    def prepare_run(self) -> Callable[[Callable[[Reply], None]], list[Reply]]:
        """The ``run`` job on a snapshot of the recording (see :mod:`vrteach.workspace.twin`)."""
        from vrteach.workspace.twin import run_task, write_run

        cell = self.choice.cell
        if cell is None:
            raise ProtocolError(
                "no task cell to run in: this layout is not a shipped case",
                code="workspace/no-cell",
                hint="start the workspace with --cell FILE (a task-cell layout)",
                in_reply_to="run",
            )
        if not self.samples:
            raise ProtocolError(
                "nothing to run: demonstrate first", code="workspace/run-empty", in_reply_to="run"
            )
        stream = self.stream()
        folder = self.folder
        automaton = self.automaton_spec
        recogniser = self.recogniser_name

        def job(hook: Callable[[Reply], None]) -> list[Reply]:
            done = run_task(
                stream, self.layout, cell, automaton=automaton, recogniser=recogniser, on_stage=hook
            )
            write_run(folder, done)
            return [done.result]

        return job

    def close(self) -> None:
        """Close the recording's file."""
        self.recording.close()


def _event_json(event: Event, source: str, target: str) -> Reply:
    return message(
        "event",
        symbol=str(event.symbol),
        paper=event.symbol.paper_name,
        detail=event.detail,
        t=round(event.t, 4),
        **{"from": source, "to": target},
    )
