"""The interactive rule shell, ``vrteach repl``.

Type a task-level command; the REPL expands it over the session's world and
prints the derivation tree (which rule rewrote what) and the RV-M1 program.
The world follows the commands, so ``(pick_up ring blue)`` then
``(put ring blue on pole green)`` in two entries works as in a rule file::

    vrteach> (pick_up peg green)
    (pick_up peg green)  <= pick_up  assembly.vrl:15:1
    ├─ (approach peg green)  <= approach  assembly.vrl:21:1
    │  └─ MP -130.0,220.0,98.0,-90.0,0.0
    ├─ (open_hand)  <= open_hand  assembly.vrl:42:1
    │  └─ GO
    …
    ; vrteach program/1
    MP -130.0,220.0,98.0,-90.0,0.0
    GO
    …

Input is read until its brackets balance (a ``read/unclosed`` error from the
reader means "read another line", as Python's console treats an
incomplete statement). Lines starting with ``:`` are REPL commands — see
:data:`META_COMMANDS` or type ``:help``. An error is printed the way the
CLI prints it and never ends the session.

The console is :class:`code.InteractiveConsole` (as hy's REPL is): history
and tab completion come from :mod:`readline` when it is available and the
input is a terminal. History is kept in ``$VRTEACH_HISTORY`` (default
``~/.vrteach_history``; set it empty to keep none).
"""

from __future__ import annotations

import code
import contextlib
import glob
import os
import re
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

from vrteach.lang.collector import paused
from vrteach.lang.errors import InternalError, ReadError, UserError, VrteachError
from vrteach.lang.evaluator import Environment, Evaluator
from vrteach.lang.forms import Bool, Float, Form, Int, List, Nil, Send, Str, Symbol, Var
from vrteach.lang.reader import read, read_file
from vrteach.lang.values import format_value
from vrteach.rules import shipped_sources
from vrteach.rules.check import compile_counting, load_ruleset_counting
from vrteach.rules.compiler import Ruleset, read_sources
from vrteach.rules.derivation import Derivation
from vrteach.rules.engine import Engine, Expansion, ExpansionLimits
from vrteach.rules.patterns import LIT, SUB, Element, Pattern
from vrteach.rules.program import Primitive
from vrteach.rules.selection import RuleChoice
from vrteach.world.layout import Layout, layout_from_form, load_layout, read_layouts
from vrteach.world.state import World

PROMPT = "vrteach> "
"""The prompt for a new entry."""
MORE_PROMPT = "   ...> "
"""The prompt while an entry's brackets are still open."""

HISTORY_ENV = "VRTEACH_HISTORY"
"""Environment variable naming the history file (empty: no history)."""

# ---------------------------------------------------------------------------
# Completion

WORD_DELIMITERS = " \t\n()[]"
"""Characters that end a word for completion (symbols contain ``-``, ``_``, ``:``)."""

_TOKEN = re.compile(r"[()\[\]]|[^\s()\[\]]+")


@dataclass(frozen=True)
class Vocabulary:
    """The words the REPL can offer, taken from the ruleset and the world."""

    heads: tuple[str, ...] = ()
    """Command heads that a rule expands or a primitive declares (``pick_up``, ``MP``)."""
    parts: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Part kinds in the world with their colours (``{"peg": ("green",), "table": ()}``)."""
    rules: tuple[str, ...] = ()
    """Rule names (for ``:explain`` and ``:rules``)."""
    keywords: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Per head, the literal words of its patterns (``put`` → ``on``, ``into``, ``and``…)."""
    messages: tuple[str, ...] = ()
    """Message names the part classes answer (completed as a send's second word)."""
    meta: tuple[str, ...] = ()
    """The REPL's ``:commands``."""
    meta_arguments: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    """Fixed argument words of ``:commands`` (``:trace`` → ``on``, ``off``)."""


def _matching(word: str, candidates: Iterable[str]) -> list[str]:
    """Candidates starting with ``word`` (case-insensitive), sorted, in the word's case."""
    low = word.lower()
    upper = bool(word) and word.isupper()
    out: set[str] = set()
    for c in candidates:
        if c.lower().startswith(low):
            out.add(c.upper() if upper else c)
    return sorted(out)


