"""``vrteach demo``: the paper's experiments end to end on built-in defaults.

Four cases — peg into hole, two rings onto a pole, a block onto two blocks,
and the replanning example (A and B on the table, C across them, D under C).
For each: the scripted operator demonstrates in the teaching layout, the
commands are recognised, a camera image of a *different* task cell is
rendered and the parts located, the commands are bound and replanned,
expanded into an RV-M1 program and executed on the simulated controller over
a pseudo-terminal; the final state of the simulated parts is then checked
against what the commands asked for. Everything is written to an output
folder; a summary table ends the run.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import cv2

from vrteach.lang.errors import UserError, VrteachError
from vrteach.lang.forms import Float, Int, List, Symbol
from vrteach.pipeline import Pipeline, PipelineResult, Stage, paper_notation, stage_text
from vrteach.resources import ruleset_path
from vrteach.robot import RunResult
from vrteach.rules.program import dumps_json
from vrteach.task import Plan, render_cell
from vrteach.task.graph import draw as draw_network
from vrteach.task.graph import to_dot
from vrteach.teach import CASES, Recognition, demonstrate, load_case
from vrteach.world.layout import Layout, load_layout

SEED = 1
"""The seed of every random process in the demo (operator, camera)."""


@dataclass(slots=True)
class Check:
    """One final-state check: what was asked, whether the simulated parts show it."""

    what: str
    ok: bool
    detail: str = ""

    def to_json(self) -> dict[str, Any]:
        """The check as a JSON-ready mapping."""
        return {"check": self.what, "ok": self.ok, "detail": self.detail}


@dataclass(slots=True)
class CaseResult:
    """One case's pipeline result, checks and where its files are."""

    name: str
    result: PipelineResult
    checks: list[Check] = field(default_factory=list)
    seconds: float = 0.0
    folder: Path | None = None

    @property
    def ok(self) -> bool:
        """Every stage ran and every check holds."""
        return self.result.ok and bool(self.checks) and all(c.ok for c in self.checks)

    def to_json(self) -> dict[str, Any]:
        """The case as a JSON-ready mapping."""
        return {
            "case": self.name,
            "ok": self.ok,
            "seconds": round(self.seconds, 3),
            "checks": [c.to_json() for c in self.checks],
            "pipeline": self.result.to_json(),
        }


def _key(items: Sequence[Any], i: int) -> str:
    return f"{items[i].key} {items[i + 1].key}"


def final_checks(commands: Sequence[List], scene: dict[str, Any]) -> list[Check]:
    """Check the simulated parts against every ``put`` of the executed commands.

    ``put X on Y`` → X rests on Y (or, for a pole, is threaded on it);
    ``put X on Y and Z`` → X rests on both; ``put X into Y`` → X is inserted
    in Y; ``put X on TABLE at x y`` → X stands on the table within 3 mm of
    (x, y). A part that a later command moves again is checked only there.
    """
    parts = {p["part"]: p for p in scene.get("parts", [])}
    last: dict[str, int] = {}
    puts: list[tuple[int, List]] = []
    for i, command in enumerate(commands):
        items = command.items
        if command.head_key == "put" and len(items) >= 5:
            last[_key(items, 1)] = i
            puts.append((i, command))
    checks: list[Check] = []
    for i, command in puts:
        items = command.items
        moved = _key(items, 1)
        if last[moved] != i:
            continue
        state = parts.get(moved)
        what = paper_notation(command)
        if state is None:
            checks.append(Check(what, False, f"{moved} is not in the simulated cell"))
            continue
        support = set(state.get("support") or [])
        relation = items[3].key if isinstance(items[3], Symbol) else ""
        if relation == "into":
            target = _key(items, 4)
            ok = state.get("inserted_in") == target
            checks.append(Check(what, ok, f"{moved} inserted in {state.get('inserted_in')}"))
        elif relation == "on" and isinstance(items[4], Symbol) and items[4].key == "table":
            x, y = (float(v.value) for v in items[6:8] if isinstance(v, (Int, Float)))
            px, py, pz = state["position"]
            off = math.hypot(px - x, py - y)
            ok = support == {"table"} and off <= 3.0 and abs(pz) < 0.5
            checks.append(
                Check(what, ok, f"{moved} on {', '.join(sorted(support))}, {off:.1f} mm off")
            )
        elif relation == "on":
            targets = [_key(items, 4)]
            if len(items) >= 9 and isinstance(items[6], Symbol) and items[6].key == "and":
                targets.append(_key(items, 7))
            if len(targets) == 1 and targets[0].startswith("pole "):
                ok = state.get("around") == targets[0]
                detail = f"{moved} around {state.get('around')}, on {', '.join(sorted(support))}"
            else:
                ok = set(targets) <= support
                detail = f"{moved} on {', '.join(sorted(support))}"
            checks.append(Check(what, ok, detail))
    return checks


