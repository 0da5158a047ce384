"""Which rule files a command loads: one model for ``expand``, ``check``, ``repl`` and ``teach``.

* nothing given: the shipped ``parts.vrl``, ``movemaster.vrl`` and ``assembly.vrl``;
* ``--with FILE`` (repeatable): FILE on top of all of them — a file of new
  verbs, or of ``(replaces)`` rules and ``extend-class`` forms that change
  shipped ones;
* ``--rules FILE`` (repeatable): FILE *instead of* ``assembly.vrl`` (the part
  classes and primitives stay), e.g. ``--rules assembly --rules mine.vrl``;
* ``--bare``: not even the part classes and primitives (needs ``--rules``).

``--rules`` and ``--with`` may be combined: the shipped base, the ``--rules``
files, then the ``--with`` files.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from vrteach.lang.errors import UserError

__all__ = ["RuleChoice", "RuleChoiceError"]


class RuleChoiceError(UserError):
    """Options that choose no rule files, or contradict each other."""


@dataclass(frozen=True, slots=True)
class RuleChoice:
    """The rule files of a command line: ``--rules``, ``--with`` and ``--bare``."""

    rules: tuple[str | Path, ...] = ()
    with_files: tuple[str | Path, ...] = ()
    bare: bool = False

    @classmethod
    def of(
        cls,
        rules: Sequence[str | Path] = (),
        with_files: Sequence[str | Path] = (),
        *,
        bare: bool = False,
    ) -> RuleChoice:
        """A choice, checked: ``--bare`` needs ``--rules`` and takes no ``--with``."""
        if bare and with_files:
            raise RuleChoiceError(
                "--with adds to the shipped rules, which --bare leaves out",
                code="cli/bad-rules",
                hint="with --bare, name every file with --rules FILE",
            )
        if bare and not rules:
            raise RuleChoiceError("--bare needs --rules FILE", code="cli/no-rules")
        return cls(tuple(rules), tuple(with_files), bare)

    def shipped(self, named: Sequence[str | Path] = ()) -> tuple[str, ...]:
        """The shipped files loaded first, by name.

        A shipped file that the user's files (or ``named``) name themselves
        (``--with rulesets/assembly.vrl``, ``check --base assembly``) is
        loaded once, as the user's file, not twice.
        """
        from vrteach.resources import ruleset_path
        from vrteach.rules import BASE_RULESETS, DEFAULT_RULESETS

        if self.bare:
            return ()
        names = BASE_RULESETS if self.rules else DEFAULT_RULESETS
        given = {_resolved(f) for f in (*self.files(), *named)}
        return tuple(n for n in names if _resolved(ruleset_path(n)) not in given)

    def files(self) -> tuple[str | Path, ...]:
        """The user's files, in load order (after the shipped ones)."""
        return (*self.rules, *self.with_files)

    def sources(self) -> list[str | Path | tuple[str, str]]:
        """Everything to load, in order: the shipped ``(name, text)`` pairs, then the files."""
        from vrteach.rules import shipped_sources

        return [*shipped_sources(self.shipped()), *(Path(f) for f in self.files())]


def _resolved(path: str | Path) -> Path:
    try:
        return Path(path).resolve()
    except OSError:
        return Path(path)
