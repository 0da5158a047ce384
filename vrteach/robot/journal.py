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

``role`` is ``program`` (a command of the program), ``prepare`` (the preamble's
settings, such as ``TL``, and an ``NT`` the program lacks), ``query`` (a WH the
host asked: its ``pose`` is a reading), ``check`` (a resume's WH comparison
reading, never taken as the last confirmed pose), ``recover`` (RS, NT while
resuming), ``restore`` (settings, positions and the pose re-established after
a power cycle) or ``backoff`` (the retreat after a force-torque guard tripped).
A resume settles an unconfirmed command by writing ``done`` (``confirmed``:
``WH`` or ``PR``) or ``not-run`` for its ``seq``. A crash can at worst leave a partial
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
    """A journal file; every :meth:`write` reaches the disk before it returns.

    A new journal (``header`` given) is only *created* when the first command is about
    to go out (the first ``sent`` record): until then its records are held in memory, so
    a run that fails before sending anything (a wrong port, a refusal) leaves no file.
    It never replaces an existing file unless ``overwrite`` (the CLI's ``--new-journal``);
    without it an existing path is refused at once, before any port is opened. A journal
    opened to resume (no ``header``) is appended to. Nothing is ever rewritten.
    """

    def __init__(
        self, path: str | Path, header: dict[str, Any] | None = None, *, overwrite: bool = False
    ) -> None:
        self.path = Path(path)
        self.overwrite = overwrite
        self._file: IO[str] | None = None
        self._pending: list[str] = []
        if header is None:
            self._file = self._open("a")
            return
        if self.path.exists() and not overwrite:
            raise JournalError(
                f"journal {str(self.path)!r} already exists; it may hold an interrupted run",
                code="robot/journal-exists",
                hint=f"continue that run with --resume {self.path}, or start afresh "
                "with --new-journal (the old journal is then replaced)",
            )
        if not self.path.parent.is_dir():
            raise JournalError(
                f"cannot create journal {str(self.path)!r}: no folder {str(self.path.parent)!r}",
                code="robot/journal",
            )
        self._pending.append(self._line({"format": FORMAT, **header}))

    @property
    def created(self) -> bool:
        """Whether the file exists (a new journal: once a command was about to be sent)."""
        return self._file is not None

    def _open(self, mode: str) -> IO[str]:
        try:
            return self.path.open(mode, encoding="utf-8")
        except OSError as exc:
            raise JournalError(
                f"cannot open journal {str(self.path)!r}: {exc.strerror}", code="robot/journal"
            ) from None

    @staticmethod
    def _line(record: dict[str, Any]) -> str:
        return json.dumps(record, sort_keys=True, separators=(",", ":")) + "\n"

    def write(self, record: dict[str, Any], *, sync: bool = True) -> None:
        """Append one record, flushed to the OS; with ``sync`` also fsynced (with every
        record before it). The executor syncs before each command goes out, so a
        command's outcome and the next command's ``sent`` reach the disk in one fsync."""
        if self._file is None:
            self._pending.append(self._line(record))
            if record.get("state") != "sent":
                return
            # The first command is about to go out: now the journal exists.
            self._file = self._open("w" if self.overwrite else "x")
            text = "".join(self._pending)
            self._pending = []
            sync = True
        else:
            text = self._line(record)
        try:
            self._file.write(text)
            self._file.flush()
            if sync:
                os.fsync(self._file.fileno())
        except OSError as exc:
            raise JournalError(
                f"cannot write journal {str(self.path)!r}: {exc.strerror}", code="robot/journal"
            ) from None

    def close(self) -> None:
        """Sync and close the file (idempotent); a journal never created stays uncreated."""
        if self._file is not None and not self._file.closed:
            try:
                self._file.flush()
                os.fsync(self._file.fileno())
            except OSError:
                pass
            self._file.close()
        self._pending = []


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
            c["command"]
            for c in self.commands()
            if c["state"] == "done" and c["role"] not in ("query", "check")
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
