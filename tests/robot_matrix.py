"""The exactly-once fault matrix: every fault at every command position of the demo programs,
followed by as many ``--resume`` runs as it takes, on both simulators.

A *case* is (simulator, program, fault, position). :func:`run_case` runs the program with the
fault armed, then resumes until the run finishes (a resume is given what an operator would
do: a power cycle after Error Mode I, moving a jogged arm back, the right program after one
refused for being another's). The oracle is the simulator's own log of what it carried out,
never the host's journal (:func:`oracle`): normalised, it must equal a fault-free run's —

* every motion of the program carried out exactly once, in order: a nest (NT) and, right
  after one, a move back to the last pose reached are the only motions a resume may add;
  a guarded motion cut short may be planned again from where it stopped, so its steps must
  move forward along its straight line and end at its target;
* the tool tip physically where the program said (the strict unit reports where the tip
  really is, with the mounted tool, so a lost ``TL`` shows);
* the hand commands in the same places (one sent again, which nothing can read back, is
  idempotent and folded);
* a refused resume (a jogged arm, another program's journal) moves nothing.

The four demo programs come from the pipeline (:func:`demo_programs`).
"""

from __future__ import annotations

import random
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path
from typing import Any

from strict_rvm1 import GARBAGE, Fault, Injected, StrictServer, StrictUnit

from vrteach.robot.backend import Robot, register_backend, unregister_backend
from vrteach.robot.check import CheckConfig
from vrteach.robot.errors import ControllerError, JournalError, LinkError, RobotError
from vrteach.robot.executor import RunConfig, run_program
from vrteach.robot.journal import read_journal
from vrteach.robot.kinematics import Pose, solve
from vrteach.robot.link import Link
from vrteach.robot.movemaster.simulator import Controller, Response, SimConfig
from vrteach.rules.program import Program

FAULTS = (
    "cut-bytes",
    "cut-after",
    "garbage-before",
    "garbage-instead",
    "noise-then-reply",
    "late",
    "power",
    "error-1",
    "error-2",
    "jog",
    "other-program",
    "ctrl-c-before",
    "ctrl-c-after",
)
SIMULATORS = ("strict", "sim")
CONFIG = RunConfig(check=CheckConfig(require_sensor=False))
Event = tuple[str, Any]


@cache
def demo_programs() -> dict[str, Program]:
    """The four demo programs, as the pipeline makes them from the shipped demonstrations."""
    from vrteach.demo import run_case as demo_case
    from vrteach.teach import CASES

    out = {}
    for name in CASES:
        result = demo_case(name, None, robot="sim://?time_scale=0", echo=lambda _text: None)
        out[name] = result.result["expand"].program
    return out


# --- the two simulators behind one face -----------------------------------------------------------


