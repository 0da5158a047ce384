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
import numpy as np
import numpy.typing as npt

from vrteach.lang.errors import UserError, VrteachError
from vrteach.lang.forms import Float, Int, List, Symbol
from vrteach.lang.printer import to_text
from vrteach.pipeline import Pipeline, PipelineResult, Stage, stage_text
from vrteach.resources import atomic_write, ruleset_path
from vrteach.robot import RunResult
from vrteach.rules.program import dumps_json
from vrteach.task import Calibration, Location, Plan, render_cell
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
        what = to_text(command)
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
        atomic_write(folder / "demo.glove.jsonl", stream.to_jsonl())
        write_cell(folder, rendered.image, rendered.depth, rendered.calibration)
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
                write_stage(folder, stage)

    result = pipeline.run(
        stream,
        rendered.image,
        rendered.calibration,
        parts=cell,
        depth=rendered.depth,
        journal=folder / "journal.jsonl" if folder is not None else None,
        progress=progress,
    )
    checks = case_checks(result, name)
    for c in checks:
        echo(f"   {'ok  ' if c.ok else 'FAIL'} {c.what}: {c.detail}")
    outcome = CaseResult(name, result, checks, time.perf_counter() - started, folder)
    if folder is not None:
        write_result(folder, f"case {name}", outcome)
    return outcome


def case_checks(result: PipelineResult, name: str | None = None) -> list[Check]:
    """The final-state checks of a finished run (none when it did not finish)."""
    run = result["run"] if result.ok else None
    if not isinstance(run, RunResult) or run.scene is None:
        return []
    plan: Plan = result["plan"]
    checks = final_checks(plan.commands, run.scene)
    extra = EXTRA_CHECKS.get(name or "")
    if extra is not None:
        checks.extend(extra(run.scene))
    return checks


def _indent(text: str) -> str:
    return "\n".join("   " + line for line in text.splitlines())


def write_png(path: Path, image: Any) -> None:
    """Write an image (8-bit colour or 16-bit grey) as PNG, atomically, with the umask."""
    ok, data = cv2.imencode(".png", image)
    if not ok:
        raise VrteachError(f"could not encode {path} as PNG")
    atomic_write(path, data.tobytes())


