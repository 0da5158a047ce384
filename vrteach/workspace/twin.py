"""Run a demonstration on the arm twin: the pipeline's stages, then the simulated RV-M1.

:func:`run_task` takes a recorded stream through the same stages as
``vrteach teach`` (recognise, locate in a rendered camera image of the task
cell, bind, plan, expand) and executes the program on an in-process simulated
controller, recording a *frame* before each primitive and at the end: the
controller's own joint angles (waist, shoulder, elbow, wrist pitch, roll), the
hand, the tool tip and every part of the simulated scene. The page animates
the twin from those frames; it computes nothing itself except drawing the
links from the joint angles.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vrteach.lang.errors import UserError, VrteachError
from vrteach.pipeline import Pipeline, paper_notation, stage_text
from vrteach.robot import run_program
from vrteach.robot.kinematics import RV_M1
from vrteach.robot.movemaster.simulator import Controller, Fault, SimConfig
from vrteach.task import render_cell
from vrteach.task.plan import Plan
from vrteach.teach.glove import GloveStream
from vrteach.workspace.protocol import message
from vrteach.workspace.session import layout_json
from vrteach.world.layout import Layout

StageHook = Callable[[dict[str, Any]], None]


@dataclass(slots=True)
class TwinRun:
    """What :func:`run_task` produced: the ``run_stage`` messages and the ``run_result``."""

    stages: list[dict[str, Any]] = field(default_factory=list)
    result: dict[str, Any] = field(default_factory=dict)


def arm_json(layout: Layout) -> dict[str, Any]:
    """The twin's geometry: RV-M1 link lengths (mm) and the base in the table frame."""
    a = RV_M1
    return {
        "d1": a.d1,
        "a2": a.a2,
        "a3": a.a3,
        "wrist": a.wrist,
        "tool": a.tool_length,
        "base": list(layout.robot_base),
    }


def _frame(ctrl: Controller, layout: Layout, i: int, command: str) -> dict[str, Any]:
    pose = ctrl.pose
    tip = layout.robot_to_table((pose.x, pose.y, pose.z))
    scene = ctrl.scene_json() or {"parts": []}
    return {
        "i": i,
        "command": command,
        "joints": [round(j, 3) for j in ctrl.joints],
        "hand_closed": bool(ctrl.hand_closed),
        "tip": [round(v, 2) for v in tip],
        "parts": [
            {"name": p["part"], "position": p["position"], "yaw": p["yaw"], "held": p["held"]}
            for p in scene["parts"]
        ],
    }


def run_task(
    stream: GloveStream,
    teach: Layout,
    cell: Layout,
    *,
    automaton: str | Path = "pick-and-place",
    recogniser: str = "threshold",
    seed: int = 1,
    on_stage: StageHook | None = None,
    faults: Sequence[Fault] = (),
) -> TwinRun:
    """The pipeline and the twin's frames for ``stream`` taught over ``teach``, run in
    ``cell`` (see the module documentation). Never raises a :class:`UserError`: a
    failure is the result's ``failure`` (the stage, the message, the frame)."""
    pipeline = Pipeline(teach, automaton=automaton, recogniser=recogniser, robot="sim://")
    out = TwinRun()
    failure: dict[str, Any] | None = None
    values: dict[str, Any] = {}

    def stage(name: str, action: Callable[[], Any]) -> Any:
        nonlocal failure
        started = time.perf_counter()
        try:
            value = action()
            ok, text = True, stage_text(name, value)
        except VrteachError as exc:
            value = None
            ok = False
            text = exc.render() if isinstance(exc, UserError) else str(exc)
            failure = {"stage": name, "message": text, "frame": None}
        msg = message(
            "run_stage",
            stage=name,
            ok=ok,
            text=text,
            seconds=round(time.perf_counter() - started, 3),
        )
        out.stages.append(msg)
        if on_stage is not None:
            on_stage(msg)
        values[name] = value
        return value

    rendered = render_cell(cell, seed=seed)
    recognition = stage("recognise", lambda: pipeline.recognise(stream))
    location = recognition and stage(
        "locate",
        lambda: pipeline.locate(rendered.image, rendered.calibration, cell, rendered.depth),
    )
    binding = location and stage(
        "bind", lambda: pipeline.bind(recognition.commands, location.layout)
    )
    plan: Plan | None = binding and stage("plan", lambda: pipeline.plan(binding))
    expansion = plan and stage("expand", lambda: pipeline.expand(plan.commands, binding.layout))
    frames: list[dict[str, Any]] = []
    program_text = ""
    if expansion:
        program = expansion.program
        program_text = program.to_text()
        ctrl = Controller(binding.layout, SimConfig(time_scale=0.0), faults)
        primitives = [p.command() for p in program.primitives]
        frames.append(_frame(ctrl, binding.layout, 0, "start"))

        def progress(done: int, total: int, text: str) -> None:
            if done > 0:
                frames.append(_frame(ctrl, binding.layout, done, primitives[done - 1]))

        def execute() -> Any:
            return run_program(
                program, "sim://", layout=binding.layout, controller=ctrl, progress=progress
            )

        stage("run", execute)
        if failure is not None and failure["stage"] == "run":
            frames.append(_frame(ctrl, binding.layout, len(frames), "stopped"))
            failure["frame"] = len(frames) - 1
    reasons: list[str] = []
    network: list[dict[str, Any]] = []
    order: list[str] = []
    if plan:
        reasons = [c.text for c in plan.changes]
        order = [paper_notation(c) for c in plan.commands]
        network = [
            {
                "before": f"op{e.before + 1}",
                "after": f"op{e.after + 1}",
                "kind": e.kind,
                "why": e.reason,
            }
            for e in plan.network.edges.values()
        ]
        if plan.unchanged:
            reasons = ["the operator's order is feasible; it is kept"]
        taught = plan.order_names(plan.operator_order)
        reasons.insert(0, f"operator order {taught} → planned {plan.order_names()}")
    shown = binding.layout if binding else cell
    out.result = message(
        "run_result",
        ok=failure is None,
        order=order,
        reasons=reasons,
        network=network,
        program=program_text,
        arm=arm_json(shown),
        cell=layout_json(shown),
        frames=frames,
        failure=failure,
    )
    return out


RUN_FILE = "run.json"
"""The run's messages in a session folder (what ``vrteach view`` replays)."""


def write_run(folder: Path, run: TwinRun) -> Path:
    """Write ``run.json`` (the stages and the result) into a session folder; its path."""
    from vrteach.workspace.recording import write_atomic

    path = folder / RUN_FILE
    write_atomic(path, json.dumps({"stages": run.stages, "result": run.result}) + "\n")
    return path
