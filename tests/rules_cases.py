"""Shared worlds and helpers for the rule-engine tests (the paper's three experiments)."""

from __future__ import annotations

from functools import cache

from vrteach.rules import Engine, Expansion, Ruleset, default_ruleset
from vrteach.world.layout import Layout, read_layouts
from vrteach.world.state import World

CELL = """
(deflayout cell
  (part peg green (position 100 250 0) (size 20 20 60))
  (part hole red (position -100 300 0) (size 60 60 30) (bore 22))
  (part pole green (position 0 300 0) (size 20 20 120))
  (part pole red (position 120 330 0) (size 20 20 120))
  (part ring blue (position -120 220 0) (size 50 50 10) (inner 24))
  (part ring red (position 120 220 0) (size 50 50 10) (inner 24))
  (part block red (position -30 350 0) (size 40 40 40))
  (part block green (position 30 350 0) (size 40 40 40))
  (part block yellow (position 0 220 0) (size 160 40 30)))
"""

FIGURE6 = """
(defrule move_to_pole
  ( pattern (move_to pole ?A))
  ( into (MP ?X))
  ( where (setq ?X [?A position-get])))

(defrule put_ring_to_pole
  ( pattern (put ring ?A to pole ?B))
  ( into (move_along_down ?B)
   (GO)
   (move_along_up ?B)))
"""


@cache
def rules() -> Ruleset:
    """The shipped ruleset (compiled once per test session)."""
    return default_ruleset()


def layout(text: str = CELL) -> Layout:
    """The first layout of ``text``."""
    return read_layouts(text)[0]


def world(text: str = CELL, ruleset: Ruleset | None = None) -> World:
    """A fresh world of the layout in ``text``."""
    return World.from_layout(layout(text), ruleset or rules())


def expand(commands: str, text: str = CELL, ruleset: Ruleset | None = None) -> Expansion:
    """Expand the commands (one text) over a fresh world."""
    from vrteach.lang.reader import read

    rs = ruleset or rules()
    return Engine(rs).expand(read(commands, "<test>"), world(text, rs))


def lines(commands: str, text: str = CELL, ruleset: Ruleset | None = None) -> list[str]:
    """The program lines (with modes) of an expansion."""
    return [p.to_line() for p in expand(commands, text, ruleset).program]
