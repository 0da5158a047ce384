"""The teaching environment's simple API: demonstrate a task, recognise a demonstration.

::

    from vrteach.teach import demonstrate, recognise, load_case

    stream = demonstrate("rings-on-pole", seed=3)        # a scripted glove stream
    result = recognise(stream, load_case("rings-on-pole").layout)
    result.commands      # [(pick_up RING BLUE), (put RING BLUE on POLE GREEN), …]
    result.storyboard("rings.png")
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vrteach.lang.forms import Form, List
from vrteach.lang.printer import to_text
from vrteach.resources import ruleset_path
from vrteach.teach.automaton import Automaton, Emission, Note, Runner, Step, get_automaton
from vrteach.teach.errors import AutomatonError, TeachError
from vrteach.teach.glove import GloveHeader, GloveStream, Sample
from vrteach.teach.operator import OperatorParams, Script, load_script, simulate
from vrteach.teach.recogniser import Event, OnlineRecogniser, Recogniser, get_recogniser
from vrteach.world.layout import Layout, load_layout
from vrteach.world.scene import Scene, SceneConfig

GAP_NOTE = 0.1
"""s: an event right after a gap longer than this is noted (:meth:`Recognition.add_gap_notes`)."""
HIDDEN_GAP = 0.15
"""s: any gap longer than this is noted: the open hand of a re-grip (0.1–0.25 s) can
fall into it with less than the recogniser's 80 ms dwell left to be seen."""

CASES = ("peg-in-hole", "rings-on-pole", "block-on-blocks", "bridge")
"""The shipped demonstrations: the paper's three experiments and its replanning example."""


@dataclass(frozen=True, slots=True)
class Case:
    """A shipped demonstration: its teaching layout and the operator's script."""

    name: str
    layout: Layout
    script: Script
    path: Path


def case_path(name: str) -> Path:
    """The shipped file of a case (``rulesets/layouts/<case>-teach.vrl``)."""
    if name.lower() not in CASES:
        raise TeachError(
            f"unknown demonstration case {name!r}",
            code="teach/unknown-case",
            hint="cases: " + ", ".join(CASES),
        )
    return ruleset_path(f"layouts/{name.lower()}-teach.vrl")


def load_case(name: str) -> Case:
    """A shipped case: layout and script."""
    path = case_path(name)
    return Case(name.lower(), load_layout(path), load_script(path), path)


def demonstrate(
    case_or_script: str | Script | Sequence[Form] | Path,
    layout: Layout | None = None,
    seed: int = 0,
    params: OperatorParams | None = None,
) -> GloveStream:
    """A glove stream of the scripted operator performing a case or a script.

    ``case_or_script`` is a case name (:data:`CASES`), a :class:`Script`, a list of
    command forms or the path of a script file; ``layout`` defaults to the case's.
    """
    script: Script | Sequence[Form]
    if isinstance(case_or_script, str) and case_or_script.lower() in CASES:
        case = load_case(case_or_script)
        script = case.script
        layout = layout or case.layout
    elif isinstance(case_or_script, (str, Path)):
        script = load_script(case_or_script)
        if layout is None:
            layout = load_layout(case_or_script)
    else:
        script = case_or_script
    if layout is None:
        raise TeachError("demonstrate: which layout?", code="teach/no-layout")
    return simulate(script, layout, seed, params)


