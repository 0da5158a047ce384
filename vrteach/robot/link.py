"""The RV-M1 serial protocol on the host side: line transport, ER sync, errors.

Two layers, as in pyserial's ``serial.threaded``:

* a *transport* moves lines: :class:`SerialTransport` opens a port with
  pyserial (9600 baud, 7 data bits, even parity, 2 stop bits by default) and
  a reader thread splits what arrives into lines, so replies are waited for,
  never polled; :class:`LoopTransport` hands lines straight to an in-process
  simulated controller.
* :class:`Link` speaks the protocol: it sends ``CMD args`` + CR, reads the one
  reply line of a query, then sends ``ER`` — the sync point, whose reply only
  comes once the arm has finished — and raises :class:`ControllerError` for
  Error Mode I (1, hardware) and II (2, command or position), naming the command.

A garbled ``ER`` reply is asked again (``ER`` is harmless to repeat) up to
``er_retries`` times; a timeout or a dead port is a :class:`LinkError` and the
link is closed, because a late reply could otherwise be taken for the next one.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
from dataclasses import dataclass
from typing import Any, Protocol

import serial

from vrteach.robot.commands import Command, Kind, parse_error_state, parse_pose
from vrteach.robot.errors import ControllerError, LinkError, ReplyError
from vrteach.robot.kinematics import Pose
from vrteach.robot.movemaster.simulator import Controller

log = logging.getLogger("vrteach.robot")

try:  # termios errors (tcdrain on a dead pty) are not OSErrors; Windows has no termios
    import termios

    _PORT_ERRORS: tuple[type[BaseException], ...] = (
        serial.SerialException,
        OSError,
        termios.error,
    )
except ImportError:  # pragma: no cover
    _PORT_ERRORS = (serial.SerialException, OSError)
# pyserial's read on a port closed under it can also raise these.
_READ_ERRORS: tuple[type[BaseException], ...] = (*_PORT_ERRORS, TypeError, AttributeError)


@dataclass(frozen=True, slots=True)
class LineSettings:
    """Serial line settings; the RV-M1's defaults (its DIP switches can choose others)."""

    baudrate: int = 9600
    bytesize: int = 7
    parity: str = "E"
    stopbits: float = 2
    rtscts: bool = True
    """Hardware flow control. The arm drops its RTS (the host's CTS) while it executes a
    command, so the ``ER`` that follows waits in the host's UART until the command is done;
    sending during execution is an error on the arm's side."""
    xonxoff: bool = False

    def chars_per_second(self) -> float:
        """Characters per second on the wire (start bit + data + parity + stop bits)."""
        bits = 1 + self.bytesize + (0 if self.parity == "N" else 1) + self.stopbits
        return self.baudrate / bits


class Transport(Protocol):
    """Moves text lines to and from the controller."""

    def send(self, line: str) -> None:
        """Write one line (the transport adds the CR)."""

    def receive(self, timeout: float) -> str:
        """The next received line without its terminator; LinkError on timeout or failure."""

    def discard(self) -> None:
        """Drop any received lines not yet read."""

    def close(self) -> None:
        """Release the port."""


_CLOSED = object()