def _paths(word: str) -> list[str]:
    """File names starting with ``word``; folders end in ``/``."""
    out = []
    for path in sorted(glob.glob(glob.escape(os.path.expanduser(word)) + "*")):
        out.append(path + "/" if os.path.isdir(path) else path)
    return out


def completions(before: str, word: str, vocab: Vocabulary) -> list[str]:
    """The completions of ``word``, given the text ``before`` it on the line.

    * at the start of a line, ``:``… completes the REPL's commands;
    * after a ``:command``, its argument (rule names, ``on``/``off``, files);
    * right after ``(``, command heads;
    * after a part kind, that kind's colours in the world;
    * elsewhere in a command, part kinds and the pattern words of its head;
    * as the second word of ``[receiver message]``, message names.

    A word typed in upper case (``PE``) completes in upper case (``PEG``), the
    paper's notation.
    """
    stripped = before.lstrip()
    if not stripped:
        if word.startswith(":"):
            return _matching(word, vocab.meta)
    elif stripped.startswith(":"):
        command = stripped.split()[0].lower()
        if command == ":load":
            return _paths(word)
        fixed = vocab.meta_arguments.get(command)
        if fixed is not None:
            return _matching(word, fixed)
        if command in (":explain", ":rules"):
            return _matching(word, vocab.rules)
        return []
    # The innermost open bracket and the words written inside it so far.
    stack: list[tuple[str, list[str]]] = [("", [])]
    for tok in _TOKEN.findall(before):
        if tok in ("(", "["):
            stack.append((tok, []))
        elif tok in (")", "]"):
            if len(stack) > 1:
                stack.pop()
            stack[-1][1].append(tok)
        else:
            stack[-1][1].append(tok)
    bracket, words = stack[-1]
    if bracket == "[":
        return _matching(word, vocab.messages) if len(words) == 1 else []
    if not words:
        return _matching(word, vocab.heads)
    colours = vocab.parts.get(words[-1].lower())
    if colours:
        return _matching(word, colours)
    return _matching(word, [*vocab.parts, *vocab.keywords.get(words[0].lower(), ())])


class ReadlineCompleter:
    """``readline`` glue: ``complete(text, state)`` over :func:`completions`.

    ``vocabulary`` is called when a completion starts, so the words follow
    the session as rules are loaded and the world changes; ``line`` returns
    the line buffer and the index where the word being completed begins.
    """

    def __init__(
        self, vocabulary: Callable[[], Vocabulary], line: Callable[[], tuple[str, int]]
    ) -> None:
        self._vocabulary = vocabulary
        self._line = line
        self._matches: list[str] = []

    def complete(self, text: str, state: int) -> str | None:
        """The ``state``-th completion of ``text`` (``None`` when there are no more)."""
        if state == 0:
            buffer, begin = self._line()
            try:
                self._matches = completions(buffer[:begin], text, self._vocabulary())
            except Exception:  # a failing completer would silently break the terminal
                self._matches = []
        return self._matches[state] if state < len(self._matches) else None


# ---------------------------------------------------------------------------
# Meta-commands


class ReplError(UserError):
    """A REPL command used wrongly (unknown ``:command``, bad argument)."""


@dataclass(frozen=True)
class MetaCommand:
    """A ``:command``: its usage line, help text and handler."""

    name: str
    usage: str
    doc: str
    handler: Callable[[Repl, list[str]], None]
    arguments: tuple[str, ...] = ()
    """Fixed argument words offered by completion."""


META_COMMANDS: dict[str, MetaCommand] = {}
"""Every ``:command`` by name, in ``:help`` order; the table ``:help`` prints."""


_BRACKETS = re.compile(r'"[^"\\\n]*+(?:\\.[^"\\\n]*+)*+"|;[^\n]*|[()\[\]]|"')


def _bracket_change(text: str) -> int | None:
    """Brackets opened minus closed in ``text`` (strings and comments skipped);
    ``None`` when a string is left unterminated (the reader reports that at once) or a
    block comment starts or ends (brackets inside one are no brackets: read the entry)."""
    if "#|" in text or "|#" in text:
        return None
    depth = 0
    for match in _BRACKETS.finditer(text):
        token = match.group()
        if token == "(" or token == "[":
            depth += 1
        elif token == ")" or token == "]":
            depth -= 1
        elif token == '"':
            return None
    return depth


