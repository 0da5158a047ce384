"""The whole chain in a few lines: demonstration → commands → camera → binding → plan →
program → robot.

::

    from vrteach.pipeline import Pipeline
    from vrteach.teach import demonstrate, load_case
    from vrteach.task import render_cell
    from vrteach.world.layout import load_layout

    teach = load_case("peg-in-hole").layout
    pipeline = Pipeline(teach, robot="movemaster+sim://?time_scale=0")
    cell = render_cell(task_layout, seed=1)             # or a real camera image
    result = pipeline.run(demonstrate("peg-in-hole", seed=1), cell.image, cell.calibration,
                          depth=cell.depth, parts=task_layout)
    print(result)                 # every stage, readable
    result.to_json()              # every stage, for scripts

Every stage is also a method (:meth:`Pipeline.recognise`, :meth:`~Pipeline.locate`,
:meth:`~Pipeline.bind`, :meth:`~Pipeline.plan`, :meth:`~Pipeline.expand`,
:meth:`~Pipeline.execute`) returning an inspectable value that prints and
serialises (``str(value)``, ``value.to_json()``). ``run(..., until=STAGE)``
stops after that stage. The first failing stage stops the chain: its
:class:`~vrteach.lang.errors.VrteachError` is kept in the result (and raised
again by :meth:`PipelineResult.raise_for_error`).

This module and the command line are the only places that wire the phases
together.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
import numpy.typing as npt

from vrteach.lang.errors import UserError, VrteachError
from vrteach.lang.forms import Form
from vrteach.lang.printer import to_text
from vrteach.robot import RunResult, run_program
from vrteach.robot.backend import open_robot
from vrteach.robot.check import CheckConfig
from vrteach.robot.executor import RunConfig
from vrteach.robot.journal import read_journal
from vrteach.rules import Engine, Expansion, Ruleset, default_ruleset
from vrteach.rules.program import Program
from vrteach.task import Binding, Calibration, Location, Plan, bind, locate, replan
from vrteach.teach import GloveStream, Recognition, recognise
from vrteach.world.layout import Layout
from vrteach.world.state import World

STAGES: tuple[str, ...] = ("recognise", "locate", "bind", "plan", "expand", "run")
"""The stages of :meth:`Pipeline.run`, in order."""

Image = npt.NDArray[np.uint8]

RunProgress = Callable[[int, int, str], None]
"""``progress(done, total, command)``: called before every program line of a run."""


class PipelineError(UserError):
    """A pipeline asked for something it cannot do (an unknown stage, a missing input)."""


@dataclass(slots=True)
class Stage:
    """One stage's outcome: its value (or error) and how long it took."""

    name: str
    value: Any = None
    error: VrteachError | None = None
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        """Whether the stage produced its value."""
        return self.error is None and self.value is not None

    def to_json(self) -> dict[str, Any]:
        """The stage as a JSON-ready mapping."""
        out: dict[str, Any] = {"stage": self.name, "seconds": round(self.seconds, 3)}
        if self.error is not None:
            err = self.error
            out["error"] = err.to_json() if isinstance(err, UserError) else {"message": str(err)}
        elif self.value is not None:
            out["value"] = stage_json(self.value)
        return out


def stage_json(value: Any) -> Any:
    """A stage value as JSON-ready data (programs as their text and JSON)."""
    if isinstance(value, Expansion):
        return {"program": value.program.to_json(), "text": value.program.to_text()}
    to_json: Callable[[], Any] | None = getattr(value, "to_json", None)
    if to_json is not None:
        return to_json()
    return str(value)


def stage_text(name: str, value: Any) -> str:
    """A stage value as the text a person reads."""
    if name == "recognise" and isinstance(value, Recognition):
        lines = [to_text(c) for c in value.commands]
        if value.problem:
            lines.append(f"warning: {value.problem}")
        return "\n".join(lines)
    if isinstance(value, Expansion):
        return value.program.to_text().rstrip("\n")
    if isinstance(value, RunResult):
        return run_summary(value)
    if isinstance(value, Layout):
        return value.to_text().rstrip("\n")
    return str(value)


def paper_notation(command: Form) -> str:
    """A command as the paper writes it: ``pick_up PEG GREEN`` (no brackets).

    vrteach itself prints commands as forms, ``(pick_up PEG GREEN)``, everywhere
    (the form ``vrteach expand`` and ``vrteach plan`` read back).
    """
    text = to_text(command)
    return text[1:-1] if text.startswith("(") and text.endswith(")") else text


SIMULATED_SCHEMES = ("sim", "movemaster+sim")
"""Robot URL schemes of the simulated controller."""


