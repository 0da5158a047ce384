"""A strict simulated RV-M1 drive unit, written from the project's RV-M1 reference alone.

It shares no code with ``vrteach.robot`` (not its simulator, kinematics, command table or
pty server): it is a second opinion on what the unit accepts, so that the host is tested
against something it was not written to agree with. What it encodes (reference section):

* line framing (§2.2): a line ends at CR, LF or CRLF; empty lines are ignored; replies end
  with CR LF. Commands are upper case: a mnemonic, then comma-separated arguments (a
  space after the mnemonic and after a comma allowed, §1.1). Numbers have at most one
  decimal (0.1 resolution, §1.1) and an optional sign;
* the commands of §1.2 with their argument counts and ranges: positions 1–629, SP 0–9
  [H|L], GP 0–15,0–15,0–99, MS n,k with k 1–99 [U], TL 0–300 [R];
* no reply to a command, one line to WH, PR n and ER (§2.3, §2.4): WH and PR as five signed
  fields at 0.1 with ``.0`` and leading zeros dropped (``+51,-88.3,+.5,...``), all zeros
  for an undefined position (and, here, for WH before NT); ER a digit;
* Error Mode II (§2.5) on a syntax error, an argument out of range, an unreachable target
  or joint limit (along an MS path too), an undefined position, motion before NT; while
  in Mode II every command but RS is ignored (``ignore_in_error="all"``, the strict
  reading) or only motion (``"motion"``); Mode I ignores everything until a power cycle;
* the arm (§3): d1 300, a2 250, a3 160, wrist 72 mm + tool length; joint limits waist
  ±150, shoulder −30…100, elbow −110…0, pitch ±90, roll ±180; the closed-form IK of §3;
* busy time (§2.3): a motion takes the largest joint turn over the joint speeds at SP 9
  (120/72/109/100/163 °/s [U]) × (SP + 1) / 10 [U]; bytes sent meanwhile wait (flow
  control) and are read when the motion is over;
* the line (§2.1): 9600 baud by default; a pty cannot hold data bits or parity, so only
  the baud rate is checked — a host at another rate gets no reply at all (§6).

Uncertain facts are settings (:class:`StrictConfig`): the power-on tool length
(``power_on_tool``, 0 or 150 are both plausible), the nest posture, the power-on speed,
whether positions survive a power cycle, whether TL takes decimals.

:class:`StrictUnit` is the state machine (bytes in, reply lines out, every byte logged);
:class:`StrictServer` serves it on a real pseudo-terminal for ``movemaster:///dev/pts/N``.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import select
import termios
import threading
import time
from dataclasses import dataclass, field
from enum import Enum

D1, A2, A3, WRIST = 300.0, 250.0, 160.0, 72.0
LIMITS = ((-150.0, 150.0), (-30.0, 100.0), (-110.0, 0.0), (-90.0, 90.0), (-180.0, 180.0))
JOINT_SPEED = (120.0, 72.0, 109.0, 100.0, 163.0)
PATH_SPEED = 1000.0
GARBAGE = b"\x13?#\x7f~"

Pose5 = tuple[float, float, float, float, float]


@dataclass(frozen=True)
class StrictConfig:
    """The uncertain facts, as settings."""

    baudrate: int = 9600
    power_on_tool: float = 0.0
    """[U] the tool length after power-on."""
    mounted_tool: float = 150.0
    """The tool really on the arm: where the tip physically is (``Executed.pose``)."""
    nest_joints: Pose5 = (0.0, 80.0, -100.0, -70.0, 0.0)
    """[U] the posture NT drives to (tool pointing down)."""
    power_on_speed: int = 4
    keep_memory: bool = False
    """[U] whether positions survive a power cycle."""
    tl_decimals: bool = True
    """[U] whether TL takes a decimal (S1/S2 only ever send whole numbers)."""
    ignore_in_error: str = "all"
    time_scale: float = 0.0
    """Real seconds per second of arm motion."""
    tolerance: float = 0.05


class Fault(Enum):
    """Faults the unit or its line can produce."""

    CUT_BYTES = "cut-bytes"
    """The link dies once ``at`` bytes have arrived (a partial line is lost)."""
    CUT_AFTER = "cut-after"
    """The link dies right after command ``at`` arrived (it runs; no reply gets out)."""
    GARBAGE_BEFORE = "garbage-before"
    """A noise line before the reply to the ER after command ``at``."""
    GARBAGE_INSTEAD = "garbage-instead"
    """Noise instead of the reply to the ER after command ``at`` (``count`` times)."""
    NOISE_THEN_REPLY = "noise-then-reply"
    """Noise, then ``gap`` seconds later the true reply (back to back on the line)."""
    LATE = "late"
    """The reply to the ER after command ``at`` comes ``delay`` seconds late."""
    NOISE_DURING = "noise-during"
    """A noise line goes out as command ``at`` arrives, while it is still running."""
    WH_NOISE = "wh-noise"
    """The ``at``-th WH query received (counted on its own) gets noise, ``count`` times."""
    POWER = "power"
    """Power cycle just before command ``at`` arrives."""
    ERROR1 = "error-1"
    """Command ``at`` fails with Error Mode I (a servo fault)."""
    ERROR2 = "error-2"
    """Command ``at`` fails with Error Mode II."""


@dataclass
class Injected:
    """One fault at the ``at``-th command (non-query line, 1-based; bytes for CUT_BYTES)."""

    kind: Fault
    at: int = 0
    count: int = 1
    delay: float = 0.0
    gap: float = 0.03
    match: str | None = None
    """Fire at the first command with exactly this text instead of at the ``at``-th."""
    fired: bool = False

    def due(self, ordinal: int, text: str) -> bool:
        """Whether this command fault fires at command ``ordinal`` with ``text``."""
        if self.fired or self.kind in (Fault.CUT_BYTES, Fault.WH_NOISE):
            return False
        return text == self.match if self.match is not None else ordinal == self.at


@dataclass
class Executed:
    """A command the unit carried out: its text, whether it moved the arm, where to."""

    text: str
    motion: bool
    pose: Pose5 | None
    """Where the tool tip physically is afterwards (with the mounted tool)."""


@dataclass
class Out:
    """What the unit sends for one line: ``(delay before, bytes)`` pieces, or a cut."""

    pieces: list[tuple[float, bytes]] = field(default_factory=list)
    cut: bool = False


class Unreachable(Exception):
    """A pose or joint vector the arm cannot take."""


def fk(j: Pose5, tool: float) -> Pose5:
    """Tool-tip pose of joints ``j`` (reference §3)."""
    t1, t2, t3, t4, _t5 = (math.radians(v) for v in j)
    dg = WRIST + tool
    r = A2 * math.cos(t2) + A3 * math.cos(t2 + t3) + dg * math.cos(t2 + t3 + t4)
    z = D1 + A2 * math.sin(t2) + A3 * math.sin(t2 + t3) + dg * math.sin(t2 + t3 + t4)
    return (r * math.sin(t1), r * math.cos(t1), z, j[1] + j[2] + j[3], j[4])


def within(j: Pose5) -> bool:
    """Whether every joint is inside its limit."""
    return all(lo - 1e-6 <= v <= hi + 1e-6 for v, (lo, hi) in zip(j, LIMITS, strict=True))


def ik(pose: Pose5, tool: float) -> Pose5:
    """Joints for ``pose`` (reference §3, elbow up); :class:`Unreachable` if none."""
    x, y, z, p, r = pose
    dg = WRIST + tool
    t1 = math.degrees(math.atan2(x, y)) if (x or y) else 0.0
    pr = math.radians(p)
    rw = math.hypot(x, y) - dg * math.cos(pr)
    zw = z - D1 - dg * math.sin(pr)
    c3 = (rw * rw + zw * zw - A2 * A2 - A3 * A3) / (2 * A2 * A3)
    if abs(c3) > 1.0:
        raise Unreachable("out of reach")
    t3 = -math.acos(c3)
    t2 = math.atan2(zw, rw) - math.atan2(A3 * math.sin(t3), A2 + A3 * math.cos(t3))
    j = (t1, math.degrees(t2), math.degrees(t3), p - math.degrees(t2) - math.degrees(t3), r)
    if not within(j):
        raise Unreachable("past a joint limit")
    return j


_NUM = r"[+-]?[0-9]+(?:\.[0-9])?"
_SHAPES: dict[str, str] = {
    "NT": "", "OG": "", "IP": "", "DP": "", "GO": "", "GC": "", "RS": "", "NW": "",
    "WH": "", "ER": "",
    "MP": "n,n,n,n,n", "DW": "n,n,n", "MJ": "n,n,n,n,n", "PD": "i,n,n,n,n,n",
    "MO": "i[,f]", "MS": "i,i[,f]", "MC": "i,i", "HE": "i", "PC": "i[,i]", "PR": "i",
    "SP": "i[,a]", "TL": "n", "GP": "i,i,i", "TI": "i",
}  # fmt: skip
MOTIONS = ("NT", "OG", "MP", "DW", "MJ", "MO", "MS", "MC", "IP", "DP")


def _pattern(shape: str) -> re.Pattern[str]:
    parts = {"n": _NUM, "i": r"[+-]?[0-9]+", "f": "[OC]", "a": "[HL]"}
    required, _, optional = shape.partition("[,")
    body = r", ?".join(f"({parts[k]})" for k in required.split(",") if k)
    if optional:
        body += rf"(?:, ?({parts[optional.rstrip(']')]}))?"
    return re.compile(rf"([A-Z]{{2}}) ?{body}\Z" if body else r"([A-Z]{2})\Z")


_PATTERNS = {name: _pattern(shape) for name, shape in _SHAPES.items()}


def reply_field(v: float) -> str:
    """A WH/PR field as the unit writes it: ``+51``, ``-88.3``, ``+.5``."""
    text = f"{round(v, 1) + 0.0:+.1f}"
    if text.endswith(".0"):
        text = text[:-2]
    return text.replace("+0.", "+.").replace("-0.", "-.").replace("-0", "+0")


class StrictUnit:
    """The drive unit: its state, its faults and the log of every byte."""

    def __init__(self, config: StrictConfig | None = None, faults: list[Injected] | None = None):
        self.config = config or StrictConfig()
        self.faults = list(faults or [])
        self.log: list[tuple[str, bytes]] = []
        """Every byte in (``"in"``) and out (``"out"``), and ``"power"``/``"cut"`` events."""
        self.executed: list[Executed] = []
        self.history: list[Executed] = []
        """What the unit carried out, with a ``<power>`` entry at each power cycle."""
        self.errors: list[tuple[str, int, str]] = []
        self.commands = 0
        self.whs = 0
        self.bytes_in = 0
        self.busy_until = 0.0
        self._reply_fault: Injected | None = None
        self.joints: Pose5 = self.config.nest_joints
        self.hand_closed = False
        self.positions: dict[int, Pose5] = {}
        self.power_cycles = 0
        self._power_on()

    def _power_on(self) -> None:
        self.nested = False
        self.error = 0
        self.tool = self.config.power_on_tool
        self.speed = self.config.power_on_speed
        if not self.config.keep_memory:
            self.positions = {}
        self.pointer = 0

    def power_cycle(self) -> None:
        """Switch off and on: the arm stays, the unit forgets where it is."""
        self.power_cycles += 1
        self.log.append(("power", b""))
        self.history.append(Executed("<power>", False, None))
        self._power_on()

    def jog(self, dz: float) -> None:
        """Someone moves the arm with the teaching box (between runs)."""
        pose = list(fk(self.joints, self.tool))
        pose[2] += dz
        self.joints = ik((pose[0], pose[1], pose[2], pose[3], pose[4]), self.tool)
        self.log.append(("jog", b""))

    @property
    def pose(self) -> Pose5:
        """Where the unit reports the tool tip (with its TL)."""
        return fk(self.joints, self.tool)

    @property
    def tip(self) -> Pose5:
        """Where the tool tip physically is (with the mounted tool)."""
        return fk(self.joints, self.config.mounted_tool)

    def motions(self) -> list[Executed]:
        """The motions carried out, in order."""
        return [e for e in self.executed if e.motion]

    # --- bytes and lines -------------------------------------------------------------

    def byte_fault(self) -> bool:
        """Count one received byte; whether the link dies at it."""
        self.bytes_in += 1
        for f in self.faults:
            if f.kind is Fault.CUT_BYTES and not f.fired and self.bytes_in >= f.at:
                f.fired = True
                self.log.append(("cut", b""))
                return True
        return False

    def line(self, text: str) -> Out:
        """Handle one received line (terminator removed)."""
        if not text:
            return Out()
        if text in ("ER", "WH") or text.startswith("PR"):
            if text == "WH":
                self.whs += 1
                noise = next((f for f in self.faults if f.kind is Fault.WH_NOISE
                              and f.at <= self.whs and f.count > 0), None)  # fmt: skip
                if noise is not None:
                    noise.count -= 1
                    noise.fired = True
                    return Out([(0.0, GARBAGE + b"\r\n")])
            return self._query(text)
        self.commands += 1
        fault = next((f for f in self.faults if f.due(self.commands, text)), None)
        if fault is not None:
            fault.fired = True
            if fault.kind is Fault.POWER:
                self.power_cycle()
            elif fault.kind in (Fault.ERROR1, Fault.ERROR2):
                self._raise(text, 1 if fault.kind is Fault.ERROR1 else 2, "injected")
                return Out()
            elif fault.kind is Fault.NOISE_DURING:
                self._command(text)
                return Out([(0.0, GARBAGE + b"\r\n")])
            elif fault.kind is not Fault.CUT_AFTER:
                self._reply_fault = fault
        self._command(text)
        if fault is not None and fault.kind is Fault.CUT_AFTER:
            self.log.append(("cut", b""))
            return Out(cut=True)
        return Out()

    def _query(self, text: str) -> Out:
        if text == "ER":
            body = str(self.error).encode() + b"\r\n"
            fault, self._reply_fault = self._reply_fault, None
            if fault is None:
                return Out([(0.0, body)])
            if fault.kind is Fault.GARBAGE_BEFORE:
                return Out([(0.0, GARBAGE + b"\r\n"), (0.0, body)])
            if fault.kind is Fault.GARBAGE_INSTEAD:
                fault.count -= 1
                if fault.count > 0:
                    self._reply_fault = fault
                return Out([(0.0, GARBAGE + b"\r\n")])
            if fault.kind is Fault.NOISE_THEN_REPLY:
                return Out([(0.0, GARBAGE + b"\r\n"), (fault.gap, body)])
            return Out([(fault.delay, body)])  # LATE
        if text == "WH":
            values = self.pose if self.nested else (0.0,) * 5
        else:
            match = re.fullmatch(r"PR ?([0-9]+)", text)
            if match is None or not 1 <= int(match.group(1)) <= 629:
                self._raise(text, 2, "bad PR")
                return Out()
            values = self.positions.get(int(match.group(1)), (0.0,) * 5)
        return Out([(0.0, ",".join(reply_field(v) for v in values).encode() + b"\r\n")])

    def _raise(self, text: str, mode: int, why: str) -> None:
        if self.error != 1:
            self.error = mode
        self.errors.append((text, mode, why))

    # --- commands --------------------------------------------------------------------

    def _command(self, text: str) -> None:
        name = text[:2]
        pattern = _PATTERNS.get(name)
        match = pattern.fullmatch(text) if pattern is not None else None
        if match is None or name in ("WH", "ER"):
            self._raise(text, 2, "syntax")
            return
        if self.error == 1 or (
            self.error == 2
            and name != "RS"
            and (self.config.ignore_in_error == "all" or name in MOTIONS)
        ):
            return
        args = [a for a in match.groups()[1:] if a is not None]
        try:
            busy = self._run(name, args)
        except Unreachable as exc:
            self._raise(text, 2, str(exc))
            return
        moved = name in MOTIONS
        self.executed.append(Executed(text, moved, self.tip if moved else None))
        self.history.append(self.executed[-1])
        if busy > 0:
            self.busy_until = time.monotonic() + busy * self.config.time_scale

    def _run(self, name: str, a: list[str]) -> float:
        num = [float(v) for v in a if v not in ("O", "C", "H", "L")]
        if name in MOTIONS and name != "NT" and not self.nested:
            raise Unreachable("motion before NT")
        if name == "NT":
            self.nested = True
            return self._to_joints(self.config.nest_joints)
        if name == "OG":
            return self._to_joints(self.config.nest_joints)
        if name == "RS":
            if self.error == 2:
                self.error = 0
            return 0.0
        if name == "MP":
            return self._to_pose((num[0], num[1], num[2], num[3], num[4]))
        if name == "DW":
            x, y, z, p, r = self.pose
            return self._to_pose((x + num[0], y + num[1], z + num[2], p, r))
        if name == "MJ":
            goal = tuple(j + d for j, d in zip(self.joints, num, strict=True))
            target = (goal[0], goal[1], goal[2], goal[3], goal[4])
            if not within(target):
                raise Unreachable("past a joint limit")
            return self._to_joints(target)
        if name in ("MO", "MS"):
            n = self._number(num[0])
            target = self._defined(n)
            if a[-1] in ("O", "C"):
                self.hand_closed = a[-1] == "C"
            self.pointer = n
            if name == "MS":
                k = int(num[1])
                if not 1 <= k <= 99:
                    raise Unreachable("MS points out of range")
                start = self.pose
                for i in range(1, k + 1):
                    mid = tuple(s + (e - s) * i / k for s, e in zip(start, target, strict=True))
                    ik((mid[0], mid[1], mid[2], mid[3], mid[4]), self.tool)
                dist = math.dist(start[:3], target[:3])
                return max(self._to_pose(target), dist / self._path_speed())
            return self._to_pose(target)
        if name == "MC":
            first, last = self._number(num[0]), self._number(num[1])
            busy = 0.0
            for n in range(first, last + (1 if last >= first else -1), 1 if last >= first else -1):
                busy += self._to_pose(self._defined(n))
            return busy
        if name in ("IP", "DP"):
            n = self.pointer + (1 if name == "IP" else -1)
            busy = self._to_pose(self._defined(n))
            self.pointer = n
            return busy
        if name == "PD":
            self.positions[self._number(num[0])] = (num[1], num[2], num[3], num[4], num[5])
            return 0.0
        if name == "HE":
            if not self.nested:
                raise Unreachable("HE before NT")
            self.positions[self._number(num[0])] = self.pose
            return 0.0
        if name == "PC":
            first = self._number(num[0])
            last = self._number(num[1]) if len(num) > 1 else first
            for n in range(min(first, last), max(first, last) + 1):
                self.positions.pop(n, None)
            return 0.0
        if name == "NW":
            self.positions.clear()
            return 0.0
        if name == "SP":
            if not 0 <= num[0] <= 9 or "." in a[0]:
                raise Unreachable("SP out of range")
            self.speed = int(num[0])
            return 0.0
        if name == "TL":
            if not 0.0 <= num[0] <= 300.0 or ("." in a[0] and not self.config.tl_decimals):
                raise Unreachable("TL out of range")
            self.tool = num[0]  # the joints stay: the reported tool tip moves
            return 0.0
        if name == "GP":
            if not (0 <= num[0] <= 15 and 0 <= num[1] <= 15 and 0 <= num[2] <= 99):
                raise Unreachable("GP out of range")
            return 0.0
        if name in ("GO", "GC"):
            self.hand_closed = name == "GC"
            return 0.3
        if name == "TI":
            return num[0] * 0.1
        raise Unreachable(f"{name} not simulated")

    def _number(self, value: float) -> int:
        if value != int(value) or not 1 <= value <= 629:
            raise Unreachable("position number out of range")
        return int(value)

    def _defined(self, n: int) -> Pose5:
        if n not in self.positions:
            raise Unreachable(f"position {n} undefined")
        return self.positions[n]

    def _factor(self) -> float:
        return (self.speed + 1) / 10.0

    def _path_speed(self) -> float:
        return PATH_SPEED * self._factor()

    def _to_pose(self, pose: Pose5) -> float:
        return self._to_joints(ik(pose, self.tool))

    def _to_joints(self, goal: Pose5) -> float:
        busy = max(
            abs(g - j) / (w * self._factor())
            for g, j, w in zip(goal, self.joints, JOINT_SPEED, strict=True)
        )
        self.joints = goal
        return busy


# --- serving on a pseudo-terminal -----------------------------------------------------------

_BAUD = {getattr(termios, f"B{r}"): r for r in (300, 600, 1200, 2400, 4800, 9600, 19200)}
_PARKED = (termios.B38400, termios.B57600)


class StrictServer:
    """Serve a :class:`StrictUnit` on a new pty; ``path`` is the device the host opens.

    A Linux pty cannot hold 7E2 and glibc refuses a setup that changes nothing it keeps,
    so after each host setup the server notes the host's baud rate and parks the line at
    a speed no host asks for (then every later host setup is a change)."""

    def __init__(self, unit: StrictUnit) -> None:
        self.unit = unit
        self._master, self._slave = os.openpty()
        self.path = os.ttyname(self._slave)
        attrs = termios.tcgetattr(self._slave)
        attrs[0] = attrs[1] = attrs[3] = 0
        attrs[6][termios.VMIN] = 0
        attrs[6][termios.VTIME] = 0
        termios.tcsetattr(self._slave, termios.TCSANOW, attrs)
        self._park()
        self.host_baud: int | None = None
        self._stop = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._serve, daemon=True)

    def __enter__(self) -> StrictServer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def url(self, query: str = "") -> str:
        """``movemaster:///dev/pts/N`` (with ``query``)."""
        return f"movemaster://{self.path}" + (f"?{query}" if query else "")

    def _park(self) -> None:
        with contextlib.suppress(OSError, termios.error):
            attrs = termios.tcgetattr(self._master)
            attrs[4] = attrs[5] = _PARKED[0]
            termios.tcsetattr(self._master, termios.TCSANOW, attrs)

    def _watch_line(self) -> None:
        with contextlib.suppress(OSError, termios.error):
            speed = termios.tcgetattr(self._master)[4]
            if speed not in _PARKED:
                self.host_baud = _BAUD.get(speed, -1)
                self._park()

    def _serve(self) -> None:
        buffer = b""
        try:
            while not self._stop.is_set():
                self._watch_line()
                if time.monotonic() < self.unit.busy_until:
                    # Flow control: what the host sent waits until the motion is over.
                    self._stop.wait(min(0.005, self.unit.busy_until - time.monotonic()))
                    continue
                if b"\r" in buffer or b"\n" in buffer:
                    cut = min(i for i in (buffer.find(b"\r"), buffer.find(b"\n")) if i >= 0)
                    line, buffer = buffer[:cut], buffer[cut + 1 :]
                    if self.host_baud != self.unit.config.baudrate:
                        continue  # framing errors: nothing the unit can read
                    out = self.unit.line(line.decode("ascii", "replace"))
                    if out.cut:
                        return
                    for delay, data in out.pieces:
                        if delay and self._stop.wait(delay):
                            return
                        self.unit.log.append(("out", data))
                        with contextlib.suppress(OSError):
                            os.write(self._master, data)
                    continue
                ready, _, _ = select.select([self._master], [], [], 0.005)
                if not ready:
                    continue
                try:
                    chunk = os.read(self._master, 1)
                except OSError:
                    time.sleep(0.005)
                    continue
                self.unit.log.append(("in", chunk))
                if self.unit.byte_fault():
                    return
                buffer += chunk
        finally:
            self._close()

    def _close(self) -> None:
        if not self._closed:
            self._closed = True
            for fd in (self._master, self._slave):
                with contextlib.suppress(OSError):
                    os.close(fd)

    def stop(self) -> None:
        """Stop serving and close the pty."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        self._close()