class _FaultyController(Controller):
    """vrteach's own simulated controller with the matrix's faults added on its lines."""

    def __init__(self) -> None:
        super().__init__(None, SimConfig(time_scale=0.0))
        self.fault: tuple[str, int] | None = None
        self.history: list[Event] = []
        self.lines_bytes = 0
        self.ordinal = 0
        self._noisy_er: str | None = None
        self._power_seen = 0

    def handle(self, line: str) -> Response:
        self.lines_bytes += len(line) + 1
        kind, at = self.fault or ("", 0)
        if kind == "cut-bytes" and self.lines_bytes >= at:
            self.fault = None
            return Response(cut=True)  # the line never arrives whole
        text = line.strip()
        query = text[:2].upper() in ("ER", "WH", "PR")
        if text and not query:
            self.ordinal += 1
        hit = bool(text) and not query and self.ordinal == at and kind != "cut-bytes"
        before = len(self.executed)
        if hit and kind == "power":
            self.fault = None
            self.power_cycle()
            self.history.append(("power", None))
        if hit and kind in ("error-1", "error-2"):
            self.fault = None
            self._raise(text, 1 if kind == "error-1" else 2, "injected")
            return Response()
        response = super().handle(line)
        if len(self.executed) > before:
            self._record(self.executed[-1])
        if text == "ER" and self._noisy_er is not None:
            noise, self._noisy_er = self._noisy_er, None
            junk = GARBAGE.decode("latin-1")
            if noise == "garbage-instead":
                return Response(junk, busy=response.busy)
            if noise == "late":
                return Response(response.reply, busy=response.busy, delay=0.4)
            # Noise and the true reply back to back in one write.
            return Response(f"{junk}\r\n{response.reply}", busy=response.busy)
        if hit:
            self.fault = None
            if kind == "cut-after":
                return Response(cut=True)
            if kind in ("garbage-before", "noise-then-reply", "garbage-instead", "late"):
                self._noisy_er = kind
        return response

    def _record(self, text: str) -> None:
        name = text.split(" ")[0]
        if name in ("GO", "GC"):
            self.history.append(("hand", name))
        elif name == "NT":
            self.history.append(("nest", None))
        elif name in ("MP", "MS", "MO", "DW", "MJ", "OG"):
            self.history.append(("motion", tuple(round(v, 1) + 0.0 for v in self.pose)))

    def jog(self, dz: float) -> None:
        """Move the arm with the teaching box."""
        p = self.pose
        joints = solve(Pose(p.x, p.y, p.z + dz, p.p, p.r), self.arm)
        assert not isinstance(joints, str)
        self.joints = joints


class _Loop:
    """An in-process line transport to either simulator (the exhaustive matrix's fast path:
    the same link, executor and journal as over a pty, without the pty's latency). Bytes go
    to the strict unit one by one, so a cut after N bytes falls where it would on a line."""

    def __init__(self, unit: StrictUnit | None, controller: _FaultyController | None) -> None:
        self.unit = unit
        self.controller = controller
        self.lines: list[tuple[float, str]] = []
        self.partial = b""
        self.closed = False

    def _cut(self) -> LinkError:
        self.closed = True
        return LinkError("the simulated link was cut", code="robot/link-cut")

    def send(self, line: str) -> None:
        """Deliver ``line`` + CR; queue what comes back."""
        if self.closed:
            raise self._cut()
        if self.controller is not None:
            response = self.controller.handle(line)
            if response.cut:
                raise self._cut()
            if response.reply is not None:
                for text in response.reply.split("\r\n"):
                    self.lines.append((response.delay, text))
            return
        assert self.unit is not None
        for byte in line.encode("ascii") + b"\r":
            self.unit.log.append(("in", bytes([byte])))
            if self.unit.byte_fault():
                raise self._cut()
            if byte not in (10, 13):
                self.partial += bytes([byte])
                continue
            text, self.partial = self.partial.decode("ascii", "replace"), b""
            out = self.unit.line(text)
            if out.cut:
                raise self._cut()
            delay = 0.0
            for wait, data in out.pieces:
                delay += wait
                self.unit.log.append(("out", data))
                for reply in data.split(b"\r\n")[:-1]:
                    self.lines.append((delay, reply.decode("latin-1")))

    def receive(self, timeout: float) -> str:
        """The next line, unless it would come after ``timeout``."""
        if self.lines:
            delay, text = self.lines[0]
            if delay <= timeout:
                self.lines.pop(0)
                return text
        elif self.closed:
            raise self._cut()
        raise LinkError(f"no reply within {timeout:g} s", code="robot/timeout")

    def discard(self) -> None:
        """Drop unread lines."""
        self.lines.clear()

    def close(self) -> None:
        """Nothing to release."""
        self.closed = True


def _open_loop(url: str, options: dict[str, Any]) -> Robot:
    unit, controller = options.pop("unit", None), options.pop("controller", None)
    link = Link(_Loop(unit, controller), **options)
    return Robot(url, link)


