"""The expansion as CLIPS rules, run through clipspy (the ``bench`` extra).

Tasks are ``task`` facts keyed by a multifield (``(key 7 2)``). A rule per
verb retracts the task it replaces and asserts its children; a subtask joins
its part and the part kind's ``method`` fact and asserts one ``prim`` fact
whose text CLIPS formats with ``%.1f`` (C ``printf``, the same rounding as
Python's). The firing count is what ``(run)`` returns. Reading back sorts
the ``prim`` facts by key, which is the pre-order of SEMANTICS.md §5.

The ``prim`` facts are read back through CLIPS's own bulk export,
``(save-facts FILE local prim)``, and parsed: clipspy's fact objects cost
about 14 µs per fact (a wrapper and two slot reads), twice the whole
``(run)``, which would make CLIPS look slower than it is.
"""

from __future__ import annotations

import re
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import clips

from benchmarks.expansion.reference import METHODS
from benchmarks.expansion.workload import Part

CONSTRUCTS = """
(deftemplate part (slot kind) (slot color) (slot x) (slot y) (slot z) (slot height) (slot width))
(deftemplate method
  (slot kind) (slot grasp_f) (slot dx_f) (slot top_f) (slot clear) (slot pitch) (slot roll))
(deftemplate task
  (multislot key) (slot verb) (slot kind) (slot color) (slot kind2) (slot color2))
(deftemplate prim (multislot key) (slot text))

(deffunction add-command (?i ?verb ?k ?c ?k2 ?c2)
  (assert (task (key ?i) (verb ?verb) (kind ?k) (color ?c) (kind2 ?k2) (color2 ?c2)))
  TRUE)

(defrule pick_up
  ?t <- (task (key $?k) (verb pick_up) (kind ?pk) (color ?pc))
  =>
  (retract ?t)
  (assert (task (key ?k 0) (verb approach) (kind ?pk) (color ?pc)))
  (assert (task (key ?k 1) (verb descend) (kind ?pk) (color ?pc)))
  (assert (prim (key ?k 2) (text "GC")))
  (assert (task (key ?k 3) (verb retreat) (kind ?pk) (color ?pc))))

(defrule put
  ?t <- (task (key $?k) (verb put) (kind ?pk) (color ?pc) (kind2 ?qk) (color2 ?qc))
  =>
  (retract ?t)
  (assert (task (key ?k 0) (verb approach_place) (kind ?qk) (color ?qc)))
  (assert (task (key ?k 1) (verb descend_place) (kind ?pk) (color ?pc) (kind2 ?qk) (color2 ?qc)))
  (assert (prim (key ?k 2) (text "GO")))
  (assert (task (key ?k 3) (verb retreat) (kind ?qk) (color ?qc))))

(defrule insert
  ?t <- (task (key $?k) (verb insert) (kind ?pk) (color ?pc) (kind2 ?qk) (color2 ?qc))
  =>
  (retract ?t)
  (assert (task (key ?k 0) (verb approach_place) (kind ?qk) (color ?qc)))
  (assert (task (key ?k 1) (verb align) (kind ?pk) (color ?pc) (kind2 ?qk) (color2 ?qc)))
  (assert (task (key ?k 2) (verb descend_place) (kind ?pk) (color ?pc) (kind2 ?qk) (color2 ?qc)))
  (assert (prim (key ?k 3) (text "GO")))
  (assert (task (key ?k 4) (verb retreat) (kind ?qk) (color ?qc))))

(defrule approach
  ?t <- (task (key $?k) (verb approach) (kind ?pk) (color ?pc))
  (part (kind ?pk) (color ?pc) (x ?x) (y ?y) (z ?z) (height ?h) (width ?w))
  (method (kind ?pk) (grasp_f ?gf) (dx_f ?dx) (pitch ?p) (roll ?r))
  =>
  (retract ?t)
  (assert (prim (key ?k) (text (format nil "MP %.1f,%.1f,%.1f,%.1f,%.1f"
    (+ ?x (* ?dx ?w)) ?y (+ (+ ?z (* ?gf ?h)) 50.0) ?p ?r)))))

(defrule descend
  ?t <- (task (key $?k) (verb descend) (kind ?pk) (color ?pc))
  (part (kind ?pk) (color ?pc) (x ?x) (y ?y) (z ?z) (height ?h) (width ?w))
  (method (kind ?pk) (grasp_f ?gf) (dx_f ?dx) (pitch ?p) (roll ?r))
  =>
  (retract ?t)
  (assert (prim (key ?k) (text (format nil "MS %.1f,%.1f,%.1f,%.1f,%.1f"
    (+ ?x (* ?dx ?w)) ?y (+ ?z (* ?gf ?h)) ?p ?r)))))

(defrule retreat
  ?t <- (task (key $?k) (verb retreat) (kind ?pk) (color ?pc))
  (part (kind ?pk) (color ?pc) (x ?x) (y ?y) (z ?z) (height ?h) (width ?w))
  (method (kind ?pk) (grasp_f ?gf) (dx_f ?dx) (pitch ?p) (roll ?r))
  =>
  (retract ?t)
  (assert (prim (key ?k) (text (format nil "MS %.1f,%.1f,%.1f,%.1f,%.1f"
    (+ ?x (* ?dx ?w)) ?y (+ (+ ?z (* ?gf ?h)) 50.0) ?p ?r)))))

(defrule approach_place
  ?t <- (task (key $?k) (verb approach_place) (kind ?qk) (color ?qc))
  (part (kind ?qk) (color ?qc) (x ?x) (y ?y) (z ?z) (height ?h))
  (method (kind ?qk) (top_f ?tf) (pitch ?p) (roll ?r))
  =>
  (retract ?t)
  (assert (prim (key ?k) (text (format nil "MP %.1f,%.1f,%.1f,%.1f,%.1f"
    ?x ?y (+ (+ ?z (* ?tf ?h)) 80.0) ?p ?r)))))

(defrule descend_place
  ?t <- (task (key $?k) (verb descend_place) (kind ?pk) (color ?pc) (kind2 ?qk) (color2 ?qc))
  (part (kind ?pk) (color ?pc) (height ?ph))
  (method (kind ?pk) (grasp_f ?gf) (clear ?cl) (pitch ?p) (roll ?r))
  (part (kind ?qk) (color ?qc) (x ?x) (y ?y) (z ?z) (height ?qh))
  (method (kind ?qk) (top_f ?tf))
  =>
  (retract ?t)
  (assert (prim (key ?k) (text (format nil "MS %.1f,%.1f,%.1f,%.1f,%.1f"
    ?x ?y (+ (+ ?z (* ?tf ?qh)) (+ (* ?gf ?ph) ?cl)) ?p ?r)))))

(defrule align
  ?t <- (task (key $?k) (verb align))
  =>
  (retract ?t)
  (assert (prim (key ?k) (text "MT 0.0,0.0,-10.0"))))
"""
"""The benchmark's CLIPS constructs: templates and one defrule per task verb."""