@dataclass(slots=True)
class Recognition:
    """What a demonstration was recognised as."""

    commands: list[List]
    """The task-level commands, in order."""
    events: list[Event]
    steps: list[Step]
    emissions: list[Emission]
    final_state: str
    complete: bool
    """Whether the automaton ended in a final state."""
    ended_at: float
    automaton: Automaton
    layout: Layout
    stream: GloveStream
    recogniser: str
    notes: list[Note] = field(default_factory=list)
    """Re-grips taken as no operation, parts put back, tolerance decisions."""

    def add_gap_notes(self, gap: float = GAP_NOTE, hidden: float = HIDDEN_GAP) -> None:
        """Note the gaps in the stream that matter: an event that fired a transition right
        after a gap longer than ``gap`` s (the hand closed or opened somewhere in the gap,
        so where is uncertain), and every gap longer than ``hidden`` s (a whole re-grip or
        release could hide in it)."""
        t = self.stream.t
        found = []
        at_event = set()
        for step in self.steps:
            e = step.event
            if step.transition is None or e.index <= 0 or e.index >= t.shape[0]:
                continue
            dt = float(t[e.index] - t[e.index - 1])
            if dt > gap and str(e.symbol) != "moving":
                what = "closed" if e.symbol == "close" else "opened"
                at_event.add(e.index)
                message = (
                    f"the hand {what} during a {dt:.2f} s gap in the stream: where it did is "
                    "uncertain"
                )
                found.append(Note(e.index, e.t, "glove/gap-at-event", message, e))
        if t.shape[0] > 1:
            for i in (np.flatnonzero(np.diff(t) > hidden) + 1).tolist():
                if i in at_event:
                    continue
                dt = float(t[i] - t[i - 1])
                message = (
                    f"a {dt:.2f} s gap in the stream before this sample: a re-grip or a "
                    "release inside it cannot be seen"
                )
                found.append(Note(i, float(t[i]), "glove/gap", message))
        self.notes = sorted([*self.notes, *found], key=lambda n: n.index)

    def warnings(self) -> list[str]:
        """The notes as lines for the user: ``line L (t = …s): message`` — the stream line
        of the sample where it happened (``sample N`` for a stream made in memory)."""
        out = []
        for n in self.notes:
            line = self.stream.line_of(n.index)
            where = f"line {line}" if line is not None else f"sample {n.index}"
            out.append(f"{where} (t = {n.t:.2f} s): {n.message}")
        return out

    def texts(self) -> list[str]:
        """The commands as text lines."""
        return [to_text(c) for c in self.commands]

    @property
    def problem(self) -> str | None:
        """Why the run is incomplete (time and state), or ``None``."""
        if self.complete:
            return None
        finals = ", ".join(self.automaton.final)
        return (
            f"the demonstration ends at t = {self.ended_at:.2f} s in state {self.final_state} "
            f"({self.automaton.describe(self.final_state)}), not in a final state ({finals})"
        )

    def storyboard(self, path: str | Path, **options: Any) -> Path:
        """Write the storyboard PNG (see :mod:`vrteach.teach.storyboard`); its path."""
        from vrteach.teach.storyboard import write_storyboard  # cv2 loads only when needed

        return write_storyboard(self, path, **options)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready report."""
        return {
            "layout": self.layout.name,
            "automaton": self.automaton.name,
            "recogniser": self.recogniser,
            "samples": len(self.stream),
            "commands": self.texts(),
            "complete": self.complete,
            "final_state": self.final_state,
            "ended_at": round(self.ended_at, 4),
            "problem": self.problem,
            "events": [e.to_json() for e in self.events],
            "steps": [s.to_json() for s in self.steps],
            "notes": [{**n.to_json(), "line": self.stream.line_of(n.index)} for n in self.notes],
        }


def recognise(
    stream: GloveStream,
    layout: Layout,
    automaton: str | Path | Automaton = "pick-and-place",
    recogniser: str | Recogniser = "threshold",
    *,
    strict: bool = False,
    scene_config: SceneConfig | None = None,
    grid: float | None = None,
) -> Recognition:
    """Recognise a demonstration: Σ events from the recogniser, commands from the automaton
    running over a scene of ``layout`` that follows the hand. With ``strict`` a run that
    ends outside a final state raises :class:`AutomatonError` naming the time and state.
    ``scene_config`` sets the scene's tolerances (:meth:`SceneConfig.from_tracker_noise`);
    ``grid`` (mm) overrides the automaton's grid for table placements."""
    rec = get_recogniser(recogniser) if isinstance(recogniser, str) else recogniser
    machine = get_automaton(automaton)
    events = rec.recognise(stream)
    runner = Runner(machine, Scene.from_layout(layout, scene_config), grid=grid)
    commands = runner.feed_all(events)
    ended = float(stream.t[-1]) if len(stream) else 0.0
    result = Recognition(
        commands,
        events,
        runner.steps,
        runner.emissions,
        runner.state,
        runner.complete,
        ended,
        machine,
        layout,
        stream,
        rec.name,
        list(runner.notes),
    )
    result.add_gap_notes()
    if strict and result.problem is not None:
        raise AutomatonError(result.problem, code="automaton/incomplete")
    return result


class LiveRecognition:
    """Recognition as samples arrive (a live glove): push samples, get commands.

    ::

        live = LiveRecognition(layout, glove.header)
        for sample in glove.samples():
            for command in live.push(sample):
                print(to_text(command))
        result = live.finish()          # a Recognition, as recognise() gives
    """

    def __init__(
        self,
        layout: Layout,
        header: GloveHeader,
        automaton: str | Path | Automaton = "pick-and-place",
        recogniser: str | Recogniser = "threshold",
        *,
        scene_config: SceneConfig | None = None,
        grid: float | None = None,
    ) -> None:
        self.layout = layout
        self.header = header
        self.recogniser = get_recogniser(recogniser) if isinstance(recogniser, str) else recogniser
        self.online: OnlineRecogniser = self.recogniser.online(header)
        self.runner = Runner(
            get_automaton(automaton), Scene.from_layout(layout, scene_config), grid=grid
        )
        self.events: list[Event] = []
        self.commands: list[List] = []
        self.samples: list[Sample] = []

    def push(self, sample: Sample) -> list[List]:
        """Feed one sample; the commands it completed (usually none)."""
        self.samples.append(sample)
        out: list[List] = []
        for event in self.online.push(sample.t, sample.pos, sample.rot, sample.fingers):
            self.events.append(event)
            out.extend(self.runner.feed(event))
        self.commands.extend(out)
        return out

    def finish(self) -> Recognition:
        """The stream ended: flush held-back events; the whole recognition."""
        for event in self.online.finish():
            self.events.append(event)
            self.commands.extend(self.runner.feed(event))
        stream = GloveStream.from_samples(self.header, self.samples, "<live>")
        runner = self.runner
        result = Recognition(
            self.commands,
            self.events,
            runner.steps,
            runner.emissions,
            runner.state,
            runner.complete,
            self.samples[-1].t if self.samples else 0.0,
            runner.automaton,
            self.layout,
            stream,
            self.recogniser.name,
            list(runner.notes),
        )
        result.add_gap_notes()
        return result