def _meta(
    name: str, usage: str, doc: str, arguments: tuple[str, ...] = ()
) -> Callable[[Callable[[Repl, list[str]], None]], Callable[[Repl, list[str]], None]]:
    def register(fn: Callable[[Repl, list[str]], None]) -> Callable[[Repl, list[str]], None]:
        META_COMMANDS[name] = MetaCommand(name, usage, doc, fn, arguments)
        return fn

    return register


def help_text() -> str:
    """The ``:help`` text."""
    width = max(len(c.usage) for c in META_COMMANDS.values())
    lines = [
        "Type a task-level command such as (pick_up peg green); input continues until its",
        "brackets balance. The world follows the commands you enter.",
        "",
    ]
    lines += [f"  {c.usage.ljust(width)}  {c.doc}" for c in META_COMMANDS.values()]
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# The console


class Repl(code.InteractiveConsole):
    """The vrteach console: forms in, derivations and programs out.

    ``session`` does the work (expansion, listings); this class reads
    entries, dispatches ``:commands`` and makes sure nothing but ``:quit``
    or end of input ends the loop. Results go to ``stdout``, rendered
    errors to ``stderr``.
    """

    def __init__(
        self,
        session: SessionLike,
        *,
        stdout: TextIO | None = None,
        stderr: TextIO | None = None,
    ) -> None:
        super().__init__(filename="<repl>")
        self.session = session
        self.stdout = stdout if stdout is not None else sys.stdout
        self.stderr = stderr if stderr is not None else sys.stderr
        self.entries = 0
        self.done = False
        self._open = 0  # brackets the current entry leaves open (0: a new entry)

    # code.InteractiveConsole calls write() for its own messages; they are errors.
    def write(self, data: str) -> None:
        """Write to the error stream."""
        self.stderr.write(data)
        self.stderr.flush()

    def say(self, text: str) -> None:
        """Write a result (a newline is added)."""
        self.stdout.write(text.rstrip("\n") + "\n")
        self.stdout.flush()

    def error(self, error: BaseException) -> None:
        """Print an error rendered as the CLI does."""
        if isinstance(error, UserError):
            text = error.render()
        elif isinstance(error, VrteachError):
            text = f"error: {error.render()}"
        else:
            text = str(InternalError(f"{type(error).__name__}: {error}"))
        self.write(text.rstrip("\n") + "\n")

    def runsource(self, source: str, filename: str = "<repl>", symbol: str = "single") -> bool:
        """Handle one entry; ``True`` when more lines are needed to finish it."""
        if self._open > 0:
            # An entry still open: only when this line could close it is the whole entry
            # read again, so a long entry costs one read, not one per line.
            change = _bracket_change(source[source.rfind("\n") + 1 :])
            if change is not None:
                self._open += change
                if self._open > 0:
                    return True
        self._open = 0
        text = source.strip()
        if not text:
            return False
        try:
            if text.startswith(":"):
                self.run_meta(text)
                return False
            self.entries += 1
            name = f"<repl-{self.entries}>"
            try:
                forms = read(source, name)
            except ReadError as exc:
                if exc.code == "read/unclosed":
                    self.entries -= 1  # the same entry continues
                    self._open = max(_bracket_change(source) or 1, 1)
                    return True
                raise
            if forms:
                self.say(self.session.enter(forms))
        except KeyboardInterrupt:
            self.write("interrupted\n")
        except Exception as exc:  # an error never ends the session
            self.error(exc)
        return False

    def run_meta(self, text: str) -> None:
        """Run a ``:command`` line."""
        name, *args = text.split()
        command = META_COMMANDS.get(name.lower())
        if command is None:
            names = ", ".join(META_COMMANDS)
            raise ReplError(
                f"unknown REPL command {name!r}",
                code="repl/unknown-command",
                hint=f"the commands are {names}",
            )
        command.handler(self, args)

    def interact(self, banner: str | None = None, exitmsg: str | None = None) -> None:
        """Read entries until ``:quit`` or end of input; Ctrl-C drops the current entry."""
        if banner:
            self.say(banner)
        more = False
        while not self.done:
            try:
                line = self.raw_input(MORE_PROMPT if more else PROMPT)
            except EOFError:
                self.stdout.write("\n")
                break
            except KeyboardInterrupt:
                self.write("\nKeyboardInterrupt\n")
                self.resetbuffer()
                more = False
                continue
            more = bool(self.push(line))
        if exitmsg:
            self.say(exitmsg)

    def vocabulary(self) -> Vocabulary:
        """The session's words plus the REPL's commands, for completion."""
        vocab = self.session.vocabulary()
        return Vocabulary(
            heads=vocab.heads,
            parts=vocab.parts,
            rules=vocab.rules,
            keywords=vocab.keywords,
            messages=vocab.messages,
            meta=tuple(META_COMMANDS),
            meta_arguments={c.name: c.arguments for c in META_COMMANDS.values() if c.arguments},
        )


