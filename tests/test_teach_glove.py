"""Glove streams: the vrteach-glove/1 format, its validation and its policies."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from vrteach.teach.errors import GloveError
from vrteach.teach.glove import (
    Calibration,
    GloveHeader,
    Limits,
    make_stream,
    read_glove,
    read_glove_text,
)

HEADER = '{"format": "vrteach-glove/1", "rate_hz": 60, "device": "test"}'
F10 = "[5, 5, 5, 5, 5, 5, 5, 5, 5, 5]"


def line(
    t: float, fingers: str = F10, rot: str = "[1, 0, 0, 0]", pos: str = "[0, 250, 100]"
) -> str:
    return f'{{"t": {t}, "pos": {pos}, "rot": {rot}, "fingers": {fingers}}}'


def stream_text(*samples: str, header: str = HEADER) -> str:
    return "\n".join([header, *samples]) + "\n"


GOOD = [line(0.0), line(1 / 60), line(2 / 60)]

# (bad line, code, message, the field the caret points at) — the bad line is line 3 of the file.
MALFORMED = [
    (line(0.05, fingers="[5, 5, 5, 5, 5, 5, 5, 5, 5]"), "glove/finger-count",
     "'fingers' has 9 finger angles, expected 10", "fingers"),
    (line(0.05, fingers="[5, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5]"), "glove/finger-count",
     "'fingers' has 11 finger angles, expected 10", "fingers"),
    (line(0.05, pos="[0, NaN, 100]"), "glove/not-finite", "'pos' holds NaN or infinity", "pos"),
    (line(0.05, fingers="[5, 5, 5, Infinity, 5, 5, 5, 5, 5, 5]"), "glove/not-finite",
     "'fingers' holds NaN or infinity", "fingers"),
    ('{"t": NaN, "pos": [0, 250, 100], "rot": [1, 0, 0, 0], "fingers": ' + F10 + "}",
     "glove/not-finite", "'t' holds NaN or infinity", "t"),
    (line(0.0), "glove/time-order", "time repeats: t = 0 after t = 0", "t"),
    (line(-0.5), "glove/time-order", "time goes backwards: t = -0.5 after t = 0", "t"),
    (line(0.9), "glove/gap", "gap of 0.900 s before this sample (limit 0.5 s)", "t"),
    (line(0.05, rot="[0.8, 0, 0, 0]"), "glove/quaternion",
     "'rot' is not a unit quaternion (length 0.800)", "rot"),
    (line(0.05, rot="[1, 0, 0]"), "glove/length", "'rot' has 3 numbers, expected 4", "rot"),
    ('{"t": 0.05, "pos": [0, 250, 100]}', "glove/missing-field", "sample has no 'rot' field", None),
    ('{"t": "soon", "pos": [0, 250, 100], "rot": [1, 0, 0, 0], "fingers": ' + F10 + "}",
     "glove/not-a-number", "'t' must be a number", "t"),
    ("[1, 2, 3]", "glove/not-an-object", "a sample line must be a JSON object", None),
    ('{"t": 0.05, "pos": [0, 250', "glove/bad-json", "not JSON (Expecting ',' delimiter)", None),
]  # fmt: skip


@pytest.mark.parametrize(("bad", "code", "message", "field"), MALFORMED)
def test_every_malformed_line_is_an_error_with_its_line_and_column(
    bad: str, code: str, message: str, field: str | None
) -> None:
    column = bad.index(f'"{field}"') + 1 if field else 1
    text = stream_text(line(0.0), bad, line(0.1))
    with pytest.raises(GloveError) as info:
        read_glove_text(text, "demo.glove.jsonl")
    err = info.value
    assert (err.code, err.message, err.line) == (code, message, 3)
    assert str(err) == f"demo.glove.jsonl:3:{column}: {message}"
    rendered = err.render().splitlines()
    assert rendered[1].strip() == bad
    assert rendered[2].index("^") - rendered[1].index(bad[0]) == column - 1


@pytest.mark.parametrize(("bad", "code", "message", "field"), MALFORMED)
def test_drop_policy_drops_and_counts_bad_lines(
    bad: str, code: str, message: str, field: str | None
) -> None:
    text = stream_text(line(0.0), bad, line(0.1))
    stream = read_glove_text(text, "demo.glove.jsonl", policy="drop")
    if code == "glove/gap":
        # A gap is recorded, but no sample is wrong: it is kept (and so the next
        # line, at t = 0.1, goes back in time and is dropped).
        assert (len(stream), stream.dropped) == (2, 1)
        assert stream.t.tolist() == [0.0, 0.9]
        assert [(i.line, i.code) for i in stream.issues] == [(3, code), (4, "glove/time-order")]
        return
    else:
        assert (len(stream), stream.dropped) == (2, 1)
        assert stream.t.tolist() == [0.0, 0.1]
    assert [(i.line, i.code, i.message) for i in stream.issues] == [(3, code, message)]


def test_gap_limit_is_configurable() -> None:
    text = stream_text(line(0.0), line(0.9))
    assert len(read_glove_text(text, limits=Limits(max_gap=1.0))) == 2
    with pytest.raises(GloveError, match=r"gap of 0.900 s before this sample \(limit 0.2 s\)"):
        read_glove_text(text, limits=Limits(max_gap=0.2))


def test_quaternion_tolerance_is_configurable_and_rot_is_normalised() -> None:
    text = stream_text(line(0.0, rot="[0.97, 0, 0, 0]"))
    stream = read_glove_text(text)
    assert stream.rot[0].tolist() == [1.0, 0.0, 0.0, 0.0]
    with pytest.raises(GloveError, match=r"length 0\.970"):
        read_glove_text(text, limits=Limits(quaternion_tolerance=0.01))


@pytest.mark.parametrize(
    ("header", "code", "message"),
    [
        (
            '{"format": "vrteach-glove/2", "rate_hz": 60}',
            "glove/format",
            "unknown format 'vrteach-glove/2'; this vrteach reads 'vrteach-glove/1'",
        ),
        (
            '{"rate_hz": 60}',
            "glove/no-header",
            'the first line must be the header {"format": "vrteach-glove/1", …}',
        ),
        (
            '{"format": "vrteach-glove/1", "rate_hz": -1}',
            "glove/header",
            "'rate_hz' must be a positive number",
        ),
        (
            '{"format": "vrteach-glove/1", "calibration": {"open": [1, 2]}}',
            "glove/calibration",
            '\'calibration\' must be {"open": [10 angles], "closed": [10 angles]}',
        ),
    ],
)
def test_header_errors_are_fatal_even_when_dropping(header: str, code: str, message: str) -> None:
    with pytest.raises(GloveError) as info:
        read_glove_text(stream_text(*GOOD, header=header), "g.jsonl", policy="drop")
    assert (info.value.code, info.value.message, info.value.line) == (code, message, 1)
    assert str(info.value).startswith("g.jsonl:1:")


def test_empty_and_missing_files() -> None:
    with pytest.raises(GloveError, match="empty glove stream"):
        read_glove_text("\n\n", "e.jsonl")
    with pytest.raises(GloveError, match="no such file"):
        read_glove("/nonexistent/demo.glove.jsonl")


def test_write_then_read_round_trips(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    n = 50
    t = np.arange(n) / 60.0
    pos = rng.normal(0, 100, (n, 3))
    q = rng.normal(0, 1, (n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    fingers = rng.uniform(0, 90, (n, 10))
    cal = Calibration((5.0,) * 10, (80.0,) * 10)
    header = GloveHeader(60.0, "unit", cal, (("user", "ada"),))
    stream = make_stream(t, pos, q, fingers, header)
    path = tmp_path / "demo.glove.jsonl"
    stream.write(path)
    back = read_glove(path)
    assert back.header == header
    assert json.loads(path.read_text().splitlines()[0]) == {
        "format": "vrteach-glove/1",
        "rate_hz": 60.0,
        "device": "unit",
        "calibration": {"open": [5.0] * 10, "closed": [80.0] * 10},
        "user": "ada",
    }
    np.testing.assert_allclose(back.pos, pos, atol=0.005)
    np.testing.assert_allclose(back.rot, q, atol=1e-4)
    np.testing.assert_allclose(back.fingers, fingers, atol=0.005)
    assert back.to_jsonl() == stream.to_jsonl()
    assert back.calibration == cal


def test_calibration_from_recordings() -> None:
    cal = Calibration.from_samples(np.full((5, 10), 4.0), np.full((7, 10), 70.0))
    assert cal == Calibration((4.0,) * 10, (70.0,) * 10)


def test_a_line_that_is_not_utf8_is_reported_with_its_line(tmp_path: Path) -> None:
    path = tmp_path / "latin.glove.jsonl"
    body = stream_text(*GOOD).encode().split(b"\n")
    body[2] = body[2].replace(b'"t"', b'"t\xe9"', 1)  # a Latin-1 byte in line 3
    path.write_bytes(b"\n".join(body))
    with pytest.raises(GloveError) as info:
        read_glove(path)
    err = info.value
    assert (err.code, err.line) == ("glove/not-utf8", 3)
    assert str(err) == f"{path}:3:4: line 3 is not UTF-8 text (a bad byte at column 4)"
    rendered = err.render().splitlines()
    assert rendered[1].strip() == '{"t\ufffd": 0.016666666666666666, "pos": [0, 250, 100], ' + (
        '"rot": [1, 0, 0, 0], "fingers": [5, 5, 5, 5, 5, 5, 5, 5, 5, 5]}'
    )
    dropped = read_glove(path, policy="drop")
    assert (len(dropped), dropped.dropped) == (2, 1)
    assert [i.to_json() for i in dropped.issues] == [
        {
            "line": 3,
            "code": "glove/not-utf8",
            "message": "line 3 is not UTF-8 text (a bad byte at column 4)",
        }
    ]
    # In the header it is always an error.
    path.write_bytes(b'{"format": "vrteach-glove/1", "device": "\xff"}\n' + body[1])
    with pytest.raises(GloveError, match="line 1 is not UTF-8"):
        read_glove(path, policy="drop")


def test_a_file_is_read_as_a_stream_in_bounded_memory(tmp_path: Path) -> None:
    """Memory grows with the samples kept, not with the text: peak traced memory stays
    within 1.6 times the arrays read (the whole-file reader held the text, its lines and
    a Python object per sample: about eight times)."""
    import tracemalloc

    rng = np.random.default_rng(1)
    n = 10_000
    stream = make_stream(
        np.arange(n) / 60.0,
        rng.normal(0, 100, (n, 3)),
        np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        rng.uniform(0, 90, (n, 10)),
        GloveHeader(60.0, "big"),
    )
    path = tmp_path / "big.glove.jsonl"
    stream.write(path)
    size = path.stat().st_size
    tracemalloc.start()
    try:
        got = read_glove(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    arrays = got.t.nbytes + got.pos.nbytes + got.rot.nbytes + got.fingers.nbytes
    assert size > arrays
    assert peak < 1.6 * arrays + 300_000
    assert got.to_jsonl() == stream.to_jsonl()  # the same samples
