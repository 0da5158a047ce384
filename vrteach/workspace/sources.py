"""Server-side sample sources: a live serial glove feeding a session.

:class:`GloveFeed` reads a :class:`~vrteach.teach.live.LiveGlove` in a thread and
hands each sample to the server's event loop, where the session takes it exactly
as it takes the page's samples and the replies go to every page. The glove's
clock is re-based so that the recording stays one regular stream: time starts
at 0 and, after an undo cut the recording back, continues from the last kept
sample (the hand itself is wherever the operator's hand now is).
"""

from __future__ import annotations

import asyncio
import logging
import threading
from typing import Any

from vrteach.lang.errors import VrteachError
from vrteach.teach.glove import Sample
from vrteach.teach.live import LiveGlove
from vrteach.workspace.protocol import error_message, message
from vrteach.workspace.server import WorkspaceServer
from vrteach.workspace.session import Session

log = logging.getLogger("vrteach.workspace")


class GloveFeed:
    """Feeds a session from a live glove (see the module documentation)."""

    def __init__(self, glove: LiveGlove, session: Session, server: WorkspaceServer) -> None:
        self.glove = glove
        self.session = session
        self.server = server
        self.offset: float | None = None
        self.epoch = session.epoch
        self.count = 0
        self.stopped = threading.Event()
        self.thread: threading.Thread | None = None
        session.source = self.describe()

    def describe(self) -> str:
        """What the page shows as the source."""
        return f"glove {self.glove.name}"

    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        """Start reading in a thread; samples are handled on ``loop``."""
        self.thread = threading.Thread(target=self._read, args=(loop,), daemon=True)
        self.thread.start()

    def stop(self) -> None:
        """Stop reading: close the port (the blocked read ends) and wait for the thread."""
        self.stopped.set()
        self.glove.close()
        if self.thread is not None:
            self.thread.join(5)

    def _read(self, loop: asyncio.AbstractEventLoop) -> None:
        try:
            for sample in self.glove.samples(idle=None):
                if self.stopped.is_set():
                    return
                done = asyncio.run_coroutine_threadsafe(self.feed(sample), loop)
                done.result()
        except VrteachError as exc:
            if self.stopped.is_set():
                return
            text = exc.render()
            log.error("glove: %s", text)
            reply = message("error", code="workspace/glove", message=f"the glove stopped: {text}")
            asyncio.run_coroutine_threadsafe(self.server.broadcast(reply), loop)

    def stamp(self, sample: Sample) -> Sample:
        """The sample on the session's clock (see the module documentation)."""
        s = self.session
        if self.offset is None or self.epoch != s.epoch:
            last = s.samples[-1].t if s.samples else -1.0 / s.header.rate_hz
            self.offset = sample.t - (last + 1.0 / s.header.rate_hz)
            self.epoch = s.epoch
        return Sample(sample.t - self.offset, sample.pos, sample.rot, sample.fingers)

    async def feed(self, sample: Sample) -> None:
        """Take one glove sample into the session; broadcast the replies."""
        replies: list[dict[str, Any]]
        try:
            replies = self.session.push_sample(self.stamp(sample))
        except VrteachError as exc:
            replies = [error_message(exc)]
        self.count += 1
        for reply in replies:
            await self.server.broadcast(reply)