class SessionLike:
    """What the console needs from a session (see :class:`vrteach.repl.Session`)."""

    def enter(self, forms: Sequence[Form]) -> str:
        """Expand commands over the current world; the text to show."""
        raise NotImplementedError

    def vocabulary(self) -> Vocabulary:
        """The words for completion."""
        raise NotImplementedError

    def rules_text(self, prefix: str | None) -> str:
        """The ``:rules`` listing."""
        raise NotImplementedError

    def explain_text(self, name: str | None) -> str:
        """The ``:explain`` text (the last derivation, or a rule)."""
        raise NotImplementedError

    def world_text(self, reset: bool) -> str:
        """The ``:world`` text (after a reset when asked)."""
        raise NotImplementedError

    def load(self, path: str) -> str:
        """Load a rule or layout file; a one-line confirmation."""
        raise NotImplementedError

    def set_trace(self, on: bool) -> None:
        """Show every step's bindings (``on``) or just the tree (``off``)."""
        raise NotImplementedError


def _one_optional(args: list[str], usage: str) -> str | None:
    if len(args) > 1:
        raise ReplError(f"too many arguments; usage: {usage}", code="repl/usage")
    return args[0] if args else None


@_meta(":rules", ":rules [PREFIX]", "list the rules (those whose name starts with PREFIX)")
def _rules(repl: Repl, args: list[str]) -> None:
    repl.say(repl.session.rules_text(_one_optional(args, ":rules [PREFIX]")))


@_meta(":explain", ":explain [RULE]", "the last derivation with bindings, or a rule's text")
def _explain(repl: Repl, args: list[str]) -> None:
    repl.say(repl.session.explain_text(_one_optional(args, ":explain [RULE]")))


@_meta(":world", ":world [reset]", "show the world now (reset: back to the start)", ("reset",))
def _world(repl: Repl, args: list[str]) -> None:
    arg = _one_optional(args, ":world [reset]")
    if arg is not None and arg.lower() != "reset":
        raise ReplError(f"':world' takes 'reset' or nothing, not {arg!r}", code="repl/usage")
    repl.say(repl.session.world_text(arg is not None))


@_meta(":load", ":load FILE", "load a rule file (defrule, defclass…) or a layout (deflayout)")
def _load(repl: Repl, args: list[str]) -> None:
    if len(args) != 1:
        raise ReplError("usage: :load FILE", code="repl/usage")
    repl.say(repl.session.load(args[0]))


@_meta(":trace", ":trace on|off", "show each rewriting step's bindings", ("on", "off"))
def _trace(repl: Repl, args: list[str]) -> None:
    if len(args) != 1 or args[0].lower() not in ("on", "off"):
        raise ReplError("usage: :trace on|off", code="repl/usage")
    on = args[0].lower() == "on"
    repl.session.set_trace(on)
    repl.say(f"trace {'on' if on else 'off'}")


@_meta(":help", ":help", "this text")
def _help(repl: Repl, args: list[str]) -> None:
    repl.say(help_text())


@_meta(":quit", ":quit", "leave the REPL (so does end of input, Ctrl-D)")
def _quit(repl: Repl, args: list[str]) -> None:
    repl.done = True


# ---------------------------------------------------------------------------
# The session: a ruleset, a world that follows the commands, the last expansion

_DEFINITIONS = ("defrule", "defclass", "extend-class", "defprimitive", "defun")
"""The heads of the forms a rule file defines things with (what ``:load`` compiles)."""