@contextmanager
def _loop_backend() -> Iterator[None]:
    # Registered only while a run uses it: the backend list stays what vrteach ships.
    register_backend("matrixloop", _open_loop)
    try:
        yield
    finally:
        unregister_backend("matrixloop")


class Rig:
    """One simulator, its state kept across the runs of a case; ``loop`` drives it
    in-process instead of over a pseudo-terminal."""

    def __init__(self, kind: str, loop: bool = False) -> None:
        self.kind = kind
        self.loop = loop
        self.unit = StrictUnit() if kind == "strict" else None
        self.controller = _FaultyController() if kind == "sim" else None

    def arm(self, fault: str, at: int) -> None:
        """Arm ``fault`` at command (or byte) ``at``."""
        if self.unit is not None:
            kinds = {
                "cut-bytes": Fault.CUT_BYTES,
                "cut-after": Fault.CUT_AFTER,
                "garbage-before": Fault.GARBAGE_BEFORE,
                "garbage-instead": Fault.GARBAGE_INSTEAD,
                "noise-then-reply": Fault.NOISE_THEN_REPLY,
                "late": Fault.LATE,
                "power": Fault.POWER,
                "error-1": Fault.ERROR1,
                "error-2": Fault.ERROR2,
            }
            count = 3 if fault == "garbage-instead" else 1
            self.unit.faults.append(Injected(kinds[fault], at, count=count, delay=0.4, gap=0.01))
        else:
            assert self.controller is not None
            self.controller.fault = (fault, at)

    def run(self, program: Program, journal: Path, *, resume: bool, **options: Any) -> None:
        """One run (or resume) of ``program`` on this simulator."""
        where = {"resume": journal} if resume else {"journal": journal}
        if self.loop:
            target = (
                {"unit": self.unit} if self.unit is not None else {"controller": self.controller}
            )
            with _loop_backend():
                run_program(program, "matrixloop://", config=CONFIG, **where, **target, **options)
        elif self.unit is not None:
            with StrictServer(self.unit) as server:
                run_program(program, server.url(), config=CONFIG, **where, **options)
        else:
            url = "movemaster+sim://"
            run_program(program, url, config=CONFIG, controller=self.controller, **where, **options)

    def history(self) -> list[Event]:
        """What the simulator carried out: motions (where the tip went), nests, hands, power."""
        if self.controller is not None:
            return list(self.controller.history)
        assert self.unit is not None
        out: list[Event] = []
        for e in self.unit.history:
            name = e.text.split(" ")[0]
            if e.text == "<power>":
                out.append(("power", None))
            elif name in ("GO", "GC"):
                out.append(("hand", name))
            elif name == "NT":
                out.append(("nest", None))
            elif e.motion and e.pose is not None:
                out.append(("motion", tuple(round(v, 1) + 0.0 for v in e.pose)))
        return out

    def received(self) -> int:
        """How many lines or bytes the simulator has received so far."""
        if self.unit is not None:
            return sum(1 for way, _ in self.unit.log if way == "in")
        assert self.controller is not None
        return len(self.controller.received)

    def power_cycle(self) -> None:
        """The operator switches the drive unit off and on."""
        if self.unit is not None:
            self.unit.power_cycle()
        else:
            assert self.controller is not None
            self.controller.power_cycle()
            self.controller.history.append(("power", None))

    def jog(self, dz: float) -> None:
        """The operator moves the arm with the teaching box."""
        if self.unit is not None:
            self.unit.jog(dz)
        else:
            assert self.controller is not None
            self.controller.jog(dz)

    def nested(self) -> bool:
        """Whether the unit knows where the arm is (the jog needs that)."""
        if self.unit is not None:
            return self.unit.nested
        assert self.controller is not None
        return self.controller.nested


