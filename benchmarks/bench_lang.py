"""Language core speed: the readers on a generated 1 MB rule file, and the evaluator.

    python -m benchmarks.bench_lang [--quick] [--write FILE]

The rule file is deterministic (``random.Random(SEED)``): ``defrule`` forms
with patterns over part kinds and colours, ``into`` primitives with numbers,
``where`` clauses with sends, arithmetic, vectors and strings, and comments.
Each figure is the best of several runs, timed in CPU seconds of this process
(``time.process_time``) so that other work on a shared machine does not count.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from benchmarks.run import table
from vrteach.lang.evaluator import Call, Environment, Evaluator, Limits, Value
from vrteach.lang.forms import Form, List, Send
from vrteach.lang.reader import read_one, read_source, read_source_lark
from vrteach.lang.span import Source
from vrteach.lang.values import vector

SEED = 7
SIZE = 1_000_000
QUICK_SIZE = 100_000
REPEAT = 3

KINDS = ("peg", "hole", "pole", "ring", "block", "plate", "shaft")
COLOURS = ("red", "green", "blue", "yellow", "black", "white")
VERBS = ("move_to", "pick_up", "put", "insert", "place", "align", "push", "release")
MESSAGES = ("position-get", "grasp-point", "approach-height", "top", "place-position")
PRIMITIVES = ("MP", "MO", "MS", "MA", "GO", "GC", "PD", "DW", "SP")


def _number(rng: random.Random) -> str:
    if rng.random() < 0.5:
        return str(rng.randint(-500, 500))
    return f"{rng.uniform(-500, 500):.1f}"


def _where(rng: random.Random, variables: Sequence[str]) -> str:
    v = rng.choice(variables)
    x = rng.choice("XYZPQ")
    choices = [
        f"(setq ?{x} [?{v} {rng.choice(MESSAGES)}])",
        f"(setq ?{x} (v+ [?{v} {rng.choice(MESSAGES)}] (vec 0 0 {_number(rng)})))",
        f"(> (nth [?{v} position-get] 2) {_number(rng)})",
        f"(if (< (norm (v- [?{v} top] (vec {_number(rng)} {_number(rng)} 0))) 5.5)\n"
        f'        (setq ?{x} {rng.randint(1, 9)})\n        (error "too far from" ?{v}))',
        f"(let ((?h [?{v} approach-height]) (?d {_number(rng)}))\n"
        f"        (setq ?{x} (vec (* ?h (cos ?d)) (* ?h (sin ?d)) (+ ?h 12.5))))",
    ]
    return rng.choice(choices)


def rule(rng: random.Random, index: int) -> str:
    """One realistic ``defrule`` with a comment, as text."""
    verb = rng.choice(VERBS)
    kinds = rng.sample(KINDS, 2)
    variables = ["A", "B"]
    pattern = f"({verb} {kinds[0]} ?A to {kinds[1]} ?B $?rest)"
    into = []
    for _ in range(rng.randint(2, 5)):
        primitive = rng.choice(PRIMITIVES)
        args = " ".join(_number(rng) for _ in range(rng.randint(0, 5)))
        into.append(f"({primitive}{' ' + args if args else ''})")
    into.append(f"(MP ?{rng.choice('XYZ')})")
    wheres = "\n    ".join(_where(rng, variables) for _ in range(rng.randint(1, 3)))
    colour = rng.choice(COLOURS)
    return (
        f"; rule {index}: {verb} a {colour} {kinds[0]} to the {kinds[1]}\n"
        f"(defrule {verb}_{kinds[0]}_{index}\n"
        f"  ( pattern {pattern})\n"
        f"  ( where {wheres})\n"
        f"  ( into {' '.join(into)})\n"
        f'  ( doc "{verb} {kinds[0]} {colour}, generated"))\n\n'
    )


def rule_file(size: int = SIZE, seed: int = SEED) -> str:
    """A deterministic rule file of at least ``size`` characters."""
    rng = random.Random(seed)
    chunks: list[str] = []
    total = 0
    index = 0
    while total < size:
        text = rule(rng, index)
        chunks.append(text)
        total += len(text)
        index += 1
    return "".join(chunks)


def _count(forms: Sequence[Form]) -> int:
    total = 0
    stack: list[Form] = list(forms)
    while stack:
        form = stack.pop()
        total += 1
        if isinstance(form, List):
            stack.extend(form.items)
        elif isinstance(form, Send):
            stack.extend((form.receiver, form.message, *form.args))
    return total


def _best(fn: Callable[[], object], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        started = time.process_time()
        fn()
        best = min(best, time.process_time() - started)
    return best


class _Part:
    """A tiny receiver: a part with a position."""

    def __init__(self) -> None:
        self.position = vector([210.0, -35.5, 42.0])

    def vrteach_messages(self) -> Sequence[str]:
        return ("position-get",)

    def vrteach_send(self, message: str, args: Sequence[Value], call: Call) -> Value:
        return self.position


EXPRESSIONS = {
    "send": "(setq ?X [?A position-get])",
    "guard": "(> (nth ?X 2) 10.5)",
    "vector arithmetic": "(v+ ?X (v* 0.5 (vec 1 2 3)))",
    "numeric guard": "(and (> ?n 1) (< (+ ?n 2.5) 100))",
}


def measure_reader(size: int, repeat: int) -> list[dict[str, Any]]:
    """Reader rows: throughput in MB/s and forms/s of both readers."""
    text = rule_file(size)
    source = Source("bench.vrl", text)
    forms = read_source(source)
    if read_source_lark(source) != forms:
        raise AssertionError("the two readers disagree on the benchmark file")
    megabytes = len(text.encode("utf-8")) / 1e6
    nodes = _count(forms)
    rows: list[dict[str, Any]] = []
    for name, reader, target in (
        ("fast reader", read_source, "≥ 1 MB/s"),
        ("lark LALR reader", read_source_lark, None),
    ):
        seconds = _best(lambda reader=reader: reader(Source("bench.vrl", text)), repeat)  # type: ignore[misc]
        rows += [
            _row(f"{name}: throughput ({megabytes:.2f} MB)", megabytes / seconds, "MB/s", target),
            _row(f"{name}: top-level forms ({len(forms)})", len(forms) / seconds, "forms/s"),
            _row(f"{name}: all forms ({nodes})", nodes / seconds, "forms/s"),
        ]
    return rows


def measure_evaluator(count: int, repeat: int) -> list[dict[str, Any]]:
    """Evaluator rows: simple ``where`` expressions per second, and steps per second."""
    rows: list[dict[str, Any]] = []
    part = _Part()
    for name, text in EXPRESSIONS.items():
        form = read_one(text)
        env = Environment({"A": part, "X": part.position, "n": 5})
        evaluator = Evaluator(Limits(max_steps=10**12))
        evaluate = evaluator.eval

        def loop(form: Form = form, env: Environment = env, evaluate: Any = evaluate) -> None:
            for _ in range(count):
                evaluate(form, env)

        seconds = _best(loop, repeat)
        rows.append(_row(f"evaluator: {name} {text}", count / seconds, "expressions/s"))
    loop_form = read_one("(progn (setq ?i 0) (while (< ?i 20000) (setq ?i (+ ?i 1))))")
    evaluator = Evaluator(Limits(max_steps=10**12))

    def run_loop() -> None:
        evaluator.eval(loop_form, Environment())

    evaluator.reset()
    run_loop()
    steps = evaluator.steps
    seconds = _best(run_loop, repeat)
    rows.append(_row("evaluator: steps of a while loop", steps / seconds, "steps/s"))
    return rows


def _row(figure: str, value: float, unit: str, target: str | None = None) -> dict[str, Any]:
    return {
        "benchmark": "lang",
        "figure": figure,
        "value": value,
        "unit": unit,
        "anchor": None,
        "target": target,
    }


def run(quick: bool = False) -> list[dict[str, Any]]:
    """Measure the readers and the evaluator (quick: a 100 kB file, fewer runs)."""
    size = QUICK_SIZE if quick else SIZE
    repeat = 1 if quick else REPEAT
    count = 2_000 if quick else 50_000
    return measure_reader(size, repeat) + measure_evaluator(count, repeat)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table, or write the generated rule file with ``--write``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help="a small file and fewer runs")
    parser.add_argument("--write", metavar="FILE", help="write the generated rule file and stop")
    args = parser.parse_args(argv)
    if args.write:
        with open(args.write, "w", encoding="utf-8") as out:
            out.write(rule_file(QUICK_SIZE if args.quick else SIZE))
        return 0
    sys.stdout.write(table(run(quick=args.quick)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
