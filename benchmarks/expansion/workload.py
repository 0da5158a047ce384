"""The benchmark's deterministic workload: a world of parts and task-level commands.

The generator is the anchor benchmark's ``workload.py`` logic, kept byte for
byte: the same seed, command count and part count give the same JSON text
(:func:`to_json`), drawing only from ``random.Random(seed)``.

    python -m benchmarks.expansion.workload --seed 1 --commands 1000 --parts 200

Parts have a ``kind`` (one of :data:`KINDS`), a colour symbol ``cN`` unique
within the kind, and ``x y z height width`` in millimetres at 0.1 resolution.
Commands are texts: ``(pick_up peg c17)``, ``(put ring c3 on block c40)``,
``(insert peg c17 into hole c8)``.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

KINDS: tuple[str, ...] = ("peg", "hole", "pole", "ring", "block")
"""The part kinds, in the generator's order."""

# The command mix: P(pick_up) = 0.40, P(put) = 0.35, P(insert) = 0.25.
P_PICK_UP = 0.40
P_PUT = 0.35

DEFAULT_SEED = 1
DEFAULT_PARTS = 200


@dataclass(frozen=True, slots=True)
class Part:
    """One part of the workload's world (mm; ``x y`` the centre, ``z`` the bottom)."""

    id: str
    kind: str
    color: str
    x: float
    y: float
    z: float
    height: float
    width: float


@dataclass(frozen=True, slots=True)
class Workload:
    """A generated workload: its arguments, the world's parts and the command texts."""

    seed: int
    parts: tuple[Part, ...]
    commands: tuple[str, ...]

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Workload:
        """The workload of a :func:`generate` document."""
        parts = tuple(Part(**p) for p in data["world"])
        return cls(int(data["seed"]), parts, tuple(data["commands"]))


def make_world(rng: random.Random, k: int) -> list[dict[str, Any]]:
    """``k`` parts, every kind about equally often, in shuffled order."""
    if k < len(KINDS):
        raise ValueError(f"--parts must be >= {len(KINDS)} (one part of every kind)")
    kinds = [KINDS[i % len(KINDS)] for i in range(k)]
    rng.shuffle(kinds)
    colors = {}
    for kind in KINDS:
        n = kinds.count(kind)
        colors[kind] = [f"c{c}" for c in rng.sample(range(max(100, 4 * n)), n)]
    taken = dict.fromkeys(KINDS, 0)
    world = []
    for i, kind in enumerate(kinds):
        color = colors[kind][taken[kind]]
        taken[kind] += 1
        world.append(
            {
                "id": f"p{i:04d}",
                "kind": kind,
                "color": color,
                # Integers in tenths / 10: the double nearest the one-decimal value.
                "x": rng.randint(-5000, 5000) / 10,
                "y": rng.randint(-5000, 5000) / 10,
                "z": rng.randint(0, 3000) / 10,
                "height": rng.randint(100, 1500) / 10,
                "width": rng.randint(50, 1000) / 10,
            }
        )
    return world


def make_commands(rng: random.Random, world: Sequence[dict[str, Any]], m: int) -> list[str]:
    """``m`` command texts over ``world`` in the fixed pick_up/put/insert mix."""
    pegs = [p for p in world if p["kind"] == "peg"]
    holes = [p for p in world if p["kind"] == "hole"]
    cmds = []
    for _ in range(m):
        r = rng.random()
        if r < P_PICK_UP:
            p = rng.choice(world)
            cmds.append(f"(pick_up {p['kind']} {p['color']})")
        elif r < P_PICK_UP + P_PUT:
            p, q = rng.sample(world, 2)  # two distinct parts
            cmds.append(f"(put {p['kind']} {p['color']} on {q['kind']} {q['color']})")
        else:
            p = rng.choice(pegs)
            q = rng.choice(holes)
            cmds.append(f"(insert peg {p['color']} into hole {q['color']})")
    return cmds


def generate(seed: int, m: int, k: int) -> dict[str, Any]:
    """The workload document for ``seed``, ``m`` commands and ``k`` parts."""
    rng = random.Random(seed)
    world = make_world(rng, k)
    cmds = make_commands(rng, world, m)
    return {"seed": seed, "parts_count": k, "commands_count": m, "world": world, "commands": cmds}


def to_json(document: dict[str, Any]) -> str:
    """The document's canonical text (compact JSON and a newline)."""
    return json.dumps(document, separators=(",", ":")) + "\n"


def workload(m: int, k: int = DEFAULT_PARTS, seed: int = DEFAULT_SEED) -> Workload:
    """The typed workload for ``m`` commands, ``k`` parts and ``seed``."""
    return Workload.from_json(generate(seed, m, k))


def main(argv: Sequence[str] | None = None) -> int:
    """Write a workload document to stdout or ``--out``."""
    ap = argparse.ArgumentParser(description="Deterministic workload generator.")
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED)
    ap.add_argument("--commands", "-M", type=int, default=1000)
    ap.add_argument("--parts", "-K", type=int, default=DEFAULT_PARTS)
    ap.add_argument("--out", "-o", default="-", help="output file (default stdout)")
    a = ap.parse_args(argv)
    try:
        text = to_json(generate(a.seed, a.commands, a.parts))
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    if a.out == "-":
        sys.stdout.write(text)
    else:
        with open(a.out, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