WORKBENCH = """\
(deflayout workbench
  (table (size 600 400))
  (part peg green (position -130 220 0) (size 20 20 60))
  (part hole red (position -60 220 0) (size 60 60 30) (bore 22))
  (part pole green (position 20 220 0) (size 20 20 120))
  (part ring blue (position 90 220 0) (size 50 50 10) (inner 24))
  (part ring yellow (position 145 220 0) (size 50 50 10) (inner 24))
  (part block yellow (position -60 300 0) (size 100 40 30))
  (part block red (position 70 350 0) (size 40 40 40))
  (part block green (position 130 350 0) (size 40 40 40)))
"""
"""The world of a REPL started without ``--world``: one of each kind, in the RV-M1's reach."""


class Session(SessionLike):
    """A REPL session: rule sources, the ruleset, the layout and the world now.

    Each entry is expanded over the current world; when it succeeds, the
    world becomes the expansion's final world (when it fails, nothing
    changes). ``:world reset`` goes back to the layout.
    """

    def __init__(
        self,
        base: Sequence[tuple[str, str]],
        files: Sequence[str | Path],
        layout: Layout,
        *,
        limits: ExpansionLimits | None = None,
    ) -> None:
        self.base = list(base)
        """Shipped rule sources loaded first, as ``(name, text)`` pairs."""
        self.files = [str(f) for f in files]
        """The user's rule files, loaded after ``base`` in order."""
        self.limits = limits
        self.layout = layout
        self.trace = False
        self.last: Expansion | None = None
        self.ruleset = self._compile()
        self.engine = Engine(self.ruleset, limits)
        self.world = World.from_layout(layout, self.ruleset)
        self._scope = Environment()

    @classmethod
    def open(
        cls,
        rules: Sequence[str | Path] | None = None,
        world: str | Path | None = None,
        *,
        layout_name: str | None = None,
        bare: bool = False,
        with_files: Sequence[str | Path] = (),
    ) -> Session:
        """A session on rule files and a layout file, as ``vrteach expand`` chooses rules.

        No ``rules``: the shipped rulesets. ``rules``: they replace
        ``assembly.vrl``, after the shipped part classes and primitives unless
        ``bare``. ``with_files`` come on top of the shipped rules (see
        :mod:`vrteach.rules.selection`). No ``world``: the built-in :data:`WORKBENCH`.
        """
        if world is None:
            layout = read_layouts(WORKBENCH, "<workbench>")[0]
        else:
            layout = load_layout(world, layout_name)
        if not rules and bare:
            raise ReplError("--bare needs --rules FILE…", code="repl/no-rules")
        choice = RuleChoice.of(rules or (), with_files, bare=bare)
        return cls(shipped_sources(choice.shipped()), list(choice.files()), layout)

    def _compile(self, fresh: list[Form] | None = None) -> Ruleset:
        """The ruleset of the base and the loaded files; ``fresh``: the last file's forms, read."""
        if fresh is None:
            return load_ruleset_counting(*self.base, *(Path(f) for f in self.files))
        names, forms = read_sources([*self.base, *(Path(f) for f in self.files[:-1])])
        return compile_counting([*forms, *fresh], [*names, str(Path(self.files[-1]))])

    def banner(self) -> str:
        """The greeting: what is loaded and how to get help."""
        where = ", ".join([*(name for name, _ in self.base), *self.files])
        parts = len([p for p in self.world if p.color])
        return (
            f"vrteach repl: {len(self.ruleset)} rules from {where}; world {self.layout.name} "
            f"({parts} parts). :help for help, :quit to leave."
        )

    # --- entries -------------------------------------------------------------------

    def enter(self, forms: Sequence[Form]) -> str:
        """Expand the commands of one entry over the current world; the tree and the program.

        An entry of expressions instead — a send ``[?peg_green position]``, a call of a
        builtin or special form that no rule or primitive claims (``(+ 1 2)``), a number,
        a string or a variable — is evaluated, and its value printed. Each part of the
        world is bound to a variable named by its kind and colour (``?peg_green``), and
        what ``setq`` binds stays for the following entries.
        """
        if forms and all(self._is_expression(form) for form in forms):
            return self._evaluate(forms)
        expansion = self.engine.expand(list(forms), self.world)
        self.world = expansion.world
        self.last = expansion
        blocks = [tree_text(d, bindings=self.trace) for d in expansion.derivations]
        blocks.append(expansion.program.to_text())
        return "".join(blocks)

    def set_trace(self, on: bool) -> None:
        """Show bindings in the trees of the following entries (``on``) or not."""
        self.trace = on

    def _is_expression(self, form: Form) -> bool:
        kind = type(form)
        if kind is Send or kind in (Int, Float, Str, Bool, Nil, Var):
            return True
        if kind is not List or not form.items or type(form.items[0]) is not Symbol:  # type: ignore[union-attr]
            return False
        key = form.items[0].key  # type: ignore[union-attr]
        if key in self.ruleset.index or key in self.ruleset.primitives:
            return False
        registry = self.engine.evaluator.registry
        return key in registry.builtins or key in registry.specials

    def _evaluate(self, forms: Sequence[Form]) -> str:
        scope = self._scope
        for part in self.world:
            # Rebound each time: the world after an entry holds parts of its own.
            name = f"{part.kind}_{part.color}" if part.color else part.kind
            scope.vars[name] = part
        evaluator = Evaluator(self.engine.limits.eval, registry=self.ruleset.classes.functions)
        return format_value(evaluator.eval_body(forms, scope))

    # --- listings ------------------------------------------------------------------

    def rules_text(self, prefix: str | None) -> str:
        """The rules by head, in choice order: name, pattern, location."""
        rows: list[tuple[str, str, str]] = []
        for head in sorted(self.ruleset.index):
            for rule in self.ruleset.index[head]:
                if prefix is None or rule.name.lower().startswith(prefix.lower()):
                    span = rule.pattern.span
                    text = " ".join(span.text().split()) if span is not None else head
                    rows.append((rule.name, text, rule.location))
        if not rows:
            return f"no rule name starts with {prefix!r}" if prefix else "no rules"
        w1 = max(len(r[0]) for r in rows)
        w2 = max(len(r[1]) for r in rows)
        return "\n".join(f"{a.ljust(w1)}  {b.ljust(w2)}  {c}" for a, b, c in rows)

    def explain_text(self, name: str | None) -> str:
        """The last entry's derivations with bindings, or the text of rule ``name``."""
        if name is None:
            if self.last is None:
                return "nothing to explain yet: enter a command first"
            return "".join(tree_text(d, bindings=True) for d in self.last.derivations).rstrip()
        rule = self.ruleset.rule(name)
        rivals = self.ruleset.rules_for(rule.head)
        order = rivals.index(rule) + 1
        lines = [
            f"rule {rule.name} at {rule.location}, rewriting '{rule.head}' "
            f"(tried {_ordinal(order)} of {len(rivals)})"
        ]
        if rule.doc:
            lines.append(f"  {rule.doc}")
        if rule.span is not None:
            lines.append(rule.span.text())
        return "\n".join(lines)

    def world_text(self, reset: bool) -> str:
        """The world now (after going back to the layout when ``reset``)."""
        if reset:
            self.world = World.from_layout(self.layout, self.ruleset)
        return self.world.to_text().rstrip()

    @paused()  # reading, compiling and the engine's tables: see vrteach.lang.collector
    def load(self, path: str) -> str:
        """Load a rule file (added to the rules, replacing an earlier load of it) or a layout."""
        forms = read_file(path)
        layouts = [f for f in forms if isinstance(f, List) and f.head_key == "deflayout"]
        defs = sum(1 for f in forms if isinstance(f, List) and f.head_key in _DEFINITIONS)
        messages = []
        if defs:
            before = self.files
            kept = [f for f in before if Path(f).resolve() != Path(path).resolve()]
            self.files = [*kept, str(path)]
            try:
                self.ruleset = self._compile(forms)  # the file is read once
            except Exception:
                self.files = before  # a bad file leaves the session as it was
                raise
            self.engine = Engine(self.ruleset, self.limits)
            n = defs
            messages.append(f"loaded {n} definition{'s' if n != 1 else ''} from {path}")
        if layouts:
            self.layout = layout_from_form(layouts[0])
            messages.append(f"world {self.layout.name} from {path}")
        if not messages:
            raise ReplError(
                f"{path}: no {', '.join(_DEFINITIONS)} or deflayout here",
                code="repl/nothing-to-load",
            )
        self.world = World.from_layout(self.layout, self.ruleset)
        self.last = None
        return "; ".join(messages) + " (world reset)"

    def vocabulary(self) -> Vocabulary:
        """Heads, parts, rule names, pattern words and messages for completion."""
        rs = self.ruleset
        heads = sorted({*rs.index, *(p.name for p in rs.primitives.values())})
        heads = [h for h in heads if h.lower() not in rs.primitives or h.isupper()]
        parts: dict[str, list[str]] = {}
        for p in self.world:
            colours = parts.setdefault(p.kind, [])
            if p.color:  # one-word parts (the table) have no colour
                colours.append(p.color)
        keywords: dict[str, set[str]] = {}
        for rule in rs.rules:
            keywords.setdefault(rule.head, set()).update(_literals(rule.pattern.elements))
        messages: set[str] = set()
        for cls in rs.classes.classes.values():
            messages |= cls.messages
        return Vocabulary(
            heads=tuple(heads),
            parts={k: tuple(v) for k, v in parts.items()},
            rules=tuple(r.name for r in rs.rules),
            keywords={k: tuple(sorted(v)) for k, v in keywords.items()},
            messages=tuple(sorted(messages)),
        )