def _below(scene: dict[str, Any], upper: str, lower: str) -> Check:
    parts = {p["part"]: p for p in scene.get("parts", [])}
    a, b = parts.get(upper), parts.get(lower)
    what = f"{upper.upper()} over {lower.upper()}"
    if a is None or b is None:
        return Check(what, False, "part missing")
    ax, ay, az = a["position"]
    bx, by, bz = b["position"]
    aw, ad, _ = a["size"]
    bh = b["size"][2]
    inside = abs(bx - ax) <= aw / 2 and abs(by - ay) <= ad / 2
    ok = inside and az >= bz + bh - 0.5
    return Check(what, ok, f"{lower} at ({bx:.1f}, {by:.1f}) under the span of {upper}")


def _stacked(scene: dict[str, Any], upper: str, lower: str) -> Check:
    parts = {p["part"]: p for p in scene.get("parts", [])}
    state = parts.get(upper, {})
    ok = lower in (state.get("support") or [])
    return Check(f"{upper.upper()} landed on {lower.upper()}", ok, f"on {state.get('support')}")


EXTRA_CHECKS: dict[str, Callable[[dict[str, Any]], list[Check]]] = {
    "rings-on-pole": lambda s: [_stacked(s, "ring red", "ring blue")],
    "bridge": lambda s: [_below(s, "block green", "block yellow")],
}
"""Checks beyond the commands' own: the second ring on the first; C over D."""


def task_layout(case: str) -> Layout:
    """The shipped task cell of a case (other positions and sizes than the teaching one)."""
    return load_layout(ruleset_path(f"layouts/{case}-task.vrl"))


def run_case(
    name: str,
    out: Path | None,
    *,
    seed: int = SEED,
    robot: str = "movemaster+sim://?time_scale=0",
    echo: Callable[[str], None] = print,
) -> CaseResult:
    """Run one case end to end; write its files under ``out/<case>/`` when ``out`` is given."""
    started = time.perf_counter()
    case = load_case(name)
    cell = task_layout(name)
    folder = None
    if out is not None:
        folder = out / name
        folder.mkdir(parents=True, exist_ok=True)
    echo(f"\n### {name}: teaching layout {case.layout.name!r}, task cell {cell.name!r}")
    stream = demonstrate(name, seed=seed)
    rendered = render_cell(cell, seed=seed)
    if folder is not None:
        stream.write(folder / "demo.glove.jsonl")
        _png(folder / "cell.png", rendered.image)
        if rendered.depth is not None:
            _png(folder / "cell-depth.png", rendered.depth)
        rendered.calibration.save(folder / "calibration.json")
    pipeline = Pipeline(case.layout, robot=robot)
    if folder is not None:
        # The demo regenerates its output folder: its journal is replaced, never resumed
        # (a journal is otherwise never overwritten without --new-journal).
        (folder / "journal.jsonl").unlink(missing_ok=True)

    def progress(stage: Stage) -> None:
        echo(f"-- {stage.name} ({stage.seconds:.2f} s)")
        if stage.error is not None:
            err = stage.error
            echo(err.render() if isinstance(err, UserError) else f"error: {err}")
        else:
            echo(_indent(stage_text(stage.name, stage.value)))
            if folder is not None:
                _write_stage(folder, stage)

    result = pipeline.run(
        stream,
        rendered.image,
        rendered.calibration,
        parts=cell,
        depth=rendered.depth,
        journal=folder / "journal.jsonl" if folder is not None else None,
        progress=progress,
    )
    checks: list[Check] = []
    run = result["run"] if result.ok else None
    if isinstance(run, RunResult) and run.scene is not None:
        plan: Plan = result["plan"]
        checks = final_checks(plan.commands, run.scene)
        extra = EXTRA_CHECKS.get(name)
        if extra is not None:
            checks.extend(extra(run.scene))
        for c in checks:
            echo(f"   {'ok  ' if c.ok else 'FAIL'} {c.what}: {c.detail}")
    outcome = CaseResult(name, result, checks, time.perf_counter() - started, folder)
    if folder is not None:
        (folder / "result.json").write_text(
            json.dumps(outcome.to_json(), indent=2, sort_keys=True, default=str) + "\n", "utf-8"
        )
    return outcome


