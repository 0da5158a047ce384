"""A generator of large, valid rulesets: the shipped rule files scaled up.

    python -m benchmarks.ruleset_gen SIZE [--seed N] [--out FILE]

The text is deterministic (``random.Random(seed)``) and is meant to be
loaded after the shipped base files (``parts.vrl``, ``movemaster.vrl``), as
``vrteach check --base`` and ``vrteach expand --rules`` do. It is made of
*families*, each like a slice of ``parts.vrl`` and ``assembly.vrl``:

* a part class (deriving from ``part`` or from an earlier family's class, so
  the hierarchy has depth), with slots and methods that send to ``self``;
* the shared verbs specialised for that class (``pick_up``, ``put … on``,
  ``put … into``), so that, as in a real large ruleset, a few heads have one
  rule per class and are the hot spot of the checker's pairwise tests;
* the family's own verbs (``seat_N``, ``align_N``, ``stack_N``), with
  ``where`` guards and assignments, ``mode`` clauses, effects, and calls of
  earlier families' verbs and of primitives with valid constants;
* comments and doc strings.

Every family checks clean: a file of any size has no ``vrteach check``
finding (a test holds this for small sizes), so the checker does all its
work and reports nothing.
"""

from __future__ import annotations

import argparse
import random
import sys
from collections.abc import Sequence

SEED = 19

MESSAGES = ("position", "top", "height", "grasp-point", "approach-pose", "grasp-pose")
COLOURS = ("red", "green", "blue", "yellow", "black", "white")


def _num(rng: random.Random, low: float = -50.0, high: float = 50.0) -> str:
    if rng.random() < 0.5:
        return str(rng.randint(int(low), int(high)))
    return f"{rng.uniform(low, high):.1f}"