class ClipsExpansion:
    """A CLIPS environment with the rules built and the world asserted."""

    def __init__(self, parts: Sequence[Part], constructs: str = CONSTRUCTS) -> None:
        env = clips.Environment()
        for construct in _constructs(constructs):
            env.build(construct)
        part = env.find_template("part")
        self.part_facts: dict[tuple[str, str], int] = {}
        """Each part's fact index by (kind, colour)."""
        for p in parts:
            self.part_facts[p.kind, p.color] = part.assert_fact(
                kind=clips.Symbol(p.kind),
                color=clips.Symbol(p.color),
                x=p.x,
                y=p.y,
                z=p.z,
                height=p.height,
                width=p.width,
            ).index
        method = env.find_template("method")
        for kind, m in METHODS.items():
            method.assert_fact(
                kind=clips.Symbol(kind),
                grasp_f=m.grasp_f,
                dx_f=m.dx_f,
                top_f=m.top_f,
                clear=m.clear,
                pitch=m.pitch,
                roll=m.roll,
            )
        self.env = env
        self.phases: dict[str, float] = {}
        """Seconds of the last ``expand``'s ``(run)`` alone, without reading back."""

    def load(self, commands: Sequence[str]) -> None:
        """Assert one ``task`` fact per command text, keyed by its index."""
        # Through a deffunction, not Template.assert_fact: clipspy retains every fact it
        # wraps, and CLIPS then retracts such facts in time linear in the garbage so far,
        # which makes the run quadratic in the command count.
        call = self.env.call
        sym = clips.Symbol
        nil = sym("nil")
        for i, text in enumerate(commands):
            w = text.strip("()").split()
            if w[0] == "pick_up":
                call("add-command", i, sym(w[0]), sym(w[1]), sym(w[2]), nil, nil)
            else:
                call("add-command", i, sym(w[0]), sym(w[1]), sym(w[2]), sym(w[4]), sym(w[5]))

    def expand(self) -> tuple[list[str], int]:
        """Run to quiescence; the primitive lines in key order and the firing count."""
        started = time.perf_counter()
        fired: int = self.env.run()
        self.phases["run"] = time.perf_counter() - started
        return self._read_back(), fired

    def _read_back(self) -> list[str]:
        """The ``prim`` facts' texts in key order."""
        with tempfile.TemporaryDirectory(prefix="vrteach-clips-") as folder:
            path = Path(folder) / "prims.clp"
            quoted = str(path).replace("\\", "\\\\").replace('"', '\\"')
            self.env.eval(f'(save-facts "{quoted}" local prim)')
            text = path.read_text(encoding="utf-8")
        prims = [(tuple(map(int, key.split())), line) for key, line in _PRIM.findall(text)]
        if len(prims) != text.count("(prim "):
            raise RuntimeError("could not parse CLIPS's saved prim facts")
        prims.sort()
        return [line for _, line in prims]


