"""The simulated controller on a real pseudo-terminal.

:class:`PtyServer` opens a pty pair, serves a :class:`Controller` on the
master side in a thread and gives the slave's device path to the host, which
opens it with pyserial exactly as it would open ``/dev/ttyUSB0``. Lines end
with CR, LF or CRLF on the way in; replies end with CRLF.

A Linux pty cannot hold 7 data bits or parity: it accepts the settings and
reads back 8N1, and glibc then rejects (EINVAL) a later setup that changes
nothing the pty keeps — a reopen or a second settings change at 7E2. The
server therefore keeps setting the line's baud rate to one the host did not
ask for, so every host setup changes the speed and is accepted.
"""

from __future__ import annotations

import contextlib
import logging
import os
import select
import termios
import threading
import time

from vrteach.robot.movemaster.simulator import Controller

log = logging.getLogger("vrteach.robot")

_SPEEDS = (termios.B38400, termios.B19200)


class PtyServer:
    """Serve ``controller`` on a new pseudo-terminal until :meth:`stop` or :meth:`cut`."""

    def __init__(self, controller: Controller, *, poll: float = 0.02) -> None:
        self.controller = controller
        self.poll = poll
        self._master, self._slave = os.openpty()
        self.path = os.ttyname(self._slave)
        """The device the host opens (``/dev/pts/N``)."""
        self._raw(self._slave)
        self._stop = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._serve, name="rv-m1-sim", daemon=True)

    def start(self) -> PtyServer:
        """Start serving; returns ``self``."""
        self._thread.start()
        return self

    def __enter__(self) -> PtyServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @staticmethod
    def _raw(fd: int) -> None:
        attrs = termios.tcgetattr(fd)
        attrs[0] = 0  # iflag: no CR/LF translation, no flow control
        attrs[1] = 0  # oflag: no output processing (CRLF stays CRLF)
        attrs[3] = 0  # lflag: no echo, no canonical mode
        attrs[6][termios.VMIN] = 0
        attrs[6][termios.VTIME] = 0
        termios.tcsetattr(fd, termios.TCSANOW, attrs)

    def _unpin_speed(self) -> None:
        with contextlib.suppress(OSError, termios.error):
            attrs = termios.tcgetattr(self._master)
            if attrs[4] not in _SPEEDS or attrs[5] not in _SPEEDS:
                attrs[4] = attrs[5] = _SPEEDS[0]
                termios.tcsetattr(self._master, termios.TCSANOW, attrs)

    def _serve(self) -> None:
        buffer = b""
        try:
            while not self._stop.is_set():
                self._unpin_speed()
                ready, _, _ = select.select([self._master], [], [], self.poll)
                if not ready:
                    continue
                try:
                    chunk = os.read(self._master, 4096)
                except OSError:
                    # EIO: no host has the slave open right now; wait for one.
                    time.sleep(self.poll)
                    continue
                buffer += chunk
                while True:
                    cut = min(
                        (i for i in (buffer.find(b"\r"), buffer.find(b"\n")) if i >= 0), default=-1
                    )
                    if cut < 0:
                        break
                    line, buffer = buffer[:cut], buffer[cut + 1 :]
                    if not self._line(line.decode("ascii", "replace")):
                        return
        finally:
            self._close()

    def _line(self, line: str) -> bool:
        response = self.controller.handle(line)
        if response.cut:
            log.info("simulated link cut at %r", line)
            return False
        scale = self.controller.config.time_scale
        wait = response.busy * scale + response.delay
        # Like the arm's flow control: nothing more is read until the motion ends.
        if wait > 0 and self._stop.wait(wait):
            return False
        if response.reply is not None:
            try:
                os.write(self._master, response.reply.encode("ascii", "replace") + b"\r\n")
            except OSError:
                return True
        return True

    def cut(self) -> None:
        """Pull the cable: close the line under the host's feet."""
        self._stop.set()
        self._close()

    def _close(self) -> None:
        if self._closed:
            return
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
