"""Recognisers: Σ events from glove samples, batch and streaming alike."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.teach.errors import TeachError
from vrteach.teach.glove import Calibration, GloveHeader, GloveStream, make_stream
from vrteach.teach.operator import OperatorParams, simulate
from vrteach.teach.recogniser import (
    CentroidRecogniser,
    Event,
    Recogniser,
    Sigma,
    ThresholdRecogniser,
    get_recogniser,
    recogniser_names,
    register_recogniser,
    with_calibration,
)
from vrteach.teach.session import demonstrate, load_case

CAL = Calibration((10.0,) * 10, (70.0,) * 10)
RATE = 100.0


def synthetic(
    closure: list[tuple[float, float]], moves: list[tuple[float, float]] | None = None
) -> GloveStream:
    """A 100 Hz stream: closure given as (until t, level), x position as (until t, x)."""
    n = int(max(t for t, _ in closure) * RATE)
    t = np.arange(n) / RATE
    c = np.zeros(n)
    start = 0.0
    for until, level in closure:
        c[(t >= start) & (t < until)] = level
        start = until
    x = np.zeros(n)
    start, x0 = 0.0, 0.0
    for until, x1 in moves or []:
        sel = (t >= start) & (t < until)
        x[sel] = x0 + (x1 - x0) * (t[sel] - start) / (until - start)
        x[t >= until] = x1
        start, x0 = until, x1
    pos = np.stack([x, np.full(n, 250.0), np.full(n, 100.0)], axis=1)
    rot = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    fingers = 10.0 + c[:, None] * 60.0 * np.ones((n, 10))
    return make_stream(t, pos, rot, fingers, GloveHeader(RATE, "synthetic", CAL))


def summary(events: list[Event]) -> list[tuple[str, str, float]]:
    return [(str(e.symbol), e.detail, round(e.t, 2)) for e in events]


def test_close_and_open_with_onset_times_and_poses() -> None:
    stream = synthetic([(1.0, 0.0), (2.0, 0.9), (3.0, 0.0)], [(0.5, 0.0), (0.9, 40.0)])
    events = ThresholdRecogniser().recognise(stream)
    # 100 mm/s from t = 0.5 to 0.9: over the 0.1 s speed window it passes 60 mm/s
    # at 0.56 and falls below 30 mm/s at 0.98.
    assert summary(events) == [
        ("moving", "start", 0.56),
        ("moving", "stop", 0.98),
        ("close", "", 1.0),
        ("open", "", 2.0),
    ]
    close = events[2]
    assert close.index == 100 and close.pos == pytest.approx((40.0, 250.0, 100.0))
    assert close.symbol.paper_name == "a1" and Sigma.OPEN.paper_name == "a2"
    assert Sigma.MOVING.paper_name == "a3"


def test_hysteresis_ignores_a_grip_that_relaxes_between_the_bands() -> None:
    # 0.45 is between open_at (0.35) and close_at (0.6): still closed.
    stream = synthetic([(1.0, 0.0), (2.0, 0.9), (2.5, 0.45), (3.0, 0.9), (4.0, 0.0)])
    assert summary(ThresholdRecogniser().recognise(stream)) == [
        ("close", "", 1.0),
        ("open", "", 3.0),
    ]


def test_minimum_dwell_rejects_short_blips() -> None:
    # 50 ms open blip < 80 ms dwell; a 100 ms one counts.
    stream = synthetic([(1.0, 0.0), (2.0, 0.9), (2.05, 0.0), (3.0, 0.9), (3.1, 0.0), (4.0, 0.9)])
    assert summary(ThresholdRecogniser().recognise(stream)) == [
        ("close", "", 1.0),
        ("open", "", 3.0),
        ("close", "", 3.1),
    ]


def test_calibration_decides_what_closed_means() -> None:
    stream = synthetic([(1.0, 0.0), (2.0, 0.5), (3.0, 0.0)])  # fingers at 40° mid-way
    assert ThresholdRecogniser().recognise(stream) == []
    tight = with_calibration(ThresholdRecogniser(), Calibration((10.0,) * 10, (50.0,) * 10))
    assert summary(tight.recognise(stream)) == [("close", "", 1.0), ("open", "", 2.0)]


def test_centroid_recogniser_classifies_by_nearest_calibrated_hand() -> None:
    # At 0.4 of the way the hand is nearer the open reference: the centroid
    # recogniser opens there, the threshold one (in its band) stays closed.
    stream = synthetic([(1.0, 0.0), (2.0, 0.7), (2.5, 0.4), (3.0, 0.0)])
    assert summary(CentroidRecogniser().recognise(stream)) == [
        ("close", "", 1.0),
        ("open", "", 2.0),
    ]
    assert summary(ThresholdRecogniser().recognise(stream)) == [
        ("close", "", 1.0),
        ("open", "", 2.5),
    ]


def test_registry_by_name() -> None:
    assert recogniser_names()[:2] == ["threshold", "centroid"]
    assert isinstance(get_recogniser("CENTROID"), CentroidRecogniser)
    with pytest.raises(TeachError, match="unknown recogniser 'fuzzy'") as info:
        get_recogniser("fuzzy")
    assert info.value.hint == "known recognisers: threshold, centroid"
    with pytest.raises(TeachError, match="already registered"):
        register_recogniser("threshold", ThresholdRecogniser)


def online_events(rec: Recogniser, stream: GloveStream) -> list[Event]:
    online = rec.online(stream.header)
    out: list[Event] = []
    for i in range(len(stream)):
        out.extend(online.push(float(stream.t[i]), stream.pos[i], stream.rot[i], stream.fingers[i]))
    return out + online.finish()


@pytest.mark.parametrize("name", ["threshold", "centroid"])
@pytest.mark.parametrize("case", ["peg-in-hole", "bridge"])
def test_streaming_gives_exactly_the_batch_events(name: str, case: str) -> None:
    stream = demonstrate(case, seed=5)
    rec = get_recogniser(name)
    batch = rec.recognise(stream)
    assert len(batch) > 10
    assert online_events(rec, stream) == batch


@settings(max_examples=25, deadline=None)
@given(
    levels=st.lists(
        st.tuples(st.floats(0.02, 0.4), st.sampled_from([0.0, 0.3, 0.45, 0.7, 0.95])),
        min_size=1,
        max_size=12,
    ),
    noise=st.floats(0.0, 4.0),
    seed=st.integers(0, 2**16),
)
def test_streaming_equals_batch_on_random_streams(
    levels: list[tuple[float, float]], noise: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    plan, t = [], 0.0
    for duration, level in levels:
        t += duration
        plan.append((t, level))
    plan.append((t + 0.3, 0.0))
    moves = [(min(0.3 + 0.2 * i, t), float(rng.uniform(-50, 50))) for i in range(3)]
    stream = synthetic(plan, sorted(set(moves)))
    stream.fingers += rng.normal(0, noise, stream.fingers.shape)
    stream.pos += rng.normal(0, noise, stream.pos.shape)
    for rec in (ThresholdRecogniser(), CentroidRecogniser()):
        assert online_events(rec, stream) == rec.recognise(stream)


@pytest.mark.parametrize("name", ["threshold", "centroid"])
@pytest.mark.parametrize("seed", [1, 2])
def test_streaming_matches_batch_on_a_hostile_stream(name: str, seed: int) -> None:
    # Dropped runs, jitter, re-grips: the poses after gaps come from the same samples.
    case = load_case("bridge")
    stream = simulate(case.script, case.layout, seed, OperatorParams.hard(dropouts=1.5))
    assert float(np.diff(stream.t).max()) > 0.2
    rec = get_recogniser(name)
    assert online_events(rec, stream) == rec.recognise(stream)


def test_a_grip_change_inside_a_gap_takes_its_pose_from_the_quieter_side() -> None:
    # The hand waits open at x = 0, a 0.4 s gap, then it is closed and moving away.
    rate = 60.0
    t = np.concatenate([np.arange(30) / rate, 0.9 + np.arange(30) / rate])
    x = np.concatenate([np.zeros(30), 20.0 + 200.0 * np.arange(30) / rate])
    pos = np.stack([x, np.full(60, 250.0), np.full(60, 100.0)], axis=1)
    fingers = np.concatenate([np.full((30, 10), 8.0), np.full((30, 10), 75.0)])
    stream = make_stream(t, pos, np.tile([1.0, 0, 0, 0], (60, 1)), fingers)
    close = next(e for e in ThresholdRecogniser().recognise(stream) if e.symbol is Sigma.CLOSE)
    assert close.index == 30
    assert close.pos == pytest.approx((0.0, 250.0, 100.0))  # where it waited, not 20 mm on
    assert online_events(ThresholdRecogniser(), stream) == ThresholdRecogniser().recognise(stream)


def _gap_stream(z_before: np.ndarray, z_after: np.ndarray, x_after: float = 0.0) -> GloveStream:
    """An open hand for 30 samples, a 0.4 s gap, then a closed hand for 30 samples."""
    rate = 60.0
    t = np.concatenate([np.arange(30) / rate, 0.9 + np.arange(30) / rate])
    z = np.concatenate([z_before, z_after])
    x = np.concatenate([np.zeros(30), np.full(30, x_after)])
    pos = np.stack([x, np.full(60, 250.0), z], axis=1)
    fingers = np.concatenate([np.full((30, 10), 8.0), np.full((30, 10), 75.0)])
    return make_stream(t, pos, np.tile([1.0, 0, 0, 0], (60, 1)), fingers)


def _close(stream: GloveStream) -> Event:
    events = ThresholdRecogniser().recognise(stream)
    assert online_events(ThresholdRecogniser(), stream) == events
    return next(e for e in events if e.symbol is Sigma.CLOSE)


@pytest.mark.parametrize(
    ("z_after", "expected"),
    # The hand waited open 40 mm above the part, reached down and closed in the gap: the
    # closed hand after it is lower by more than 10 mm and is the grasp; 9 mm lower, the
    # side before the gap (where the open hand came to rest) still is.
    [(5.0, 5.0), (36.0, 45.0)],
)
def test_a_grip_change_inside_a_gap_is_at_the_lower_side(z_after: float, expected: float) -> None:
    close = _close(_gap_stream(np.full(30, 45.0), np.full(30, z_after)))
    assert close.pos[2] == pytest.approx(expected)


def test_a_grip_change_inside_a_gap_moving_on_both_sides_is_next_to_the_gap() -> None:
    # Down at 300 mm/s into the gap and up at 300 mm/s out of it: neither side is at
    # rest; the samples next to the gap are nearest the bottom; the lower is the pose.
    down = 80.0 - 5.0 * np.arange(30)  # … 85 mm above the part at the gap's start
    up = 12.0 + 5.0 * np.arange(30)
    close = _close(_gap_stream(down + 150.0, up, x_after=1.0))
    assert close.pos == pytest.approx((1.0, 250.0, 12.0))


def test_a_hand_at_rest_reads_at_rest_through_tracker_noise() -> None:
    # σ 2 mm per axis: the two ends of a 0.1 s window often differ by 60 mm/s; the slope
    # over the window does not, so the side before the gap (at rest) keeps the pose.
    rng = np.random.default_rng(4)  # the window's ends: 87 mm/s apart; its slope: 38
    before = 45.0 + rng.normal(0.0, 2.0, 30)
    stream = _gap_stream(before, np.full(30, 44.0), x_after=6.0)
    noisy = stream.pos.copy()
    noisy[:30, :2] += rng.normal(0.0, 2.0, (30, 2))
    stream = make_stream(stream.t, noisy, stream.rot, stream.fingers)
    close = _close(stream)
    assert close.pos[0] == pytest.approx(float(noisy[24:30, 0].mean()))


@pytest.mark.parametrize("after", [2, 4])
def test_a_grip_change_a_few_samples_after_a_gap_averages_only_after_it(after: int) -> None:
    # The hand came down 40 mm in a 0.4 s gap and closed `after` samples later: the six
    # samples ending at the onset reach back over the gap to the hand still on its way
    # down; only those after the gap (0.03-0.07 s, at rest) are the grasp.
    rate = 60.0
    t = np.concatenate([np.arange(30) / rate, 0.9 + np.arange(30) / rate])
    z = np.concatenate([80.0 - np.arange(30), np.full(30, 10.0)])
    x = np.concatenate([np.zeros(30), 3.0 + 0.1 * np.arange(30)])
    pos = np.stack([x, np.full(60, 250.0), z], axis=1)
    fingers = np.full((60, 10), 8.0)
    fingers[30 + after :] = 75.0
    close = _close(make_stream(t, pos, np.tile([1.0, 0, 0, 0], (60, 1)), fingers))
    assert close.index == 30 + after
    assert close.pos == pytest.approx((3.0 + 0.05 * after, 250.0, 10.0))


@pytest.mark.parametrize(
    ("open_samples", "events"), [(4, ["close", "open", "close"]), (2, ["close"])]
)
def test_a_re_grip_cut_short_by_a_gap_counts_half_the_gap(
    open_samples: int, events: list[str]
) -> None:
    # Closed, then open for a few samples (0.05 s at 60 Hz, under the 80 ms dwell) until a
    # 0.3 s gap, then closed again: four samples and half the gap make a re-grip; two
    # samples are a blip, whatever the gap.
    rate = 60.0
    n1, n2 = 30 + open_samples, 30
    t = np.concatenate([np.arange(n1) / rate, n1 / rate + 0.3 + np.arange(n2) / rate])
    fingers = np.full((n1 + n2, 10), 75.0)
    fingers[30:n1] = 8.0
    pos = np.tile([0.0, 250.0, 50.0], (n1 + n2, 1))
    stream = make_stream(t, pos, np.tile([1.0, 0, 0, 0], (n1 + n2, 1)), fingers)
    got = ThresholdRecogniser().recognise(stream)
    assert [str(e.symbol) for e in got if e.symbol is not Sigma.MOVING] == events
    assert online_events(ThresholdRecogniser(), stream) == got
