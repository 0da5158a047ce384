"""Keeping a frame's temporaries in reused memory: the C heap's thresholds, settled once.

Locating a 640×480 frame makes and frees about 8 MB of image-sized temporaries
(masks, HSV planes, the brightness field). With glibc's defaults the heap
gives the freed top back to the system after every frame (its trim threshold
starts at 256 kB) and takes it again in the next one: some 2 000 page faults
a frame, 6–8 ms of a 12 ms frame on a loaded machine. Whether that happens
depended on what the process had done before (a large enough block freed
earlier raises the thresholds), which is why the same frame's time swung by
half between runs.

glibc raises its mmap threshold to the size of a freed ``mmap``-ed block (at
most 32 MB) and its trim threshold to twice that (``mallopt(3)``, "dynamic
mmap threshold"). :func:`settle` frees one untouched block of a frame's
scale once, so that later frames reuse the heap's pages instead. The block
is never written, so it costs no memory itself; the heap then keeps up to
twice its size of freed memory for reuse. Other allocators ignore it.
"""

from __future__ import annotations

import numpy as np

BYTES_PER_PIXEL = 32
"""Block size per image pixel: above a frame's peak of temporaries (about 27 bytes)."""

LOW, HIGH = 4 << 20, 32 << 20
"""The block's bounds: glibc does not raise its threshold past 32 MB."""

_settled = 0


def settle(pixels: int) -> None:
    """Settle the heap for frames of ``pixels`` pixels (once per size; a no-op after)."""
    global _settled
    size = min(max(BYTES_PER_PIXEL * pixels, LOW), HIGH)
    if size <= _settled:
        return
    # Allocated (mmap-ed, as it is above the threshold) and freed untouched.
    block = np.empty(size, np.uint8)
    del block
    _settled = size