def depth_preview(depth: npt.NDArray[np.uint16]) -> npt.NDArray[np.uint8]:
    """A 16-bit depth image (mm) as a colour picture for people: near is warm, far is cool.

    The range is stretched over the depths present (zeros, no reading, stay
    black), so the parts' heights show as colour steps against the table.
    """
    valid = depth > 0
    if not valid.any():
        return np.zeros((*depth.shape, 3), np.uint8)
    near, far = int(depth[valid].min()), int(depth[valid].max())
    span = max(far - near, 1)
    scaled = np.zeros(depth.shape, np.uint8)
    scaled[valid] = (255 - (depth[valid].astype(np.int64) - near) * 255 // span).astype(np.uint8)
    picture = cv2.applyColorMap(scaled, cv2.COLORMAP_JET)
    picture[~valid] = 0
    return np.asarray(picture, np.uint8)


def write_cell(folder: Path, image: Any, depth: Any, calibration: Calibration | None) -> None:
    """The camera's view of the task cell: ``cell.png``, depth (16 bit and preview), calibration."""
    write_png(folder / "cell.png", image)
    if depth is not None:
        write_png(folder / "cell-depth.png", depth)
        write_png(folder / "cell-depth-preview.png", depth_preview(depth))
    if calibration is not None:
        atomic_write(
            folder / "calibration.json", json.dumps(calibration.to_json(), indent=2) + "\n"
        )


def write_stage(folder: Path, stage: Stage) -> None:
    """Write what a finished stage produced into ``folder`` (see :data:`FILES`)."""
    value = stage.value
    if stage.name == "recognise" and isinstance(value, Recognition):
        atomic_write(folder / "commands.txt", "".join(to_text(c) + "\n" for c in value.commands))
        value.storyboard(folder / "storyboard.png")
    elif stage.name == "locate":
        overlay = getattr(value, "overlay", None)
        if overlay is not None:
            write_png(folder / "overlay.png", overlay)
        layout = value.layout if isinstance(value, Location) else value
        if isinstance(layout, Layout):
            atomic_write(folder / "task-layout.vrl", layout.to_text())
    elif stage.name == "plan" and isinstance(value, Plan):
        atomic_write(folder / "network.dot", to_dot(value))
        write_png(folder / "network.png", draw_network(value))
        atomic_write(folder / "plan.json", json.dumps(value.to_json(), indent=2) + "\n")
        atomic_write(folder / "planned.vrl", "".join(to_text(c) + "\n" for c in value.commands))
    elif stage.name == "expand":
        program = value.program
        atomic_write(folder / "program.rvm", program.to_text())
        atomic_write(folder / "program.json", dumps_json(program))


FILES: tuple[tuple[str, str], ...] = (
    ("storyboard.png", "storyboard: the demonstration, event by event"),
    ("cell.png", "the camera's view of the task cell"),
    ("cell-depth-preview.png", "depth image, colour-mapped (near is warm)"),
    ("overlay.png", "what the locator found in the camera image"),
    ("network.png", "the precedence network and both orders"),
    ("demo.glove.jsonl", "the glove stream"),
    ("commands.txt", "the recognised commands"),
    ("cell-depth.png", "depth image, 16 bit, mm (for programs)"),
    ("calibration.json", "the camera calibration"),
    ("task-layout.vrl", "the task cell's layout (located or given)"),
    ("network.dot", "the precedence network (Graphviz)"),
    ("plan.json", "the plan with its reasons"),
    ("planned.vrl", "the bound, replanned commands (vrteach expand reads them)"),
    ("program.rvm", "the RV-M1 program (vrteach run reads it)"),
    ("program.json", "the RV-M1 program as JSON"),
    ("journal.jsonl", "the run's journal (vrteach run --resume reads it)"),
    ("result.json", "every stage and check as JSON"),
)
"""The files a case folder may hold, pictures first, with what each is."""


def case_summary(title: str, folder: Path, outcome: CaseResult, notes: Sequence[str] = ()) -> str:
    """``summary.md`` of one folder: the outcome, the checks and a link to every file in it."""
    result = outcome.result
    if result.failed_stage:
        verdict = f"FAILED at {result.failed_stage}"
    elif not outcome.checks:
        verdict = "no final-state checks (the run did not finish)"
    else:
        passed = sum(c.ok for c in outcome.checks)
        verdict = f"{passed}/{len(outcome.checks)} checks pass"
    lines = [f"# {title}", "", f"{verdict}; {outcome.seconds:.1f} s", ""]
    for stage in result.stages:
        status = "ok" if stage.error is None else "failed"
        lines.append(f"- {stage.name}: {status} ({stage.seconds:.2f} s)")
    if result.error is not None:
        err = result.error
        text = err.render() if isinstance(err, UserError) else str(err)
        lines += ["", "```", text, "```"]
    if outcome.checks:
        lines += ["", "## checks", ""]
        lines += [f"- {'ok' if c.ok else 'FAIL'} `{c.what}`: {c.detail}" for c in outcome.checks]
    lines += [f"- note: {n}" for n in notes]
    lines += ["", "## files", ""]
    for name, what in FILES:
        if (folder / name).is_file() or name == "result.json":
            picture = name.endswith(".png") and name != "cell-depth.png"  # 16 bit: dark
            lines.append(f"- [{name}]({name}): {what}")
            if picture:
                lines += ["", f"  ![{what}]({name})", ""]
    return "\n".join(lines).rstrip("\n") + "\n"


def write_result(folder: Path, title: str, outcome: CaseResult, notes: Sequence[str] = ()) -> None:
    """Write ``result.json`` and ``summary.md`` (linking every file) into ``folder``."""
    data = outcome.to_json()
    if notes:
        data["notes"] = list(notes)
    atomic_write(
        folder / "result.json", json.dumps(data, indent=2, sort_keys=True, default=str) + "\n"
    )
    atomic_write(folder / "summary.md", case_summary(title, folder, outcome, notes))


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


def index_page(results: Sequence[CaseResult], table: str) -> str:
    """``index.md`` (and ``summary.md``) of the output folder: the table, then every case's
    summary and files."""
    lines = ["# vrteach demo", "", table.rstrip("\n"), ""]
    for r in results:
        lines.append(f"## [{r.name}]({r.name}/summary.md)")
        lines.append("")
        if r.folder is not None:
            for name, what in FILES:
                if (r.folder / name).is_file():
                    lines.append(f"- [{what}]({r.name}/{name})")
        lines.append("")
    return "\n".join(lines).rstrip("\n") + "\n"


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
    if out is not None and results:
        echo(f"replay a case in the 3-D page: vrteach view {out / results[-1].name}")
    if out is not None:
        index = index_page(results, table)
        atomic_write(out / "summary.md", index)
        atomic_write(out / "index.md", index)
        atomic_write(
            out / "summary.json",
            json.dumps(
                {"seconds": round(total, 3), "cases": [r.to_json() for r in results]},
                indent=2,
                sort_keys=True,
                default=str,
            )
            + "\n",
        )
    return results
