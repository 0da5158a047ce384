"""Pausing the cyclic garbage collector while a phase builds many objects that form no cycles.

Reading a large file or expanding many commands makes tens of thousands of
container objects that stay alive; the collector, left on, would walk the
young ones again and again as they age. Paused, it owes them one pass, which
:func:`paused` makes when the phase ends — so the phase pays for what it
made, not whatever code allocates next (a surprise pause for the caller, and
a benchmark's next phase charged with this one's objects).
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["paused"]


@contextmanager
def paused() -> Iterator[None]:
    """Keep the collector off inside; then, if it was on, one pass over the young objects.

    Nested uses (and a collector the caller turned off) leave the collector as
    they found it and make no pass.
    """
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.enable()
        gc.collect(0)