@contextmanager
def ctrl_c(at: int, after: bool) -> Iterator[None]:
    """Raise KeyboardInterrupt at the executor's ``at``-th exchange: before it is sent, or
    after its reply came back (the command ran, the journal does not know)."""
    original = Robot.execute
    count = [0]

    def execute(self: Robot, command: Any, **kw: Any) -> Any:
        count[0] += 1
        if count[0] == at and not after:
            raise KeyboardInterrupt
        exchange = original(self, command, **kw)
        if count[0] == at and after:
            raise KeyboardInterrupt
        return exchange

    Robot.execute = execute  # type: ignore[method-assign]
    try:
        yield
    finally:
        Robot.execute = original  # type: ignore[method-assign]


# --- the oracle -----------------------------------------------------------------------------------


def segments(program: Program) -> list[tuple[Pose, Pose]]:
    """(start, target) of each guarded motion: from the motion before it to its pose."""
    out = []
    last: Pose | None = None
    for p in program:
        if p.name.upper() in ("MP", "MS") and len(p.args) == 5:
            pose = Pose(*(float(a) for a in p.args))
            if p.mode is not None and p.mode.ranges and last is not None:
                out.append((last, pose))
            last = pose
    return out


def _on(pose: tuple[float, ...], seg: tuple[Pose, Pose]) -> float | None:
    s, t = seg
    d = [b - a for a, b in zip(s, t, strict=True)]
    length = sum(v * v for v in d)
    if length == 0:
        return None
    u = sum((p - a) * v for p, a, v in zip(pose, s, d, strict=True)) / length
    if not 1e-6 < u <= 1.0 + 1e-6:
        return None
    if any(abs(a + u * v - p) > 0.11 for p, a, v in zip(pose, s, d, strict=True)):
        return None
    return u


def normalise(history: list[Event], program: Program) -> list[Event]:
    """The history as the program's effect: nests and the move back after one dropped,
    a guarded motion's steps folded into its target (they must move forward to reach it),
    a hand command sent again folded. Problems become ``("bad", why)`` events."""
    segs = segments(program)
    out: list[Event] = []
    last_pose: tuple[float, ...] | None = None
    after_nest = False
    run: tuple[int, float] | None = None  # the guarded motion being stepped, and how far
    done = 0  # guarded motions are met in program order: the first not yet finished
    for kind, value in history:
        if kind == "power":
            continue
        if kind == "nest":
            after_nest = True
            continue
        if kind == "hand":
            if run is not None:
                out.append(("bad", f"guarded motion left unfinished before {value}"))
                run = None
            if not (out and out[-1] == ("hand", value)):  # sent again: idempotent
                out.append((kind, value))
            continue
        pose = value
        if after_nest and last_pose is not None and _same(pose, last_pose):
            after_nest = False
            continue  # the move back to the last pose reached, after a re-nest
        after_nest = False
        last_pose = pose
        # A step belongs to the guarded motion under way, else to the next one not finished
        # (down and back up the same line are two motions: order tells them apart).
        order = [run[0]] if run is not None else list(range(done, len(segs)))
        hit = next(((i, u) for i in order if (u := _on(pose, segs[i])) is not None), None)
        if hit is not None:
            if run is not None and run[0] == hit[0] and hit[1] <= run[1] + 1e-9:
                out.append(("bad", f"guarded step back or repeated at {pose}"))
            if abs(hit[1] - 1.0) < 1e-6:
                out.append(("motion", _round(segs[hit[0]][1])))
                run = None
                done = hit[0] + 1
            else:
                run = hit
            continue
        if run is not None:
            out.append(("bad", f"guarded motion left unfinished before {pose}"))
            run = None
        if out and out[-1][0] == "motion" and _same(out[-1][1], pose):
            out.append(("bad", f"motion to {pose} carried out twice"))
        out.append(("motion", _round(pose)))
    if run is not None:
        out.append(("bad", "the last guarded motion was left unfinished"))
    return out