class SerialTransport:
    """A pyserial port with a reader thread that turns bytes into lines."""

    def __init__(self, port: str, settings: LineSettings = LineSettings()) -> None:
        self.port_name = port
        self.settings = settings
        try:
            # Every setting is given here, once: changing one later reconfigures the port,
            # which a pseudo-terminal may refuse (see movemaster.ptyserver).
            self._port: Any = serial.serial_for_url(
                port,
                baudrate=settings.baudrate,
                bytesize=settings.bytesize,
                parity=settings.parity,
                stopbits=settings.stopbits,
                rtscts=settings.rtscts,
                xonxoff=settings.xonxoff,
                timeout=0.05,
                write_timeout=5.0,
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError(
                f"cannot open serial port {port!r}: {exc}",
                code="robot/port",
                hint="check the device path, its permissions (the dialout group) and the cable",
            ) from None
        self._lines: queue.Queue[object] = queue.Queue()
        self._failure: str | None = None
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._read, name="rv-m1-reader", daemon=True)
        self._reader.start()
        self.bytes_written = 0

    def _read(self) -> None:
        buffer = b""
        while not self._stop.is_set():
            try:
                chunk = self._port.read(self._port.in_waiting or 1)
            except _READ_ERRORS as exc:
                if not self._stop.is_set():
                    log.info("serial read failed: %s", exc)
                    self._failure = "the serial link was cut (the port stopped answering)"
                    self._lines.put(_CLOSED)
                return
            if not chunk:
                continue
            buffer += chunk
            while b"\n" in buffer:
                line, buffer = buffer.split(b"\n", 1)
                self._lines.put(line.rstrip(b"\r").decode("ascii", "replace"))

    def send(self, line: str) -> None:
        """Write ``line`` + CR."""
        if self._failure is not None:
            raise LinkError(self._failure, code="robot/link-cut")
        data = line.encode("ascii") + b"\r"
        try:
            self._port.write(data)
            self._port.flush()
        except _PORT_ERRORS as exc:
            log.info("serial write failed: %s", exc)
            raise LinkError(
                "the serial link was cut (the port refused a write)", code="robot/link-cut"
            ) from None
        self.bytes_written += len(data)

    def receive(self, timeout: float) -> str:
        """The next line; LinkError after ``timeout`` seconds or when the port died."""
        try:
            item = self._lines.get(timeout=timeout)
        except queue.Empty:
            raise LinkError(f"no reply within {timeout:g} s", code="robot/timeout") from None
        if item is _CLOSED:
            self._lines.put(_CLOSED)
            raise LinkError(self._failure or "the serial port closed", code="robot/link-cut")
        assert isinstance(item, str)
        return item

    def discard(self) -> None:
        """Drop unread lines (and whatever pyserial buffered)."""
        with contextlib.suppress(*_PORT_ERRORS):
            self._port.reset_input_buffer()
        while True:
            try:
                item = self._lines.get_nowait()
            except queue.Empty:
                return
            if item is _CLOSED:
                self._lines.put(_CLOSED)
                return

    def close(self) -> None:
        """Stop the reader and close the port."""
        self._stop.set()
        with contextlib.suppress(*_PORT_ERRORS):
            self._port.close()
        self._reader.join(timeout=1.0)


class LoopTransport:
    """Lines straight to an in-process :class:`Controller` (the ``sim://`` backend)."""

    def __init__(self, controller: Controller) -> None:
        self.controller = controller
        self._replies: list[str] = []
        self._closed = False
        self.bytes_written = 0

    def send(self, line: str) -> None:
        """Hand the line to the controller; keep its reply, if any."""
        if self._closed:
            raise LinkError("the simulated link is closed", code="robot/link-cut")
        self.bytes_written += len(line) + 1
        response = self.controller.handle(line)
        if response.cut:
            self._closed = True
            raise LinkError("the simulated link was cut", code="robot/link-cut")
        if response.reply is not None:
            self._replies.append(response.reply)

    def receive(self, timeout: float) -> str:
        """The oldest reply not yet read."""
        if self._replies:
            return self._replies.pop(0)
        if self._closed:
            raise LinkError("the simulated link was cut", code="robot/link-cut")
        raise LinkError(f"no reply within {timeout:g} s", code="robot/timeout")

    def discard(self) -> None:
        """Forget unread replies."""
        self._replies.clear()

    def close(self) -> None:
        """Nothing to release."""
        self._closed = True


@dataclass(frozen=True, slots=True)
class Exchange:
    """One command's round trip: its reply line (queries) and the ER digit read after it."""

    command: str
    reply: str | None
    error: int


ERROR_TEXT = {
    1: "Error Mode I (hardware error)",
    2: "Error Mode II (command or position error)",
}


