"""The live serial glove, over a real pseudo-terminal."""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Iterator

import numpy as np
import pytest

from vrteach.lang.printer import to_text
from vrteach.teach.errors import GloveError
from vrteach.teach.live import LineFormat, LiveGlove, format_csv
from vrteach.teach.session import LiveRecognition, demonstrate, load_case, recognise


@pytest.fixture
def pty() -> Iterator[tuple[int, str]]:
    master, slave = os.openpty()
    name = os.ttyname(slave)
    yield master, name
    os.close(master)
    os.close(slave)


def send(master: int, lines: list[str]) -> threading.Thread:
    data = "".join(lines).encode()

    def run() -> None:
        view = memoryview(data)
        while view:
            n = os.write(master, view[:1024])
            view = view[n:]

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def test_csv_stream_over_a_pty_is_recognised_like_the_file(pty: tuple[int, str]) -> None:
    master, name = pty
    stream = demonstrate("peg-in-hole", seed=3)
    # Open the port first: pyserial flushes the input when it opens.
    with LiveGlove(name, timeout=0.2, header=stream.header) as glove:
        writer = send(master, [format_csv(s) for s in stream])
        live = glove.record(limit=len(stream), idle=5.0)
    writer.join(5)
    assert len(live) == len(stream) and live.dropped == 0
    np.testing.assert_array_equal(live.t, stream.t)
    np.testing.assert_array_equal(live.pos, stream.pos)
    np.testing.assert_array_equal(live.fingers, stream.fingers)
    layout = load_case("peg-in-hole").layout
    assert recognise(live, layout).texts() == recognise(stream, layout).texts()


def test_jsonl_with_header_and_a_bad_line_reports_its_line_number(pty: tuple[int, str]) -> None:
    master, name = pty
    header = {"format": "vrteach-glove/1", "rate_hz": 100, "device": "vpl"}
    good = [
        json.dumps({"t": i / 100, "pos": [0, 250, 100], "rot": [1, 0, 0, 0], "fingers": [5] * 10})
        for i in range(4)
    ]
    bad = json.dumps({"t": 0.035, "pos": [0, 250, 100], "rot": [1, 0, 0, 0], "fingers": [5] * 9})
    lines = [json.dumps(header), good[0], good[1], good[2], bad, good[3]]
    with LiveGlove(name, line_format="jsonl", timeout=0.2) as glove:
        send(master, [ln + "\n" for ln in lines])
        with pytest.raises(GloveError) as info:
            glove.record(idle=2.0)
        assert glove.header.device == "vpl" and glove.header.rate_hz == 100.0
    assert (info.value.line, info.value.code) == (5, "glove/finger-count")
    column = bad.index('"fingers"') + 1
    assert str(info.value) == f"{name}:5:{column}: 'fingers' has 9 finger angles, expected 10"


def test_drop_policy_and_host_clock_timestamps(pty: tuple[int, str]) -> None:
    master, name = pty
    fmt = LineFormat.parse("csv;:x,y,z,qw,qx,qy,qz,f0..f9,_")
    assert fmt.fields[0] == "x" and fmt.separator == ";" and fmt.fields[-1] == "_"
    row = ";".join(["1", "2", "3", "1", "0", "0", "0", *["7"] * 10, "99"])
    lines = [row, "1;2;nope", row, row.replace("1;0;0;0", "2;0;0;0"), row]
    ticks = iter(np.arange(10) * 0.01)
    glove = LiveGlove(
        name, line_format=fmt, policy="drop", timeout=0.2, clock=lambda: float(next(ticks))
    )
    with glove:
        send(master, [ln + "\n" for ln in lines])
        stream = glove.record(idle=1.0)
    assert len(stream) == 3 and stream.dropped == 2
    assert stream.t.tolist() == [0.0, 0.02, 0.04]  # each line stamped when it arrives
    assert [(i.line, i.code) for i in stream.issues] == [
        (2, "glove/finger-count"),
        (4, "glove/quaternion"),
    ]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("xml", "unknown line format 'xml'; use jsonl or csv[:fields]"),
        ("csv:t,x,y,z,qw", "line format 'csv:t,x,y,z,qw' lacks the fields f0, f1, f2, f3, f4,"),
        ("csv:t,x,y,w", "unknown field 'w' in line format 'csv:t,x,y,w'"),
    ],
)
def test_bad_line_formats(spec: str, message: str) -> None:
    with pytest.raises(GloveError) as info:
        LineFormat.parse(spec)
    assert info.value.message.startswith(message)


def test_a_port_that_does_not_open() -> None:
    with pytest.raises(GloveError, match="cannot open glove port /dev/nonexistent-glove"):
        LiveGlove("/dev/nonexistent-glove")


def test_live_recognition_emits_commands_as_samples_arrive(pty: tuple[int, str]) -> None:
    master, name = pty
    case = load_case("block-on-blocks")
    stream = demonstrate("block-on-blocks", seed=6)
    with LiveGlove(name, timeout=0.2, header=stream.header) as glove:
        writer = send(master, [format_csv(s) for s in stream])
        live = LiveRecognition(case.layout, glove.header)
        arrivals = []
        for i, sample in enumerate(glove.samples(limit=len(stream), idle=5.0)):
            arrivals.extend((i, to_text(c)) for c in live.push(sample))
    writer.join(5)
    result = live.finish()
    assert [c for _, c in arrivals] == [
        "(pick_up BLOCK YELLOW)",
        "(put BLOCK YELLOW on BLOCK RED and BLOCK GREEN)",
    ]
    batch = recognise(stream, case.layout)
    # Each command arrives within the recogniser's dwell of the event that emitted it (a
    # pick_up waits for the part to move: it is emitted later than its grasp).
    for (i, _), em in zip(arrivals, batch.emissions, strict=True):
        assert 0 <= i - batch.steps[em.emitted_step].event.index <= 10
    assert batch.emissions[0].event.symbol == "close" and batch.emissions[0].emitted_step > 1
    assert result.texts() == batch.texts() and result.events == batch.events
    assert result.complete
