"""The benchmark's semantics in other ordinary rule styles (one ``.vrl`` file each).

Each file is a complete ruleset — part classes, primitives, rules — that gives
the reference's primitives byte for byte on any workload (the tests check it):

* ``where``: the classes hold the method table as slots only; every derived
  quantity is ``setq`` arithmetic in the rules' ``where`` clauses, from slot
  reads and ``nth`` of ``[?P position]`` (the paper's Figure 6 style).
* ``segments``: the task-level rules match their parts as segment variables
  (``(put $?P on $?Q)``) and pass the words on; the subtasks look them up.
* ``deep``: a five-level class hierarchy, slots and methods spread over it,
  one method answered through ``super``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from pathlib import Path

from benchmarks.expansion.vrteach_expand import VrteachExpansion
from benchmarks.expansion.workload import Part
from vrteach.rules import Ruleset, load_ruleset

STYLES: tuple[str, ...] = ("where", "segments", "deep")
"""The style names, in the order the benchmark reports them."""

FOLDER = Path(__file__).parent


def style_path(style: str) -> Path:
    """The ruleset file of ``style``."""
    if style not in STYLES:
        raise ValueError(f"unknown ruleset style {style!r}: one of {', '.join(STYLES)}")
    return FOLDER / f"{style}.vrl"


def style_ruleset(style: str) -> Ruleset:
    """The compiled ruleset of ``style``."""
    return load_ruleset(style_path(style))


def factory(style: str) -> Callable[[Sequence[Part]], VrteachExpansion]:
    """A runner factory (workload parts → runner) for ``style``, static world."""
    rules = style_ruleset(style)
    return functools.partial(VrteachExpansion, rules=rules)