def family(rng: random.Random, n: int) -> str:
    """The text of family ``n``: one class, its shared-verb rules and its own verbs."""
    cls = f"widget{n}"
    parent = "part" if n < 3 or rng.random() < 0.4 else f"widget{rng.randrange(n)}"
    colour = rng.choice(COLOURS)
    lip = f"lip{n}"
    out: list[str] = [
        f";; --- family {n}: the {colour} {cls}, a kind of {parent} " + "-" * 20 + "\n",
        f"(defclass {cls} ({parent})\n",
        f'  "A generated part class ({colour}), grasped {rng.randint(20, 80)}% up."\n',
        f"  (slots (grasp-fraction {rng.uniform(0.2, 0.9):.2f})\n",
        f"         ({lip} {_num(rng, 1, 9)})          ; mm the lip stands over the top\n",
        f"         (approach-height {_num(rng, 30, 80)}))\n",
        f"  (method lip-point{n} ()\n",
        '    "The top of the part raised by its lip."\n',
        f"    (v+ [self position] (vec 0 0 (+ [self height] [self {lip}]))))\n",
        f"  (method lip-pose{n} ()\n",
        f"    (vec [self lip-point{n}] [self orientation]))\n",
        f"  (method offset-pose{n} (dx dy)\n",
        '    "The lip pose moved by (dx, dy) in the table plane."\n',
        f"    (let ((?p [self lip-point{n}]))\n",
        "      (vec (+ (nth ?p 0) dx) (+ (nth ?p 1) dy) (nth ?p 2) [self orientation]))))\n\n",
    ]
    speed = rng.randint(2, 9)
    out += [
        f"(defrule pick_up_{cls}\n",
        f'  "Take a {cls}: over its lip, open, down to the grasp pose, close, back up."\n',
        f"  (pattern (pick_up {cls} ?A))\n",
        f"  (into (SP {speed}) (MP [?A lip-pose{n}]) (GO) (MS [?A grasp-pose]) (GC)\n",
        f"        (MS [?A lip-pose{n}]))\n",
        "  (effect (hold ?A)))\n\n",
        f"(defrule put_{cls}_on_part\n",
        f'  "Put a held {cls} on another part, slowly."\n',
        f"  (pattern (put {cls} ?A on part ?B))\n",
        "  (where (setq ?R [?B rest-position ?A]\n",
        "               ?P [?A place-pose ?R]))\n",
        f"  (into (SP {rng.randint(1, 5)}) (MP ?P) (MS ?P) (GO) (DW 0 0 {_num(rng, 10, 40)}))\n",
        f"  (mode (fz {_num(rng, -30, -10)} {_num(rng, 2, 9)}))\n",
        "  (effect (rest ?A on ?B at ?R)))\n\n",
    ]
    if rng.random() < 0.5:
        out += [
            f"(defrule put_part_into_{cls}\n",
            f"  (pattern (put part ?A into {cls} ?B))\n",
            "  (where (setq ?R [?B insert-position ?A]))\n",
            "  (into (MP [?A place-pose ?R]) (MS [?A place-pose ?R]) (GO))\n",
            f"  (mode (fx -10 10) (fy -10 10) (fz {_num(rng, -30, -10)} 5))\n",
            "  (effect (insert ?A into ?B at ?R)))\n\n",
        ]
    # The family's own verbs: a guarded specific rule and a general fallback.
    seat = f"seat{n}"
    message = rng.choice(MESSAGES)
    out += [
        f"; seat{n}: lower a {cls} onto a part; a high part first gets a slow approach\n",
        f"(defrule {seat}_high\n",
        f"  (pattern ({seat} {cls} ?A on part ?B))\n",
        f"  (where (> (nth [?B {message}] 2) {_num(rng, 20, 200)})\n",
        "         (setq ?R [?B rest-position ?A]))\n",
        f"  (into (SP {rng.randint(1, 4)}) (put ?A on ?B))\n",
        "  (effect (rest ?A on ?B at ?R)))\n\n",
        f"(defrule {seat}\n",
        f'  "Seat a {cls} on a part at the normal speed."\n',
        f"  (pattern ({seat} {cls} ?A on part ?B))\n",
        "  (into (pick_up ?A) (put ?A on ?B)))\n\n",
        f"(defrule align{n}\n",
        f"  (pattern (align{n} {cls} ?A by ?X ?Y))\n",
        "  (where (setq ?P [?A offset-pose" + f"{n} ?X ?Y])\n",
        f"         (< (norm (vec ?X ?Y)) {_num(rng, 50, 150)}))\n",
        "  (into (MP ?P) (MS [?A grasp-pose])))\n\n",
    ]
    # Segment rules that hand the rest of a list of parts to an earlier
    # family's stack verb: the heads form a chain, not a cycle.
    stack = f"stack{n}"
    rest = f"(stack{rng.randrange(n)} $?rest onto ?B)" if n else "(GO)"
    out += [
        f"(defrule {stack}_done\n",
        f"  (pattern ({stack} onto part ?B))\n",
        "  (into (GO)))\n\n",
        f"(defrule {stack}\n",
        f"  (pattern ({stack} {cls} ?A $?rest onto part ?B))\n",
        f"  (into ({seat} ?A on ?B) {rest}))\n\n",
    ]
    if n >= 1:
        other = rng.randrange(n)
        out += [
            f"(defrule combine{n}\n",
            f'  "Seat a {cls}, then align a widget{other} on it."\n',
            f"  (pattern (combine{n} {cls} ?A widget{other} ?C on part ?B))\n",
            f"  (where (setq ?D {_num(rng)}))\n",
            f"  (into ({seat} ?A on ?B) (align{other} ?C by ?D {_num(rng)})\n",
            f"        (TI {rng.randint(1, 20)})))\n\n",
        ]
    return "".join(out)


def ruleset_text(size: int, seed: int = SEED) -> str:
    """A deterministic ruleset of at least ``size`` characters (and whole families)."""
    rng = random.Random(seed)
    chunks = [
        f"; generated by benchmarks/ruleset_gen.py (seed {seed}, at least {size} characters)\n"
        "; load after the shipped parts.vrl and movemaster.vrl (vrteach check --base)\n\n"
    ]
    total = len(chunks[0])
    n = 0
    while total < size:
        text = family(rng, n)
        chunks.append(text)
        total += len(text)
        n += 1
    return "".join(chunks)


def main(argv: Sequence[str] | None = None) -> int:
    """Write a generated ruleset of SIZE characters (``1e6``, ``10_000_000``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("size", type=float, help="characters, at least")
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--out", default="-", help="file to write (default stdout)")
    args = parser.parse_args(argv)
    text = ruleset_text(int(args.size), args.seed)
    if args.out == "-":
        sys.stdout.write(text)
    else:
        with open(args.out, "w", encoding="utf-8") as out:
            out.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
