"""The run journal: JSON Lines, one record a line, flushed as written.

The first line is a header naming the format and holding the program. Then,
for every command, a ``sent`` record is on disk — fsynced, together with the
previous command's outcome — *before* the command goes on the wire, and a
``done`` (or ``failed`` / ``unknown``) record follows after its ``ER``::

    {"format": "vrteach-robot-journal/1", "program": {...}, "url": "sim://"}
    {"event": "start", "run": 1}
    {"seq": 1, "run": 1, "index": 0, "step": 0, "attempt": 0, "role": "program",
     "command": "NT", "state": "sent"}
    {"seq": 1, "state": "done", "reply": null, "error": 0, "pose": [0.0, 160.0, ...]}
    {"index": 0, "state": "complete"}
    ...
    {"event": "finished", "run": 1}

``role`` is ``program`` (a command of the program), ``query`` (a WH the host
asked), ``recover`` (RS, NT while resuming), ``restore`` (settings, positions
and the pose re-established after a power cycle) or ``backoff`` (the retreat
after a force-torque guard tripped). A crash can at worst leave a partial
last line; :func:`read_journal` ignores it and says so.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from vrteach.robot.errors import JournalError

FORMAT = "vrteach-robot-journal/1"


class Journal:
    """An open journal file; every :meth:`write` reaches the disk before it returns."""

    def __init__(self, path: str | Path, header: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        try:
            if header is not None:
                self._file: IO[str] = self.path.open("w", encoding="utf-8")
            else:
                self._file = self.path.open("a", encoding="utf-8")
        except OSError as exc:
            raise JournalError(
                f"cannot open journal {str(self.path)!r}: {exc.strerror}", code="robot/journal"
            ) from None
        if header is not None:
            self.write({"format": FORMAT, **header})

    def write(self, record: dict[str, Any], *, sync: bool = True) -> None:
        """Append one record, flushed to the OS; with ``sync`` also fsynced (with every
        record before it). The executor syncs before each command goes out, so a
        command's outcome and the next command's ``sent`` reach the disk in one fsync."""
        line = json.dumps(record, sort_keys=True, separators=(",", ":"))
        try:
            self._file.write(line + "\n")
            self._file.flush()
            if sync:
                os.fsync(self._file.fileno())
        except OSError as exc:
            raise JournalError(
                f"cannot write journal {str(self.path)!r}: {exc.strerror}", code="robot/journal"
            ) from None

    def close(self) -> None:
        """Sync and close the file (idempotent)."""
        if not self._file.closed:
            try:
                self._file.flush()
                os.fsync(self._file.fileno())
            except OSError:
                pass
            self._file.close()


@dataclass
class JournalData:
    """A journal read back: the header, the records in order, and notes on damage."""

    header: dict[str, Any]
    records: list[dict[str, Any]]
    notes: list[str] = field(default_factory=list)

    def commands(self) -> list[dict[str, Any]]:
        """One merged mapping per command (``sent`` fields plus its outcome), by seq."""
        merged: dict[int, dict[str, Any]] = {}
        for record in self.records:
            seq = record.get("seq")
            if not isinstance(seq, int):
                continue
            if record.get("state") == "sent":
                merged[seq] = dict(record)
            elif seq in merged:
                merged[seq].update(record)
        return [merged[k] for k in sorted(merged)]

    def confirmed(self) -> list[str]:
        """The commands the controller confirmed, in order (all roles)."""
        return [c["command"] for c in self.commands() if c["state"] == "done"]

    def confirmed_executed(self) -> list[str]:
        """The confirmed commands a controller carries out (queries left out), in order."""
        return [
            c["command"] for c in self.commands() if c["state"] == "done" and c["role"] != "query"
        ]

    def runs(self) -> int:
        """How many runs (the first and each resume) the journal holds."""
        return sum(1 for r in self.records if r.get("event") == "start")


def read_journal(path: str | Path) -> JournalData:
    """Read a journal; :class:`JournalError` when it is not one."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise JournalError(
            f"cannot read journal {str(path)!r}: {exc.strerror}", code="robot/journal"
        ) from None
    lines = text.split("\n")
    notes: list[str] = []
    records: list[dict[str, Any]] = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if number == len(lines):
                notes.append(f"line {number} is incomplete (the run stopped while writing it)")
                break
            raise JournalError(
                f"{path}:{number}: not a journal record", code="robot/journal"
            ) from None
        if not isinstance(record, dict):
            raise JournalError(f"{path}:{number}: not a journal record", code="robot/journal")
        records.append(record)
    if not records or records[0].get("format") != FORMAT:
        raise JournalError(
            f"{path}: not a vrteach robot journal (expected a {FORMAT!r} header)",
            code="robot/journal",
        )
    return JournalData(records[0], records[1:], notes)