CHANGING_CONSTRUCTS = (
    CONSTRUCTS.replace("(slot height) (slot width))", "(slot height) (slot width) (slot version))")
    + """
(deffunction touch (?part ?version)
  (modify ?part (version ?version))
  TRUE)
"""
)
"""The constructs with a ``version`` slot on ``part`` that an effect's ``modify`` changes."""


class ClipsChangingWorld(ClipsExpansion):
    """The same rules, with the command's part facts modified before each command.

    An assembly effect moves the parts its command names, after the command;
    here each part command ``i - 1`` named gets ``(modify ?part (version i))``
    before command ``i`` is asserted and run, so CLIPS re-matches those facts
    against every rule's patterns as it would after a real move (the rules do
    not test ``version``, so the output stays the benchmark's). Commands are
    asserted and run one at a time, as the world must change between them:
    ``load`` only parses.
    """

    def __init__(self, parts: Sequence[Part]) -> None:
        super().__init__(parts, CHANGING_CONSTRUCTS)
        self.steps: list[tuple[Any, ...]] = []

    def load(self, commands: Sequence[str]) -> None:
        """Parse the command texts; the facts are asserted by ``expand``, one at a time."""
        sym = clips.Symbol
        nil = sym("nil")
        facts = self.part_facts
        steps: list[tuple[Any, ...]] = []
        for i, text in enumerate(commands):
            w = text.strip("()").split()
            if w[0] == "pick_up":
                touched: tuple[int, ...] = (facts[w[1], w[2]],)
                args = (i, sym(w[0]), sym(w[1]), sym(w[2]), nil, nil)
            else:
                touched = (facts[w[1], w[2]], facts[w[4], w[5]])
                args = (i, sym(w[0]), sym(w[1]), sym(w[2]), sym(w[4]), sym(w[5]))
            steps.append((touched, args))
        # What is modified before a command: the parts the one before it named.
        self.steps = [(steps[i - 1][0] if i else (), args) for i, (_, args) in enumerate(steps)]

    def expand(self) -> tuple[list[str], int]:
        """Per command: modify its parts, assert it, run; then read the primitives back."""
        call = self.env.call
        run = self.env.run
        fired = 0
        for touched, args in self.steps:
            for fact in touched:
                call("touch", fact, args[0])
            call("add-command", *args)
            fired += run()
        return self._read_back(), fired


_PRIM = re.compile(r'\(prim \(key ([\d ]+)\) \(text "([^"]*)"\)\)')
"""One saved ``prim`` fact: its key and its text (primitive texts hold no quotes)."""


def _constructs(text: str) -> list[str]:
    """Split ``text`` into its top-level parenthesised constructs (no strings hold parens)."""
    out: list[str] = []
    depth = 0
    start = 0
    for i, ch in enumerate(text):
        if ch == "(":
            if depth == 0:
                start = i
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth == 0:
                out.append(text[start : i + 1])
    return out


def expand(parts: Sequence[Part], commands: Sequence[str]) -> tuple[list[str], int]:
    """The primitive lines and the firing count of ``commands`` over ``parts``."""
    cx = ClipsExpansion(parts)
    cx.load(commands)
    return cx.expand()