def _literals(elements: Iterable[Element]) -> set[str]:
    out: set[str] = set()
    for e in elements:
        if e.op == LIT:
            out.add(str(e.value))
        elif e.op == SUB and isinstance(e.value, Pattern):
            out |= _literals(e.value.elements)
    return out


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def tree_text(node: Derivation, *, bindings: bool = False) -> str:
    """A derivation as a tree drawn with ``├─``/``└─``: command, rule, location, primitives.

    With ``bindings`` each rule line also shows what the pattern and the
    ``where`` clause bound.
    """
    lines: list[str] = []

    def label(d: Derivation) -> str:
        text = d.command_text()
        if d.rule is not None:
            text += f"  <= {d.rule.name}  {d.rule.location}"
            if bindings:
                shown = d.bindings_text()
                if shown:
                    text += f"  {shown}"
        return text

    def visit(d: Derivation, prefix: str) -> None:
        children = d.children
        for k, child in enumerate(children):
            last = k == len(children) - 1
            branch = "└─ " if last else "├─ "
            if isinstance(child, Primitive):
                lines.append(prefix + branch + child.to_line())
            else:
                lines.append(prefix + branch + label(child))
                visit(child, prefix + ("   " if last else "│  "))

    lines.append(label(node))
    visit(node, "")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------
