"""A seeded mutation fuzzer over the shipped rulesets, run in-process with a guard per input.

Each try takes a shipped rule file (or a command, an expression, a REPL entry),
mangles it with a few hostile mutations — a huge integer, a float that
overflows, nesting past the reader's bound, a segment spliced twice, a send
that recurses, a stray or missing bracket, a token moved elsewhere — and runs
one stage on it: ``read``, ``check``, ``expand``, ``eval`` or the REPL. The
outcome is one of

* ``ok`` — the stage answered;
* ``error`` — a clean :class:`~vrteach.lang.errors.UserError`;
* ``traceback`` — anything else (an internal error, a Python exception);
* ``hang`` — the input ran past its time guard (:data:`TIME_LIMIT`) or its
  memory guard (:data:`MEMORY_LIMIT` bytes of address space more than at
  the start).

Used by ``tests/test_fuzz.py`` (a bounded run in ``make test``) and
``benchmarks/bench_fuzz.py`` (the long run in ``make bench``).
"""

from __future__ import annotations

import io
import random
import resource
import signal
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Environment, Evaluator, Limits
from vrteach.lang.reader import MAX_NESTING, read
from vrteach.repl import Repl, Session
from vrteach.resources import ruleset_path
from vrteach.rules import BASE_RULESETS, Engine, ExpansionLimits, load_ruleset, shipped_sources
from vrteach.rules.check import check_sources
from vrteach.world.layout import read_layouts
from vrteach.world.state import World

TIME_LIMIT = 5.0
"""Seconds one input may take before it counts as a hang."""

MEMORY_LIMIT = 1 << 30
"""Bytes of address space one input may add before it counts as a hang."""

STAGES = ("read", "check", "expand", "eval", "repl")

CELL = """(deflayout cell
  (part peg green (position 100 250 0) (size 20 20 60))
  (part hole red (position -100 300 0) (size 60 60 30) (bore 22))
  (part pole green (position 0 300 0) (size 20 20 120))
  (part ring blue (position -120 220 0) (size 50 50 10) (inner 24))
  (part block red (position -30 350 0) (size 40 40 40))
  (part block green (position 30 350 0) (size 40 40 40)))"""

COMMANDS = (
    "(pick_up peg green)",
    "(put peg green into hole red)",
    "(pick_up ring blue)",
    "(put ring blue on pole green)",
    "(pick_up block red)",
)

# Hostile pieces the mutations insert: each once broke a stage or could.
HOSTILE = (
    "9" * 5000,
    "1e400",
    "-1e400",
    "(" * (MAX_NESTING + 5) + ")" * (MAX_NESTING + 5),
    "(+ " * (MAX_NESTING - 8) + "1" + ")" * (MAX_NESTING - 8),
    "$?X $?X",
    "[self f (- n 1)]",
    "[?A position-get]",
    "(SP (+ 1 2))",
    "(sin 1e300)",
    "(round 1e308 2)",
    '"' + "x" * 1000,
    "#| |#",
    "(while true 1)",
    "(list ?l ?l)",
    ")",
    "(",
    "]",
    "[",
    "nil",
    "?",
    "$?",
    "\\u0041",
)

EXPRESSIONS = (
    "(+ 1 2)",
    "(let ((?x 1)) (while (< ?x 100) (setq ?x (* ?x 2))) ?x)",
    "(vec 1 2 3)",
    "(nth (list 1 2 3) 1)",
    "(round 2.675 2)",
    "(atan 1 1)",
    "(cond ((> 1 2) 1) (else 2))",
)


def _shipped() -> list[tuple[str, str]]:
    return [(n, ruleset_path(n).read_text(encoding="utf-8")) for n in ("assembly.vrl",)]


def mutate(text: str, rng: random.Random, count: int = 3) -> str:
    """``text`` with ``count`` random mutations (seeded by ``rng``)."""
    for _ in range(count):
        if not text:
            text = rng.choice(HOSTILE)
            continue
        at = rng.randrange(len(text) + 1)
        choice = rng.randrange(6)
        if choice == 0:  # insert a hostile piece
            text = text[:at] + " " + rng.choice(HOSTILE) + " " + text[at:]
        elif choice == 1:  # delete a stretch
            text = text[:at] + text[at + rng.randrange(1, 20) :]
        elif choice == 2:  # duplicate a stretch elsewhere
            start = rng.randrange(len(text))
            piece = text[start : start + rng.randrange(1, 200)]
            text = text[:at] + piece + text[at:]
        elif choice == 3:  # a bracket more or less
            text = text[:at] + rng.choice("()[]") + text[at:]
        elif choice == 4:  # a word replaced by a hostile piece
            end = text.find(" ", at)
            end = len(text) if end < 0 else end
            text = text[:at] + rng.choice(HOSTILE) + text[end:]
        else:  # a character flipped
            text = text[:at] + rng.choice("?$\"';.-+0eE\\|#") + text[at + 1 :]
    return text


class _Timeout(BaseException):
    """Raised by the time guard (a BaseException: no ``except Exception`` swallows it)."""