def _round(pose: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(round(v, 1) + 0.0 for v in pose)


def _same(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    return all(abs(x - y) <= 0.11 for x, y in zip(a, b, strict=True))


def oracle(history: list[Event], reference: list[Event], program: Program) -> str | None:
    """``None`` when ``history`` does what the fault-free ``reference`` did; else why not."""
    got = normalise(history, program)
    want = normalise(reference, program)
    bad = [v for k, v in got if k == "bad"]
    if bad:
        return bad[0]
    if len(got) != len(want) or any(
        g[0] != w[0] or (g[0] == "motion" and not _same(g[1], w[1])) or (g[0] == "hand" and g != w)
        for g, w in zip(got, want, strict=False)
    ):
        at = next(
            (i for i, (g, w) in enumerate(zip(got, want, strict=False)) if g != w),
            min(len(got), len(want)),
        )
        return f"differs at event {at}: {got[at : at + 3]} != {want[at : at + 3]}"
    return None


# --- a case ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One cell of the matrix."""

    sim: str
    program: str
    fault: str
    at: int
    loop: bool = False
    """In-process instead of over a pseudo-terminal."""

    def __str__(self) -> str:
        return f"{self.sim}{'-loop' if self.loop else ''}:{self.program}:{self.fault}@{self.at}"


@dataclass
class Outcome:
    """What a case did: the runs it took and the oracle's verdict."""

    case: Case
    runs: int
    problem: str | None
    refusals: int = 0
    notes: list[str] = field(default_factory=list)


@cache
def reference(sim: str, program: str, loop: bool = False) -> tuple[list[Event], int, int, int]:
    """A fault-free run's history, its command, exchange and byte counts."""
    rig = Rig(sim, loop)
    folder = Path(
        tempfile.mkdtemp(
            prefix="vrteach-ref-", dir="/dev/shm" if Path("/dev/shm").is_dir() else None
        )
    )
    try:
        journal = folder / "j.jsonl"
        rig.run(demo_programs()[program], journal, resume=False)
        commands = read_journal(journal).commands()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    executed = sum(1 for c in commands if c["role"] not in ("query", "check"))
    sent = rig.unit.bytes_in if rig.unit is not None else rig.controller.lines_bytes  # type: ignore[union-attr]
    return rig.history(), executed, len(commands), sent


def positions(sim: str, program: str, fault: str) -> list[int]:
    """Every position a fault can take in ``program``: each command (each exchange for
    Ctrl-C and the jog; for a cut after N bytes, every ``byte_step``-th byte)."""
    _, commands, exchanges, sent = reference(sim, program)
    if fault in ("ctrl-c-before", "ctrl-c-after", "jog", "other-program"):
        return list(range(1, exchanges + 1))
    if fault == "cut-bytes":
        return list(range(1, sent + 1, BYTE_STEP))
    return list(range(1, commands + 1))


BYTE_STEP = 7
"""Cut-after-N-bytes positions: every 7th byte (prime to the line lengths, so the cut lands
at every offset within the commands over a program)."""


def run_case(case: Case, folder: Path) -> Outcome:
    """Run one case: the faulted run, then resumes until the program has finished."""
    program = demo_programs()[case.program]
    rig = Rig(case.sim, case.loop)
    journal = folder / f"{str(case).replace(':', '-')}.jsonl"
    journal.unlink(missing_ok=True)
    outcome = Outcome(case, 0, None)
    first: dict[str, Any] = {}
    if case.fault == "late":
        first = {"timeout": 0.1, "motion_timeout": 0.25}
    stop_fault = case.fault in ("jog", "other-program")
    if case.fault not in ("jog", "other-program") and not case.fault.startswith("ctrl-c"):
        rig.arm(case.fault, case.at)
    try:
        with ctrl_c(
            case.at if case.fault.startswith("ctrl-c") or stop_fault else 0,
            after=case.fault == "ctrl-c-after",
        ):
            outcome.runs += 1
            rig.run(program, journal, resume=False, **first)
    except RobotError as exc:
        outcome.notes.append(exc.code)
        if isinstance(exc, ControllerError) and exc.mode == 1:
            rig.power_cycle()
    else:
        if case.fault in ("jog", "other-program"):
            outcome.notes.append("finished before the fault")
    if not journal.exists():
        # Nothing was sent (the fault came first): the next run starts afresh.
        return _finish(outcome, rig, journal, program, fresh=True)
    if stop_fault and outcome.notes[-1:] != ["finished before the fault"]:
        before = (rig.received(), len(rig.history()))
        if case.fault == "jog":
            if rig.nested():
                rig.jog(15.0)
            refused = _try(rig, program, journal, outcome)
            if refused is not None and refused.code == "robot/pose-mismatch":
                outcome.refusals += 1
                if len(rig.history()) != before[1]:
                    outcome.problem = "a refused resume moved the arm"
                rig.jog(-15.0)
        else:
            other = replace(program, primitives=program.primitives[:-1])
            refused = _try(rig, other, journal, outcome)
            if refused is None or refused.code != "robot/journal-program":
                outcome.problem = "another program's journal was not refused"
            elif rig.received() != before[0]:
                outcome.problem = "the refusal of another program sent bytes"
            outcome.refusals += 1
    return _finish(outcome, rig, journal, program)


def _try(rig: Rig, program: Program, journal: Path, outcome: Outcome) -> RobotError | None:
    outcome.runs += 1
    try:
        rig.run(program, journal, resume=True)
    except RobotError as exc:
        outcome.notes.append(exc.code)
        if isinstance(exc, ControllerError) and exc.mode == 1:
            rig.power_cycle()
        return exc
    return None


def _finish(
    outcome: Outcome, rig: Rig, journal: Path, program: Program, *, fresh: bool = False
) -> Outcome:
    case = outcome.case
    for _attempt in range(6):
        if journal.exists() and read_journal(journal).records[-1].get("event") == "finished":
            break
        if fresh or not journal.exists():
            fresh = False
            outcome.runs += 1
            try:
                rig.run(program, journal, resume=False)
            except RobotError as exc:
                outcome.notes.append(exc.code)
            continue
        error = _try(rig, program, journal, outcome)
        if isinstance(error, JournalError) and error.code == "robot/pose-mismatch":
            outcome.problem = outcome.problem or f"resume refused: {error.message}"
            return outcome
    else:
        outcome.problem = outcome.problem or f"not finished after {outcome.runs} runs"
        return outcome
    history = reference(case.sim, case.program, case.loop)[0]
    outcome.problem = outcome.problem or oracle(rig.history(), history, program)
    return outcome


def cases(
    sims: tuple[str, ...] = SIMULATORS, stride: int = 1, *, loop: bool = False, offset: int = 0
) -> list[Case]:
    """The whole matrix (every ``stride``-th position from ``offset``)."""
    out = []
    for sim in sims:
        for program in demo_programs():
            for fault in FAULTS:
                spots = positions(sim, program, fault)[offset::stride]
                out.extend(Case(sim, program, fault, at, loop) for at in spots)
    return out


def sample(count: int, seed: int) -> list[Case]:
    """A seeded sample of the matrix, every fault and simulator represented."""
    rng = random.Random(seed)
    everything = cases()
    by_kind: dict[tuple[str, str], list[Case]] = {}
    for c in everything:
        by_kind.setdefault((c.sim, c.fault), []).append(c)
    picked = [rng.choice(v) for _, v in sorted(by_kind.items())]
    rest = [c for c in everything if c not in set(picked)]
    picked += rng.sample(rest, max(0, count - len(picked)))
    return picked


@contextmanager
def scratch() -> Iterator[Path]:
    """A folder for the journals (in memory where Linux offers it: they are fsynced)."""
    base = Path("/dev/shm") if Path("/dev/shm").is_dir() else None
    folder = Path(tempfile.mkdtemp(prefix="vrteach-matrix-", dir=base))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


Runner = Callable[[Case, Path], Outcome]
__all__ = ["FAULTS", "Case", "Outcome", "cases", "oracle", "run_case", "sample", "scratch"]
