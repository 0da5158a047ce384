"""Pausing the collector: off inside, one pass when the phase ends, as the caller had it."""

from __future__ import annotations

import gc
from collections.abc import Iterator

import pytest

from vrteach.lang.collector import paused
from vrteach.lang.reader import read


@pytest.fixture(autouse=True)
def _collector_on() -> Iterator[None]:
    was = gc.isenabled()
    gc.enable()
    yield
    if not was:
        gc.disable()


def _young() -> int:
    return gc.get_count()[0]


def test_the_phase_pays_for_its_objects() -> None:
    gc.collect()
    with paused():
        assert not gc.isenabled()
        kept = [[i] for i in range(5000)]  # containers the collector tracks
        assert _young() >= 5000
    assert gc.isenabled()
    assert _young() < 100  # the pass was made here, not at the next allocation
    assert len(kept) == 5000


def test_nested_and_disabled_collectors_are_left_as_they_were() -> None:
    gc.collect()
    with paused():
        with paused():
            kept = [[i] for i in range(2000)]
        assert not gc.isenabled() and _young() >= 2000  # the inner one made no pass
    assert gc.isenabled() and _young() < 100
    gc.disable()
    with paused():
        more = [[i] for i in range(2000)]
    assert not gc.isenabled() and _young() >= 2000  # the caller's choice stands: no pass
    assert len(kept) == len(more) == 2000


def test_an_error_inside_turns_the_collector_back_on() -> None:
    with pytest.raises(ValueError, match="inside"), paused():
        raise ValueError("inside")
    assert gc.isenabled()


def test_reading_a_large_text_leaves_no_debt() -> None:
    gc.collect()
    forms = read(" ".join(f"(pick_up peg c{i})" for i in range(3000)), "<big>")
    assert len(forms) == 3000
    assert _young() < 100  # 3000 lists and their symbols were walked by read, once