@contextmanager
def guard(seconds: float = TIME_LIMIT, memory: int = MEMORY_LIMIT) -> Iterator[None]:
    """Stop the block after ``seconds`` (:class:`_Timeout`) or when it asks for more than
    ``memory`` more bytes of address space (``MemoryError``). Main thread only (a signal)."""

    def expire(signum: int, frame: object) -> None:
        raise _Timeout()

    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as statm:
        used = int(statm.read().split()[0]) * resource.getpagesize()
    cap = used + memory
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    previous = signal.signal(signal.SIGALRM, expire)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
        signal.signal(signal.SIGALRM, previous)


@dataclass
class Outcomes:
    """What the tries gave: counts by outcome, and the first inputs of each bad kind."""

    counts: Counter[str] = field(default_factory=Counter)
    by_stage: Counter[tuple[str, str]] = field(default_factory=Counter)
    bad: list[tuple[str, str, str, str]] = field(default_factory=list)  # stage, kind, what, input
    checked: int = 0
    """Rulesets ``check`` passed (no error)."""
    checked_then_failed: int = 0
    """Of those, the ones whose expansion of the shipped commands then failed."""
    failed_codes: Counter[str] = field(default_factory=Counter)
    """The error codes of those failures."""

    @property
    def tries(self) -> int:
        """How many inputs were tried."""
        return sum(self.counts.values())


class Fuzzer:
    """Runs mutated inputs through the stages; one instance per seed."""

    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)
        self.base = shipped_sources(BASE_RULESETS)
        self.rules = _shipped()
        self.layout = read_layouts(CELL)[0]
        self.outcomes = Outcomes()
        self._limits = ExpansionLimits(max_steps=2_000, eval=Limits(max_steps=20_000))
        self._session: Session | None = None

    def _read(self, text: str) -> None:
        read(text, "fuzz.vrl")

    def _check(self, text: str) -> None:
        report = check_sources([*self.base, ("fuzz.vrl", text)])
        if report.exit_status != 0:
            return
        # A ruleset check passed: does it expand? (The share that does not is what check
        # could still learn to see.)
        self.outcomes.checked += 1
        try:
            self._expand_commands(text, list(COMMANDS[:4]))
        except UserError as exc:
            self.outcomes.checked_then_failed += 1
            self.outcomes.failed_codes[exc.code] += 1

    def _expand(self, text: str) -> None:
        commands = list(COMMANDS[:4])
        if self.rng.random() < 0.3:
            commands.append(mutate(self.rng.choice(COMMANDS), self.rng, 1))
        self._expand_commands(text, commands)

    def _expand_commands(self, text: str, commands: list[str]) -> None:
        ruleset = load_ruleset(*self.base, ("fuzz.vrl", text))
        world = World.from_layout(self.layout, ruleset)
        Engine(ruleset, self._limits).expand([read(c, "<command>")[0] for c in commands], world)

    def _eval(self, text: str) -> None:
        evaluator = Evaluator(Limits(max_steps=20_000))
        evaluator.eval_body(read(text, "<expr>"), Environment())

    def _repl(self, text: str) -> None:
        session = self._session
        if session is None:
            session = self._session = Session([*self.base, *self.rules], [], self.layout)
        session.world = World.from_layout(self.layout, session.ruleset)
        out, err = io.StringIO(), io.StringIO()
        repl = Repl(session, stdout=out, stderr=err)
        for line in text.splitlines() or [text]:
            repl.push(line)
        if "internal error" in err.getvalue():
            raise AssertionError(err.getvalue()[-400:])

    def input_for(self, stage: str) -> str:
        """A mutated input for ``stage``."""
        rng = self.rng
        if stage == "eval":
            return mutate(rng.choice(EXPRESSIONS), rng, rng.randrange(1, 4))
        if stage == "repl":
            return mutate(rng.choice(COMMANDS + EXPRESSIONS[:1]), rng, rng.randrange(1, 3))
        text = rng.choice(self.rules)[1]
        return mutate(text, rng, rng.randrange(1, 5))

    def run(self, stage: str, text: str) -> str:
        """Run ``text`` through ``stage``; the outcome's name (and record it)."""
        action: Callable[[str], None] = getattr(self, "_" + stage)
        try:
            with guard():
                action(text)
            kind, what = "ok", ""
        except UserError:
            kind, what = "error", ""
        except _Timeout:
            kind, what = "hang", "time"
        except MemoryError:
            kind, what = "hang", "memory"
        except Exception as exc:  # the finding this fuzzer exists for
            kind, what = "traceback", f"{type(exc).__name__}: {str(exc)[:300]}"
        self.outcomes.counts[kind] += 1
        self.outcomes.by_stage[(stage, kind)] += 1
        if kind in ("traceback", "hang") and len(self.outcomes.bad) < 20:
            self.outcomes.bad.append((stage, kind, what, text[:2000]))
        return kind

    def tries(self, count: int, stages: Sequence[str] = STAGES) -> Outcomes:
        """``count`` inputs, the ``stages`` taking turns."""
        for number in range(count):
            stage = stages[number % len(stages)]
            self.run(stage, self.input_for(stage))
        return self.outcomes
