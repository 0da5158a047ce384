"""The Pipeline API: each stage an inspectable value; until; the first failure stops it."""

from __future__ import annotations

import json

import pytest

from vrteach.demo import final_checks, task_layout
from vrteach.lang.reader import read
from vrteach.pipeline import STAGES, Pipeline, PipelineError, paper_notation
from vrteach.task import render_cell
from vrteach.teach import demonstrate, load_case


@pytest.fixture(scope="module")
def peg() -> tuple[Pipeline, object]:
    case = load_case("peg-in-hole")
    return Pipeline(case.layout), demonstrate("peg-in-hole", seed=1)


def test_until_recognise_stops_after_the_first_stage(peg: tuple[Pipeline, object]) -> None:
    pipeline, stream = peg
    result = pipeline.run(stream, until="recognise")  # type: ignore[arg-type]
    assert [s.name for s in result.stages] == ["recognise"]
    assert result.ok
    assert [paper_notation(c) for c in result["recognise"].commands] == [
        "pick_up PEG GREEN",
        "put PEG GREEN into HOLE RED",
    ]
    assert str(result).splitlines()[1:] == [
        "(pick_up PEG GREEN)",
        "(put PEG GREEN into HOLE RED)",
    ]


def test_every_stage_with_a_known_task_layout(peg: tuple[Pipeline, object]) -> None:
    pipeline, stream = peg
    cell = task_layout("peg-in-hole")
    result = pipeline.run(stream, task_layout=cell)  # type: ignore[arg-type]
    assert [s.name for s in result.stages] == list(STAGES)
    assert result.ok, str(result)
    program = result["expand"].program
    assert program[0].name == "MP" and program[-1].name == "MS"
    run = result["run"]
    assert run.completed
    checks = final_checks(result["plan"].commands, run.scene)
    assert [(c.what, c.ok) for c in checks] == [("(put PEG GREEN into HOLE RED)", True)]
    data = json.loads(json.dumps(result.to_json(), default=str))
    assert [s["stage"] for s in data["stages"]] == list(STAGES)
    assert data["ok"] is True


def test_camera_path_locates_the_parts(peg: tuple[Pipeline, object]) -> None:
    pipeline, stream = peg
    cell = task_layout("peg-in-hole")
    rendered = render_cell(cell, seed=2)
    result = pipeline.run(
        stream,  # type: ignore[arg-type]
        rendered.image,
        rendered.calibration,
        parts=cell,
        depth=rendered.depth,
        until="bind",
    )
    assert result.ok, str(result)
    located = result["locate"].layout
    for part in cell:
        found = located.part(part.kind, part.color)
        assert abs(found.position[0] - part.position[0]) < 2.0
        assert abs(found.position[1] - part.position[1]) < 2.0


def test_a_failing_stage_stops_the_chain_and_keeps_its_error(peg: tuple[Pipeline, object]) -> None:
    pipeline, stream = peg
    wrong = read(
        "(deflayout elsewhere (part peg blue (position 0 300 0) (size 20 20 60))"
        " (part hole red (position 100 300 0) (size 60 60 30) (bore 22)))"
    )[0]
    from vrteach.world.layout import layout_from_form

    result = pipeline.run(stream, task_layout=layout_from_form(wrong))  # type: ignore[arg-type]
    assert [s.name for s in result.stages] == ["recognise", "locate", "bind"]
    assert result.failed_stage == "bind"
    assert result.error is not None and "peg green" in result.error.message.lower()
    with pytest.raises(type(result.error)):
        result.raise_for_error()


def test_locate_needs_a_camera_or_a_layout(peg: tuple[Pipeline, object]) -> None:
    pipeline, stream = peg
    result = pipeline.run(stream)  # type: ignore[arg-type]
    assert result.failed_stage == "locate"
    assert isinstance(result.error, PipelineError)
    assert result.error.message.startswith("the locate stage needs a camera image")


def test_unknown_stage_is_refused(peg: tuple[Pipeline, object]) -> None:
    pipeline, stream = peg
    with pytest.raises(PipelineError, match="unknown stage 'fly'"):
        pipeline.run(stream, until="fly")  # type: ignore[arg-type]