def _indent(text: str) -> str:
    return "\n".join("   " + line for line in text.splitlines())


def _png(path: Path, image: Any) -> None:
    if not cv2.imwrite(str(path), image):
        raise VrteachError(f"could not write {path}")


def _write_stage(folder: Path, stage: Stage) -> None:
    value = stage.value
    if stage.name == "recognise" and isinstance(value, Recognition):
        (folder / "commands.txt").write_text(
            "".join(paper_notation(c) + "\n" for c in value.commands), "utf-8"
        )
        value.storyboard(folder / "storyboard.png")
    elif stage.name == "locate":
        overlay = getattr(value, "overlay", None)
        if overlay is not None:
            _png(folder / "overlay.png", overlay)
    elif stage.name == "plan" and isinstance(value, Plan):
        (folder / "network.dot").write_text(to_dot(value), "utf-8")
        _png(folder / "network.png", draw_network(value))
        (folder / "plan.json").write_text(json.dumps(value.to_json(), indent=2) + "\n", "utf-8")
    elif stage.name == "expand":
        program = value.program
        (folder / "program.rvm").write_text(program.to_text(), "utf-8")
        (folder / "program.json").write_text(dumps_json(program), "utf-8")


def summary_table(results: Sequence[CaseResult]) -> str:
    """The markdown summary: per case the plan, the program, the checks and the time."""
    lines = [
        "| case | commands | planned order | program | checks | time |",
        "|---|---:|---|---:|---|---:|",
    ]
    for r in results:
        stages = {s.name: s for s in r.result.stages}
        commands = stages.get("recognise")
        n_commands = len(commands.value.commands) if commands and commands.ok else 0
        plan = stages.get("plan")
        order = "—"
        if plan is not None and plan.ok:
            order = plan.value.order_names() + (" (replanned)" if not plan.value.unchanged else "")
        expand = stages.get("expand")
        n_prims = len(expand.value.program) if expand is not None and expand.ok else 0
        if r.result.failed_stage:
            verdict = f"FAILED at {r.result.failed_stage}"
        else:
            passed = sum(c.ok for c in r.checks)
            verdict = f"{passed}/{len(r.checks)} pass" + ("" if r.ok else " — FAILED")
        lines.append(
            f"| {r.name} | {n_commands} | {order} | {n_prims} lines | {verdict} | "
            f"{r.seconds:.1f} s |"
        )
    return "\n".join(lines) + "\n"


def run_demo(
    out: Path | None,
    cases: Sequence[str] = CASES,
    *,
    seed: int = SEED,
    robot: str = "movemaster+sim://?time_scale=0",
    stream: TextIO | None = None,
) -> list[CaseResult]:
    """Run the cases in order, printing every stage; write the summary to ``out``."""

    def echo(text: str) -> None:
        print(text, file=stream, flush=True)

    started = time.perf_counter()
    results = [run_case(c, out, seed=seed, robot=robot, echo=echo) for c in cases]
    table = summary_table(results)
    total = time.perf_counter() - started
    echo("\n## summary\n")
    echo(table)
    ok = sum(r.ok for r in results)
    echo(f"{ok}/{len(results)} cases pass in {total:.1f} s" + (f"; files in {out}/" if out else ""))
    if out is not None:
        (out / "summary.md").write_text(table, "utf-8")
        (out / "summary.json").write_text(
            json.dumps(
                {"seconds": round(total, 3), "cases": [r.to_json() for r in results]},
                indent=2,
                sort_keys=True,
                default=str,
            )
            + "\n",
            "utf-8",
        )
    return results