def resumed_cell(journal: str | Path, url: str, layout: Layout | None) -> dict[str, Any]:
    """The ``run_program`` options that resume a simulated run where the journaled one stopped.

    A simulated controller lives only as long as its run, so a resumed run
    would find a fresh one: the arm at its origin, the parts where the layout
    puts them. This builds a simulated controller of the same URL and layout
    and plays it every command the journal says the controller confirmed, in
    order (not the ones whose outcome is unknown: the resume decides about
    those), so the resumed run meets the arm, the hand, the stored positions and
    the parts as the interrupted run left them. For a real arm: no options.
    """
    if urlsplit(url).scheme.lower() not in SIMULATED_SCHEMES:
        return {}
    confirmed = read_journal(journal).confirmed_executed()
    robot = open_robot(url, **({"layout": layout} if layout is not None else {}))
    try:
        controller = robot.controller
    finally:
        robot.close()
    if controller is None:  # pragma: no cover - a simulated URL always has one
        return {}
    for text in confirmed:
        controller.handle(text)
    return {"controller": controller}


def run_counts(result: RunResult) -> str:
    """What a run sent, counted both ways: its program lines and the wire commands they became.

    A program line is one line of the ``.rvm`` program; on the wire it may be
    several commands (a guarded motion goes in steps, each confirmed by ``ER``),
    and queries (``WH``) are sent besides.
    """
    lines = {r["index"] for r in result.records if r.get("index") is not None}
    wire = sum(1 for r in result.records if r.get("state") == "done")
    return f"{len(lines)} program lines, {wire} wire commands confirmed"


def run_summary(result: RunResult) -> str:
    """One paragraph: how many commands ran, where the parts ended up."""
    lines = [
        f"{'completed' if result.completed else 'stopped'}: {run_counts(result)}"
        + (f", journal {result.journal}" if result.journal else "")
    ]
    if result.error is not None:
        lines.append(f"error: {result.error}")
    if result.scene:
        for part in result.scene.get("parts", []):
            where = ", ".join(part.get("support") or []) or "nothing"
            extra = f", in {part['inserted_in']}" if part.get("inserted_in") else ""
            extra += f", around {part['around']}" if part.get("around") else ""
            x, y, z = part["position"]
            lines.append(f"  {part['part']:<14} at ({x:.1f}, {y:.1f}, {z:.1f}) on {where}{extra}")
    return "\n".join(lines)


@dataclass(slots=True)
class PipelineResult:
    """Every stage that ran, in order; ``error`` is the first failure, if any."""

    stages: list[Stage] = field(default_factory=list)

    def __getitem__(self, name: str) -> Any:
        for stage in self.stages:
            if stage.name == name:
                return stage.value
        raise KeyError(name)

    @property
    def error(self) -> VrteachError | None:
        """The error of the stage that failed, or ``None``."""
        return next((s.error for s in self.stages if s.error is not None), None)

    @property
    def failed_stage(self) -> str | None:
        """The name of the stage that failed, or ``None``."""
        return next((s.name for s in self.stages if s.error is not None), None)

    @property
    def ok(self) -> bool:
        """Whether every stage that ran succeeded."""
        return self.error is None

    def raise_for_error(self) -> PipelineResult:
        """Raise the failing stage's error; return ``self`` when there was none."""
        if self.error is not None:
            raise self.error
        return self

    def __str__(self) -> str:
        blocks = []
        for stage in self.stages:
            head = f"== {stage.name} ({stage.seconds:.2f} s)"
            if stage.error is not None:
                body = (
                    stage.error.render()
                    if isinstance(stage.error, UserError)
                    else f"error: {stage.error}"
                )
            else:
                body = stage_text(stage.name, stage.value)
            blocks.append(f"{head}\n{body}")
        return "\n\n".join(blocks)

    def to_json(self) -> dict[str, Any]:
        """Every stage as JSON-ready data."""
        return {
            "stages": [s.to_json() for s in self.stages],
            "ok": self.ok,
            "failed_stage": self.failed_stage,
        }