# readline


def history_path() -> Path | None:
    """The history file: ``$VRTEACH_HISTORY``, else ``~/.vrteach_history``; ``None`` if empty."""
    value = os.environ.get(HISTORY_ENV)
    if value is None:
        return Path.home() / ".vrteach_history"
    return Path(value) if value else None


def _setup_readline(repl: Repl) -> Callable[[], None]:
    """Install completion and history when readline is usable; return the clean-up."""
    try:
        import readline
    except ImportError:  # not on every platform; the REPL works without it
        return lambda: None
    completer = ReadlineCompleter(
        repl.vocabulary, lambda: (readline.get_line_buffer(), readline.get_begidx())
    )
    readline.set_completer(completer.complete)
    readline.set_completer_delims(WORD_DELIMITERS)
    if "libedit" in (readline.__doc__ or ""):
        readline.parse_and_bind("bind ^I rl_complete")
    else:
        readline.parse_and_bind("tab: complete")
    path = history_path()
    if path is not None:
        with contextlib.suppress(OSError):  # no history yet
            readline.read_history_file(path)

    def finish() -> None:
        readline.set_completer(None)
        if path is not None:
            try:
                readline.set_history_length(1000)
                readline.write_history_file(path)
            except OSError:
                pass  # an unwritable history must not turn leaving into an error

    return finish


def run(session: SessionLike, *, banner: str | None = None) -> int:
    """Run the REPL on the process's terminal (or pipes) until the user leaves; 0."""
    repl = Repl(session)
    finish = _setup_readline(repl) if sys.stdin.isatty() else (lambda: None)
    try:
        repl.interact(banner)
    finally:
        finish()
    return 0
