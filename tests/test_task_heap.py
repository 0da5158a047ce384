"""Settling the heap: a frame's freed temporaries are reused, not faulted in again."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from vrteach.task import heap

# In a fresh process (the test run's own heap is already settled by whatever ran
# before): 8 MB of image-sized temporaries made, written and freed, like a frame's;
# the page faults of the second round are printed.
_FRAME = """
import resource, sys
import numpy as np
from vrteach.task import heap
if sys.argv[1] == "settle":
    heap.settle(640 * 480)
def frame():
    tmp = [np.ones(640 * 480 * 3, np.uint8) for _ in range(9)]
    del tmp
frame()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
frame()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""

glibc = pytest.mark.skipif(
    platform.system() != "Linux" or platform.libc_ver()[0] != "glibc",
    reason="the thresholds are glibc's",
)


def _faults(mode: str) -> int:
    # glibc's defaults, whatever the test run's environment tunes.
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MALLOC_", "GLIBC_TUNABLES"))}
    out = subprocess.run(
        [sys.executable, "-c", _FRAME, mode], capture_output=True, text=True, check=True, env=env
    )
    return int(out.stdout)


@glibc
def test_a_settled_heap_reuses_a_frames_pages() -> None:
    # 9 × 900 kB written: about 2 000 pages when each one is fresh.
    assert _faults("plain") > 1500
    assert _faults("settle") < 100


def test_settle_sizes_its_block_by_the_image_within_bounds() -> None:
    heap._settled = 0
    heap.settle(10)
    assert heap._settled == heap.LOW
    heap.settle(640 * 480)
    assert heap._settled == heap.BYTES_PER_PIXEL * 640 * 480
    heap.settle(100)  # a smaller frame later: nothing more to do
    assert heap._settled == heap.BYTES_PER_PIXEL * 640 * 480
    heap.settle(4000 * 3000)
    assert heap._settled == heap.HIGH