class Pipeline:
    """The configured chain: teaching layout, rules, plug-ins and the robot URL.

    ``rules`` are rule-file paths (or ``(name, text)`` pairs) loaded after the
    shipped part classes, RV-M1 primitives and assembly rules (so a rule of
    yours that is more specific than a shipped one wins, see docs/rules.md);
    with ``assembly=False`` the shipped assembly rules are left out and yours
    supply the task level. A :class:`Ruleset` is used as it is. The other names
    select plug-ins by their registry names. ``allow_unguarded`` runs guarded
    motions on a robot without a force-torque sensor (``--allow-unguarded``).
    """

    def __init__(
        self,
        teach_layout: Layout,
        *,
        rules: Sequence[str | Path | tuple[str, str]] | Ruleset | None = None,
        automaton: str | Path = "pick-and-place",
        recogniser: str = "threshold",
        locator: str = "hsv",
        replanner: str = "precedence",
        robot_model: str = "rv-m1",
        robot: str = "movemaster+sim://?time_scale=0",
        assembly: bool = True,
        allow_unguarded: bool = False,
    ) -> None:
        self.teach_layout = teach_layout
        self.allow_unguarded = allow_unguarded
        self.automaton = automaton
        self.recogniser = recogniser
        self.locator = locator
        self.replanner = replanner
        self.robot_model = robot_model
        self.robot = robot
        if isinstance(rules, Ruleset):
            self.ruleset = rules
        else:
            extra = [r if isinstance(r, tuple) else Path(r) for r in rules or ()]
            self.ruleset = default_ruleset(*extra, base_only=not assembly)
        self.engine = Engine(self.ruleset)

    def recognise(self, stream: GloveStream) -> Recognition:
        """The task-level commands of a demonstration over the teaching layout."""
        return recognise(stream, self.teach_layout, self.automaton, self.recogniser, strict=True)

    def locate(
        self,
        image: Image,
        calibration: Calibration,
        parts: Layout,
        depth: npt.NDArray[np.uint16] | None = None,
    ) -> Location:
        """The task cell's parts found in a camera image (``parts``: kinds, colours, heights)."""
        return locate(image, calibration, parts, depth=depth, locator=self.locator)

    def bind(
        self,
        commands: Sequence[Form],
        task_layout: Layout,
        unlocated: Mapping[tuple[str, str], str] | None = None,
    ) -> Binding:
        """The taught commands bound to the task cell's parts (``unlocated``: what the
        camera missed and why; only the parts the commands need matter)."""
        return bind(commands, self.teach_layout, task_layout, unlocated=unlocated)

    def plan(self, binding: Binding) -> Plan:
        """The bound commands in an order the robot can follow, with the reasons."""
        return replan(binding.commands, binding.layout, self.robot_model, replanner=self.replanner)

    def expand(self, commands: Sequence[Form], layout: Layout) -> Expansion:
        """The RV-M1 program of ``commands`` over the world of ``layout``."""
        world = World.from_layout(layout, self.ruleset)
        return self.engine.expand(list(commands), world)

    def execute(
        self,
        program: Program,
        layout: Layout,
        journal: str | Path | None = None,
        *,
        resume: str | Path | None = None,
        progress: RunProgress | None = None,
    ) -> RunResult:
        """Run a program on the configured robot (a simulated one moves ``layout``'s parts).

        ``resume`` continues the run journaled in that file instead (``journal``
        is then not used); ``progress(done, total, command)`` is called before
        every program line, as ``vrteach run`` shows it. A resumed run on a
        simulated controller starts from the cell the journaled run left
        (:func:`resumed_cell`).
        """
        config = RunConfig(check=CheckConfig(require_sensor=not self.allow_unguarded))
        if resume is not None:
            return run_program(
                program,
                self.robot,
                layout=layout,
                resume=resume,
                progress=progress,
                config=config,
                **resumed_cell(resume, self.robot, layout),
            )
        return run_program(
            program, self.robot, layout=layout, journal=journal, progress=progress, config=config
        )

    def run(
        self,
        stream: GloveStream,
        image: Image | None = None,
        calibration: Calibration | None = None,
        *,
        parts: Layout | None = None,
        depth: npt.NDArray[np.uint16] | None = None,
        task_layout: Layout | None = None,
        until: str | None = None,
        journal: str | Path | None = None,
        progress: Callable[[Stage], None] | None = None,
        resume: str | Path | None = None,
        run_progress: RunProgress | None = None,
    ) -> PipelineResult:
        """Chain the stages, stopping after ``until`` or at the first failure.

        Give either a camera ``image`` with its ``calibration`` and the expected
        ``parts`` (kinds, colours and heights of the cell), or an already known
        ``task_layout`` (the locate stage then passes it through). ``progress``
        is called after every stage (before the next one starts: a program is
        in hand before the run stage sends anything); ``run_progress`` during
        the run, and ``resume`` continues the run journaled in that file.
        """
        if until is not None and until not in STAGES:
            raise PipelineError(
                f"unknown stage {until!r}",
                code="pipeline/stage",
                hint="stages: " + ", ".join(STAGES),
            )
        result = PipelineResult()

        def step(name: str, action: Callable[[], Any]) -> Any:
            stage = Stage(name)
            started = time.perf_counter()
            try:
                stage.value = action()
            except VrteachError as exc:
                stage.error = exc
            stage.seconds = time.perf_counter() - started
            result.stages.append(stage)
            if progress is not None:
                progress(stage)
            return stage.value if stage.error is None else None

        def located() -> Any:
            if task_layout is not None:
                return task_layout
            if image is None or calibration is None or parts is None:
                raise PipelineError(
                    "the locate stage needs a camera image, its calibration and the expected "
                    "parts (or a task layout)",
                    code="pipeline/no-camera",
                )
            return self.locate(image, calibration, parts, depth)

        recognition = step("recognise", lambda: self.recognise(stream))
        if recognition is None or until == "recognise":
            return result
        location = step("locate", located)
        if location is None or until == "locate":
            return result
        cell = location.layout if isinstance(location, Location) else location
        missing = location.missing if isinstance(location, Location) else None
        binding = step("bind", lambda: self.bind(recognition.commands, cell, missing))
        if binding is None or until == "bind":
            return result
        plan = step("plan", lambda: self.plan(binding))
        if plan is None or until == "plan":
            return result
        expansion = step("expand", lambda: self.expand(plan.commands, binding.layout))
        if expansion is None or until == "expand":
            return result
        step(
            "run",
            lambda: self.execute(
                expansion.program, binding.layout, journal, resume=resume, progress=run_progress
            ),
        )
        return result