class Link:
    """The RV-M1 protocol over a transport: command, optional reply, ``ER``.

    Every reply is paired with its request. A reply line that does not have the shape
    asked for (line noise, or a late reply to an earlier request) is never taken for the
    next one: the link *resynchronises* — it sends a marker query whose reply has the
    other shape (``WH`` when a digit was awaited, ``ER`` when a pose was), reads and drops
    every line until the marker's reply, and only then asks the question again. At most
    ``er_retries`` resynchronisations per reply.

    Waits follow what is queued ahead of a reply: a command sent with its expected busy
    time (``busy``, seconds, from the speed and the distance) adds it, and the next reply
    is awaited for ``timeout`` + ``slack`` × that (at most ``motion_timeout``). A motion
    whose time is unknown is awaited for ``motion_timeout``.
    """

    def __init__(
        self,
        transport: Transport,
        *,
        timeout: float = 2.0,
        motion_timeout: float = 120.0,
        er_retries: int = 2,
        slack: float = 2.0,
        settings: LineSettings | None = None,
    ) -> None:
        self.transport = transport
        self.timeout = timeout
        self.motion_timeout = motion_timeout
        self.er_retries = er_retries
        self.slack = slack
        self.settings = settings
        self.closed = False
        self._flushed = False
        self._queued = 0.0
        self._unknown = False
        self._override: float | None = None
        self.heard = False
        """Whether any line at all has come from the controller on this link."""
        self.resyncs = 0
        """How many times replies were resynchronised (a marker query sent)."""

    def queue(self, seconds: float | None) -> None:
        """Note that the controller may still be busy for ``seconds`` (``None``: unknown),
        e.g. with a motion sent before this link was opened."""
        if seconds is None:
            self._unknown = True
        else:
            self._queued += seconds

    def _wait(self) -> float:
        if self._override is not None:
            return self._override
        if self._unknown:
            return self.motion_timeout
        if self._queued <= 0.0:
            return self.timeout
        return min(self.motion_timeout, self.timeout + self.slack * self._queued)

    def _line_hint(self) -> str:
        settings = self.settings or LineSettings()
        parity = {"N": "no", "E": "even", "O": "odd", "M": "mark", "S": "space"}.get(
            settings.parity, settings.parity
        )
        return (
            "no reply at all came on this line: check the line settings "
            f"(baud rate {settings.baudrate}, {settings.bytesize} data bits, {parity} parity, "
            f"{settings.stopbits:g} stop bits, rtscts={'on' if settings.rtscts else 'off'}) "
            "against the drive unit's switches, the cable, and that the unit is on "
            "with the teaching box switched OFF; then `vrteach run --resume JOURNAL`"
        )

    def _fail(self, exc: LinkError, command: str) -> LinkError:
        self.close()
        if exc.code == "robot/timeout" and not self.heard:
            hint = self._line_hint()
        else:
            hint = (
                "the command may or may not have run; `vrteach run --resume JOURNAL` "
                "checks the pose with WH and continues"
            )
        return LinkError(
            f"{exc.message} (after {command!r})", command=command, code=exc.code, hint=hint
        )

    def _send(self, text: str) -> None:
        if self.closed:
            raise LinkError("the link is closed", command=text, code="robot/link-cut")
        if not self._flushed:
            # A leading CR ends any partial line the controller may hold.
            self.transport.send("")
            self._flushed = True
        self.transport.send(text)

    def _receive(self) -> str:
        line = self.transport.receive(self._wait())
        self.heard = True
        return line

    def _answered(self) -> None:
        # The controller answers in order: a valid reply means all before it has finished
        # (line noise proves nothing, so only a parsed reply clears the queue).
        self._queued = 0.0
        self._unknown = False

    def raw(self, text: str, *, reply: bool, timeout: float | None = None) -> str | None:
        """Send one line; read one reply line when ``reply``. No ER, no checks (the console)."""
        try:
            self._send(text)
            if not reply:
                return None
            line = self.transport.receive(timeout or self._wait())
            self.heard = True
            return line
        except LinkError as exc:
            raise self._fail(exc, text) from None

    def exchange(
        self, command: Command, *, timeout: float | None = None, busy: float | None = None
    ) -> Exchange:
        """Send ``command``, read its reply if it is a query, then ``ER``.

        ``busy`` is how long the controller is expected to be busy with it (seconds;
        ``None``: unknown, which for a motion means waiting up to ``motion_timeout``). Raises
        :class:`ControllerError` when ``ER`` is not 0 and :class:`LinkError` on a
        timeout, a dead port or replies that stay garbled.
        """
        text = command.text()
        try:
            self._send(text)
            self._override = timeout
            if command.kind is Kind.MOTION and busy is None:
                self._unknown = True
            else:
                self.queue(busy or 0.0)
            reply: str | None = None
            if command.spec.reply is not None and command.line is None:
                shape = "pose" if command.spec.reply == "pose" else "digit"
                reply = self._ask(text, shape, text, send=False)
            error = int(self._ask("ER", "digit", text, send=True))
        except LinkError as exc:
            if exc.command is not None:
                raise
            raise self._fail(exc, text) from None
        finally:
            self._override = None
        if error:
            hint = (
                "send RS to reset Error Mode II (the run stops; resume continues after RS)"
                if error == 2
                else "a hardware fault (servo, encoder, emergency stop, cable): fix it and "
                "power-cycle the controller, then resume"
            )
            raise ControllerError(
                f"{ERROR_TEXT[error]} after {text!r}", mode=error, command=text, hint=hint
            )
        return Exchange(text, reply, error)

    def _ask(self, request: str, shape: str, context: str, *, send: bool) -> str:
        """Send ``request`` (when ``send``; else it was just sent) and read its
        reply of ``shape`` (``"pose"`` or ``"digit"``), resynchronising on a bad one."""
        if send:
            self._send(request)
        for attempt in range(self.er_retries + 1):
            line = self._receive()
            try:
                parsed = _parsed(line, shape, request)
            except ReplyError as exc:
                if attempt == self.er_retries:
                    self.close()
                    raise LinkError(
                        f"{exc.message} (after {context!r})",
                        command=context,
                        code="robot/bad-reply",
                        hint="the replies stay garbled: check the line settings (baud rate, "
                        "data bits, parity, stop bits) and the cable, then resume",
                    ) from None
                log.warning(
                    "garbled reply %r to %r (after %r); resynchronising", line, request, context
                )
                self._resync(shape, context)
                self._send(request)
                continue
            self._answered()
            return parsed
        raise AssertionError("unreachable")  # pragma: no cover

    def _resync(self, stale: str, context: str) -> None:
        """Send a marker query whose reply cannot be mistaken for a late ``stale`` one and
        drop every line up to its reply: afterwards no reply is outstanding."""
        self.resyncs += 1
        marker, shape = ("WH", "pose") if stale == "digit" else ("ER", "digit")
        for _attempt in range(self.er_retries + 1):
            self._send(marker)
            for _line in range(8):
                line = self._receive()
                try:
                    _parsed(line, shape, marker)
                except ReplyError:
                    continue
                self._answered()
                return
        self.close()
        raise LinkError(
            f"the replies do not come back in step (after {context!r})",
            command=context,
            code="robot/bad-reply",
            hint="check the line settings (baud rate, data bits, parity, stop bits) and the "
            "cable, then resume",
        )

    def where(self) -> Pose:
        """The current pose, by ``WH``."""
        exchange = self.exchange(Command("WH"))
        assert exchange.reply is not None
        return parse_pose(exchange.reply, "WH")

    def close(self) -> None:
        """Close the transport (idempotent)."""
        if not self.closed:
            self.closed = True
            self.transport.close()


def _parsed(line: str, shape: str, command: str) -> str:
    """``line`` when it is a reply of ``shape``; :class:`ReplyError` otherwise."""
    if shape == "pose":
        parse_pose(line, command.split()[0] if command else "WH")
        return line
    return str(parse_error_state(line))
