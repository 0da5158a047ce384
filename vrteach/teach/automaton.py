"""Task automata (``defautomaton``) and the runner that turns Σ events into commands.

An automaton is the paper's M = <Q, Σ, δ, q0, F>, written in the DSL::

    (defautomaton pick-and-place
      (doc "…")
      (states (q0 "empty hand in open space") (q1 "empty hand near objects") …)
      (alphabet close open moving)
      (initial q0)
      (final q0 q1)
      (near 30.0)                         ; mm: what "near" means to the guards
      (grid 1.0)                          ; mm: table placements snap to this grid
      (transition q1 close q2
        (when [scene near?])              ; guards: DSL expressions over the scene
        (bind ?P [scene nearest])         ; variables for the emission
        (do [scene grasp ?P])             ; actions that change the scene
        (emit (pick_up $?P))))            ; the task-level command

On each event the runner moves the scene's gripper to the event's pose, then
tries the transitions from the current state on the event's symbol in file
order; the first whose ``when`` guards all hold fires: its ``bind``, ``do``
and ``emit`` clauses run in the order written. An event that enables no
transition leaves the state as it is (δ is partial; the run records it as
ignored). ``when`` clauses come before any ``do``, so a guard that fails has
changed nothing.

A command that is not decided yet is deferred: ``(defer (pick_up $?P))`` makes
it now (with the event and scene of now) and keeps it; a later transition's
``(commit)`` emits what was deferred, in order, and ``(discard)`` drops it. The
shipped pick-and-place defers the pick_up until the part has moved, so a part
gripped and let go where it was gives no command.

Guards and actions are evaluated by the DSL's evaluator with ``scene`` bound
to a :class:`SceneReceiver`; parts are :class:`PartRef` receivers. In an
``emit`` template ``?X`` puts in one value and ``$?X`` splices a list, or a
part's ``KIND COLOR``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from vrteach.lang.errors import UserError
from vrteach.lang.evaluator import Call, Environment, Evaluator, Limits
from vrteach.lang.forms import Float, Form, Int, List, SegVar, Send, Str, Symbol, Var
from vrteach.lang.printer import to_text
from vrteach.lang.reader import read, read_file
from vrteach.lang.span import Span
from vrteach.lang.values import Value, truthy, value_to_form, vector
from vrteach.resources import ruleset_path
from vrteach.teach.errors import AutomatonError
from vrteach.teach.recogniser import Event, Sigma
from vrteach.world.scene import TABLE, Key, Scene

# --- receivers ------------------------------------------------------------------------


class PartRef:
    """A part of the scene as the DSL sees it (``[?P kind]``, ``[?P ref]``…)."""

    MESSAGES = ("kind", "color", "ref", "name", "position", "top", "size")

    def __init__(self, scene: Scene, key: Key) -> None:
        self.scene = scene
        self.key = key

    def __repr__(self) -> str:
        return f"part {self.key[0]} {self.key[1]}"

    @property
    def ref(self) -> tuple[Value, ...]:
        """``(KIND COLOR)`` as upper-case symbols (the paper's notation)."""
        return (Symbol(self.key[0].upper()), Symbol(self.key[1].upper()))

    def vrteach_messages(self) -> Sequence[str]:
        """The messages a part answers."""
        return self.MESSAGES

    def vrteach_send(self, message: str, args: Sequence[Value], call: Call) -> Value:
        """Answer a message about the part."""
        st = self.scene.part(self.key)
        if message == "kind":
            return Symbol(self.key[0].upper())
        if message == "color":
            return Symbol(self.key[1].upper())
        if message == "ref":
            return self.ref
        if message == "name":
            return st.name
        if message == "position":
            return vector(st.position)
        if message == "top":
            return st.top
        return vector(st.spec.size)


class SceneReceiver:
    """The scene as the automaton's guards and actions see it (``scene`` in the DSL).

    Messages: ``near?`` (the empty hand near a part, or the held part near
    another), ``holding?``, ``nearest`` (the part nearest the hand, or nil),
    ``held``, ``near`` (parts near the hand or the held part, nearest first),
    ``landing`` (where the held part would settle: ``table``, ``parts``,
    ``into``, ``around``; nil when nothing is held), ``below`` (what it would
    settle on, for a command: ``(BLOCK RED and BLOCK GREEN)``, ``(HOLE RED)``,
    ``(POLE GREEN)``, ``()`` for the table), ``landing-xy`` (its table-frame
    x y snapped to the grid), ``grasp PART``, ``release``.

    Letting go without moving the part (a re-grip): ``unmoved?`` (the held part
    would settle where it was grasped from, within the scene's ``still_distance``),
    ``put-back`` (let it go exactly as it was; it becomes ``let-go``), ``let-go``
    (that part, or nil), ``regrip?`` (the let-go part is the part nearest the hand),
    ``regrip`` (take it again), ``away?`` (the hand is farther than ``near`` from
    the let-go part), ``resting PART`` (where a part rests, as the words after the
    part in a put: ``(on TABLE at X Y)``, ``(into HOLE RED)``, ``(on POLE GREEN)``,
    ``(on BLOCK RED and BLOCK GREEN)``) and ``forget`` (drop ``let-go``).
    """

    MESSAGES = (
        "near?",
        "holding?",
        "nearest",
        "held",
        "near",
        "landing",
        "below",
        "landing-xy",
        "grasp",
        "release",
        "unmoved?",
        "put-back",
        "let-go",
        "regrip?",
        "regrip",
        "away?",
        "resting",
        "forget",
    )
    _ACTIONS = frozenset(("grasp", "release", "put-back", "regrip", "forget", "resting"))

    def __init__(self, scene: Scene, near: float, grid: float) -> None:
        self.scene = scene
        self.near_distance = near
        self.grid = grid
        self.last_support: Any = None
        self.let_go: Key | None = None
        """The part last let go where it was grasped (``put-back``), until re-gripped."""
        self.notes: list[tuple[str, str]] = []
        """``(code, message)`` of what the user should know (re-grips, tolerances), until
        the runner collects them."""
        # Queries cached until the scene changes (its version moves on).
        self._near_at: tuple[int, list[Key]] = (-1, [])
        self._support_at: tuple[int, Any] = (-1, None)

    def __repr__(self) -> str:
        return f"scene {self.scene.layout.name}"

    def vrteach_messages(self) -> Sequence[str]:
        """The messages the scene answers."""
        return self.MESSAGES

    def _near(self) -> list[Key]:
        s = self.scene
        if self._near_at[0] != s.version:
            found = (
                s.near_held(self.near_distance)
                if s.holding is not None
                else s.near_gripper(self.near_distance)
            )
            self._near_at = (s.version, found)
        return self._near_at[1]

    def _support(self) -> Any:
        s = self.scene
        if self._support_at[0] != s.version:
            self._support_at = (s.version, s.predict_release())
        return self._support_at[1]

    def vrteach_send(self, message: str, args: Sequence[Value], call: Call) -> Value:
        """Answer a query about, or act on, the scene."""
        s = self.scene
        if message in self._ACTIONS:
            return self._act(message, args, call)
        if args:
            raise AutomatonError(
                f"'{message}' takes no arguments", call.span, code="automaton/arguments"
            )
        if message == "near?":
            return bool(self._near())
        if message == "holding?":
            return s.holding is not None
        if message == "near":
            return tuple(PartRef(s, k) for k in self._near())
        if message == "nearest":
            found = self._near() if s.holding is None else s.near_gripper(self.near_distance)
            return PartRef(s, found[0]) if found else None
        if message == "held":
            return PartRef(s, s.holding) if s.holding is not None else None
        if message == "unmoved?":
            return s.unmoved()
        if message == "let-go":
            return PartRef(s, self.let_go) if self.let_go is not None else None
        if message == "regrip?":
            if self.let_go is None or s.holding is not None:
                return False
            found = s.near_gripper(self.near_distance)
            return bool(found) and found[0] == self.let_go
        if message == "away?":
            if self.let_go is None:
                return False
            return self.let_go not in s.near_gripper(self.near_distance)
        if s.holding is None:
            return None
        support = self._support()
        if message == "landing":
            return Symbol(str(support.kind))
        if message == "below":
            out: list[Value] = []
            for i, k in enumerate(support.targets):
                if i:
                    out.append(Symbol("and"))
                out.extend((Symbol(k[0].upper()), Symbol(k[1].upper())))
            return tuple(out)
        x, y, _ = support.position
        return (_snap(x, self.grid), _snap(y, self.grid))

    def _resting(self, key: Key) -> tuple[Value, ...]:
        st = self.scene.part(key)
        if st.inserted_in is not None:
            return (Symbol("into"), *_ref(st.inserted_in))
        if st.around is not None:
            return (Symbol("on"), *_ref(st.around))
        if st.support == (TABLE,) or not st.support:
            x, y, _ = st.position
            at = (_snap(x, self.grid), _snap(y, self.grid))
            return (Symbol("on"), Symbol("TABLE"), Symbol("at"), *at)
        out: list[Value] = [Symbol("on")]
        for i, k in enumerate(st.support):
            if i:
                out.append(Symbol("and"))
            out.extend(_ref(k))
        return tuple(out)

    def _act(self, message: str, args: Sequence[Value], call: Call) -> Value:
        s = self.scene
        if message == "resting":
            if len(args) != 1 or not isinstance(args[0], PartRef):
                raise AutomatonError(
                    "resting takes one part, e.g. [scene resting ?P]",
                    call.span,
                    code="automaton/arguments",
                )
            return self._resting(args[0].key)
        if message in ("put-back", "regrip", "forget"):
            if args:
                raise AutomatonError(
                    f"'{message}' takes no arguments", call.span, code="automaton/arguments"
                )
            if message == "forget":
                if self.let_go is not None:
                    self.notes.append(
                        (
                            "teach/put-back",
                            f"{_name(self.let_go)} was set down where it had been grasped and "
                            "left there: it is put back where it was",
                        )
                    )
                self.let_go = None
                return None
            if message == "put-back":
                if s.holding is None:
                    return None
                self.let_go = s.put_back()
                self.notes.append(
                    (
                        "teach/let-go-in-place",
                        f"{_name(self.let_go)} let go where it was grasped (within "
                        f"{round(s.config.still_distance, 1):g} mm): no command",
                    )
                )
                return PartRef(s, self.let_go)
            if self.let_go is None or s.holding is not None:
                return None
            key, self.let_go = self.let_go, None
            s.grasp(key)
            self.notes.append(
                ("teach/regrip", f"{_name(key)} gripped again: a re-grip, no command")
            )
            return PartRef(s, key)
        if message == "grasp":
            if len(args) != 1 or not isinstance(args[0], PartRef):
                raise AutomatonError(
                    "grasp takes one part, e.g. [scene grasp ?P]",
                    call.span,
                    code="automaton/arguments",
                )
            s.grasp(args[0].key)
            self.let_go = None
            return args[0]
        if args:
            raise AutomatonError(
                "release takes no arguments", call.span, code="automaton/arguments"
            )
        if s.holding is None:
            return None
        support = s.release()
        self.last_support = support
        self.let_go = None
        if support.note:
            self.notes.append(("scene/tolerance", support.note))
        return Symbol(str(support.kind))


def _name(k: Key) -> str:
    return f"{k[0]} {k[1]}"


def _ref(k: Key) -> tuple[Value, Value]:
    return (Symbol(k[0].upper()), Symbol(k[1].upper()))


def _snap(value: float, grid: float) -> float:
    if grid > 0:
        value = round(value / grid) * grid
    return round(value, 1) + 0.0


# --- the automaton ---------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Transition:
    """δ(source, symbol) = target, when the guards hold; with its clauses in order."""

    source: str
    symbol: str
    target: str
    clauses: tuple[List, ...]
    span: Span | None = field(default=None, compare=False)
    kinds: tuple[str, ...] = field(default=(), compare=False, repr=False)
    """Each clause's head (``when``, ``bind``, ``do``, ``emit``), computed once."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "kinds", tuple(str(c.head_key) for c in self.clauses))

    @property
    def emits(self) -> tuple[Form, ...]:
        """The emission templates (``emit`` and ``defer``)."""
        return tuple(c.items[1] for c in self.clauses if c.head_key in ("emit", "defer"))


@dataclass(frozen=True, slots=True)
class Automaton:
    """A task automaton M = <Q, Σ, δ, q0, F> with scene guards and command emissions."""

    name: str
    states: tuple[tuple[str, str], ...]
    """``(name, description)`` for each state in Q."""
    alphabet: tuple[str, ...]
    initial: str
    final: tuple[str, ...]
    transitions: tuple[Transition, ...]
    near: float = 30.0
    grid: float = 10.0
    doc: str = ""
    span: Span | None = field(default=None, compare=False)

    def describe(self, state: str) -> str:
        """A state's description (its name when it has none)."""
        return dict(self.states).get(state, "") or state

    def outgoing(self, state: str, symbol: str) -> list[Transition]:
        """The transitions from ``state`` on ``symbol``, in file order."""
        return [t for t in self.transitions if t.source == state and t.symbol == symbol]

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready summary."""
        return {
            "name": self.name,
            "states": [{"name": n, "doc": d} for n, d in self.states],
            "alphabet": list(self.alphabet),
            "initial": self.initial,
            "final": list(self.final),
            "transitions": [
                {"from": t.source, "on": t.symbol, "to": t.target, "emits": len(t.emits)}
                for t in self.transitions
            ],
            "near": self.near,
            "grid": self.grid,
        }


def _err(message: str, span: Span | None, hint: str | None = None) -> AutomatonError:
    return AutomatonError(message, span, code="automaton/syntax", hint=hint)


def _sym(form: Form, what: str) -> str:
    if not isinstance(form, Symbol):
        raise _err(f"{what} must be a name", form.span)
    return form.key


def automaton_from_form(form: Form) -> Automaton:
    """Build an :class:`Automaton` from a ``(defautomaton NAME clause…)`` form."""
    if not (isinstance(form, List) and form.head_key == "defautomaton"):
        raise _err("expected (defautomaton NAME …)", form.span)
    if len(form.items) < 2 or not isinstance(form.items[1], Symbol):
        raise _err("defautomaton needs a name", form.span)
    name = form.items[1].name
    states: list[tuple[str, str]] = []
    alphabet: list[str] = []
    initial: str | None = None
    final: list[str] = []
    transitions: list[Transition] = []
    near, grid, doc = 30.0, 10.0, ""
    for clause in form.items[2:]:
        if not (isinstance(clause, List) and clause.head_key):
            raise _err("expected a clause such as (states …)", clause.span)
        head, args = clause.head_key, clause.items[1:]
        if head == "doc":
            if len(args) != 1 or not isinstance(args[0], Str):
                raise _err('(doc "text") takes one string', clause.span)
            doc = args[0].value
        elif head == "states":
            for s in args:
                if isinstance(s, List) and len(s.items) == 2 and isinstance(s.items[1], Str):
                    states.append((_sym(s.items[0], "a state"), s.items[1].value))
                else:
                    states.append((_sym(s, "a state"), ""))
        elif head == "alphabet":
            for a in args:
                word = _sym(a, "a symbol of the alphabet")
                if word not in {str(v) for v in Sigma}:
                    raise _err(
                        f"'{word}' is not a recogniser event",
                        a.span,
                        hint="the alphabet is drawn from: close, open, moving",
                    )
                alphabet.append(word)
        elif head == "initial":
            if len(args) != 1:
                raise _err("(initial STATE) names one state", clause.span)
            initial = _sym(args[0], "the initial state")
        elif head == "final":
            final.extend(_sym(a, "a final state") for a in args)
        elif head in ("near", "grid"):
            if len(args) != 1 or not isinstance(args[0], (Int, Float)):
                raise _err(f"({head} MM) takes one number", clause.span)
            value = float(args[0].value)
            if not math.isfinite(value) or value < 0:
                raise _err(f"({head} MM) must be a non-negative number", clause.span)
            if head == "near":
                near = value
            else:
                grid = value
        elif head == "transition":
            transitions.append(_transition(clause))
        else:
            raise _err(
                f"unknown defautomaton clause '{head}'",
                clause.span,
                hint="defautomaton takes doc, states, alphabet, initial, final, near, grid "
                "and transition clauses",
            )
    names = [s for s, _ in states]
    if not names:
        raise _err(f"automaton {name!r} has no (states …)", form.span)
    if initial is None:
        raise _err(f"automaton {name!r} has no (initial STATE)", form.span)
    checks: list[tuple[str, str, Span | None]] = [
        ("initial state", initial, form.span),
        *(("final state", f, form.span) for f in final),
        *(("state", t.source, t.span) for t in transitions),
        *(("state", t.target, t.span) for t in transitions),
    ]
    for what, state, span in checks:
        if state not in names:
            raise _err(f"unknown {what} '{state}'", span, hint="states: " + ", ".join(names))
    for t in transitions:
        if t.symbol not in alphabet:
            raise _err(
                f"'{t.symbol}' is not in the alphabet",
                t.span,
                hint="alphabet: " + ", ".join(alphabet),
            )
    return Automaton(
        name,
        tuple(states),
        tuple(alphabet),
        initial,
        tuple(final),
        tuple(transitions),
        near,
        grid,
        doc,
        form.span,
    )


_CLAUSES = ("when", "bind", "do", "emit", "defer", "commit", "discard")


def _transition(clause: List) -> Transition:
    args = clause.items[1:]
    if len(args) < 3:
        raise _err("a transition is (transition FROM SYMBOL TO clause…)", clause.span)
    source = _sym(args[0], "the source state")
    symbol = _sym(args[1], "the event symbol")
    target = _sym(args[2], "the target state")
    clauses: list[List] = []
    acted = False
    for c in args[3:]:
        if not (isinstance(c, List) and c.head_key in _CLAUSES):
            raise _err(
                "a transition's clauses are (when EXPR), (bind ?X EXPR), (do EXPR…), "
                "(emit TEMPLATE), (defer TEMPLATE), (commit) and (discard)",
                c.span,
            )
        if c.head_key == "when":
            if acted:
                raise _err(
                    "(when …) must come before (do …): a failed guard must change nothing", c.span
                )
            if len(c.items) != 2:
                raise _err("(when EXPR) takes one expression", c.span)
        elif c.head_key == "bind":
            if len(c.items) != 3 or not isinstance(c.items[1], Var):
                raise _err("(bind ?X EXPR) binds one variable", c.span)
        elif c.head_key == "do":
            acted = True
        elif c.head_key in ("commit", "discard"):
            if len(c.items) != 1:
                raise _err(f"({c.head_key}) takes nothing", c.span)
        elif len(c.items) != 2 or not isinstance(c.items[1], List):
            raise _err(f"({c.head_key} (COMMAND …)) takes one command template", c.span)
        clauses.append(c)
    return Transition(source, symbol, target, tuple(clauses), clause.span)


def read_automata(text: str, name: str = "<automaton>") -> list[Automaton]:
    """Every ``defautomaton`` in a text (other forms are skipped)."""
    return [automaton_from_form(f) for f in read(text, name) if _is_automaton(f)]


def _is_automaton(form: Form) -> bool:
    return isinstance(form, List) and form.head_key == "defautomaton"


def load_automaton(path: str | Path, name: str | None = None) -> Automaton:
    """The automaton in a file (the one called ``name`` when it has several)."""
    found = [automaton_from_form(f) for f in read_file(path) if _is_automaton(f)]
    if not found:
        raise AutomatonError(f"{path}: no defautomaton in this file", code="automaton/none")
    if name is None:
        if len(found) > 1:
            raise AutomatonError(
                f"{path}: several automata ({', '.join(a.name for a in found)}); say which",
                code="automaton/ambiguous",
            )
        return found[0]
    for a in found:
        if a.name.lower() == name.lower():
            return a
    raise AutomatonError(f"{path}: no automaton named {name!r}", code="automaton/none")


_SHIPPED = {"pick-and-place": "pick-and-place.vrl"}
_REGISTERED: dict[str, Automaton] = {}


def register_automaton(automaton: Automaton) -> None:
    """Make an automaton selectable by name (``--automaton NAME``)."""
    _REGISTERED[automaton.name.lower()] = automaton


def automaton_names() -> list[str]:
    """Names of the shipped and registered automata."""
    return sorted({*_SHIPPED, *_REGISTERED})


def get_automaton(name_or_path: str | Path | Automaton = "pick-and-place") -> Automaton:
    """An automaton by registered name, shipped name, or the path of a ``.vrl`` file."""
    if isinstance(name_or_path, Automaton):
        return name_or_path
    key = str(name_or_path).lower()
    if key in _REGISTERED:
        return _REGISTERED[key]
    if key in _SHIPPED:
        automaton = load_automaton(ruleset_path(_SHIPPED[key]), key)
        _REGISTERED[key] = automaton
        return automaton
    path = Path(name_or_path)
    if path.suffix == ".vrl" or path.exists():
        return load_automaton(path)
    raise AutomatonError(
        f"unknown automaton {str(name_or_path)!r}",
        code="automaton/unknown",
        hint="known automata: " + ", ".join(automaton_names()) + "; or give a .vrl file",
    )


# --- running ----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Step:
    """What one event did: from, to, which transition (``None``: ignored), what it emitted."""

    event: Event
    source: str
    target: str
    transition: int | None
    emitted: tuple[List, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping."""
        return {
            "event": self.event.to_json(),
            "from": self.source,
            "to": self.target,
            "transition": self.transition,
            "emitted": [to_text(c) for c in self.emitted],
        }


@dataclass(frozen=True, slots=True)
class Emission:
    """A recognised command, the event that caused it, and the scene before and after.

    A deferred command (``(defer …)``) keeps the event, step and scenes of the transition
    that made it; ``emitted_step`` is the later step that committed it."""

    command: List
    event: Event
    step: int
    before: Scene
    after: Scene
    emitted_step: int = -1
    """The step that emitted it (``step`` unless it was deferred)."""


@dataclass(frozen=True, slots=True)
class Note:
    """Something a run did that the user should know about: a re-grip taken as no
    operation, a part put back, a geometric test passed only by its tolerance, a gap in
    the stream where a grip change could hide. ``index`` and ``t`` are the sample's."""

    index: int
    t: float
    code: str
    message: str
    event: Event | None = None
    """The event that caused it (``None`` for a note about the stream itself)."""

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping."""
        return {
            "t": round(self.t, 4),
            "index": self.index,
            "code": self.code,
            "message": self.message,
        }


_SYMBOLS = {s: s.value for s in Sigma}


class Runner:
    """Consumes Σ events over a scene that follows the demonstration; emits commands."""

    def __init__(
        self,
        automaton: Automaton,
        scene: Scene,
        limits: Limits | None = None,
        *,
        grid: float | None = None,
    ) -> None:
        if grid is not None:
            if not (math.isfinite(grid) and grid >= 0):
                raise AutomatonError(
                    f"the grid must be a non-negative number of mm, not {grid!r}",
                    code="automaton/grid",
                )
            automaton = replace(automaton, grid=float(grid))
        self.automaton = automaton
        self.scene = scene
        self.receiver = SceneReceiver(scene, automaton.near, automaton.grid)
        self.evaluator = Evaluator(limits or Limits())
        self.globals = Environment({"scene": self.receiver})
        self.state = automaton.initial
        self.steps: list[Step] = []
        self.emissions: list[Emission] = []
        self.notes: list[Note] = []
        """Re-grips, put-backs and tolerance decisions, with the event that caused each."""
        self.deferred: list[Emission] = []
        """Commands made by ``(defer …)`` and not yet committed or discarded."""
        self._index = {id(t): i for i, t in enumerate(automaton.transitions)}
        self._table: dict[tuple[str, str], list[Transition]] = {}
        for t in automaton.transitions:
            self._table.setdefault((t.source, t.symbol), []).append(t)

    def feed(self, event: Event) -> list[List]:
        """Apply one event; the commands it emitted."""
        self.scene.move_gripper(event.pos, event.yaw)
        source = self.state
        for t in self._table.get((source, _SYMBOLS[event.symbol]), ()):
            fired = self._try(t, event)
            if fired is not None:
                self.state = t.target
                self.steps.append(Step(event, source, t.target, self._index[id(t)], fired))
                self._collect(event)
                return list(fired)
            self.receiver.notes.clear()  # a guard that failed changed nothing
        self.steps.append(Step(event, source, source, None))
        return []

    def _collect(self, event: Event) -> None:
        for code, message in self.receiver.notes:
            self.notes.append(Note(event.index, event.t, code, message, event))
        self.receiver.notes.clear()

    def feed_all(self, events: Iterable[Event]) -> list[List]:
        """Apply events in order; every command emitted."""
        out: list[List] = []
        for e in events:
            out.extend(self.feed(e))
        return out

    def _try(self, t: Transition, event: Event) -> tuple[List, ...] | None:
        env = self.globals.child()
        ev = self.evaluator
        before: Scene | None = None
        emitted: list[tuple[str, List | None]] = []
        try:
            for head, c in zip(t.kinds, t.clauses, strict=True):
                if head == "when":
                    ev.reset()
                    if not truthy(ev.eval(c.items[1], env)):
                        return None
                elif head == "bind":
                    var = c.items[1]
                    assert isinstance(var, Var)
                    ev.reset()
                    env.define(var.name, ev.eval(c.items[2], env))
                elif head == "do":
                    if before is None:
                        before = self.scene.copy()
                    for expr in c.items[1:]:
                        ev.reset()
                        ev.eval(expr, env)
                elif head in ("emit", "defer"):
                    emitted.append((head, _instantiate(c.items[1], env)))
                else:
                    emitted.append((head, None))
        except UserError as exc:
            where = f"transition {t.source} --{t.symbol}--> {t.target}"
            raise exc.with_context(where, t.span) from None
        step = len(self.steps)
        out: list[List] = []
        after = self.scene.copy() if emitted else self.scene
        for head, command in emitted:
            if head == "commit":
                for em in self.deferred:
                    self.emissions.append(replace(em, emitted_step=step))
                    out.append(em.command)
                self.deferred.clear()
            elif head == "discard":
                self.deferred.clear()
            else:
                assert command is not None
                em = Emission(command, event, step, before or after, after, step)
                if head == "emit":
                    self.emissions.append(em)
                    out.append(command)
                else:
                    self.deferred.append(em)
        return tuple(out)

    @property
    def complete(self) -> bool:
        """Whether the current state is final."""
        return self.state in self.automaton.final


def _instantiate(template: Form, env: Environment) -> List:
    def value(v: Var | SegVar) -> Value:
        try:
            return env.lookup(v.name)
        except UserError:
            raise AutomatonError(
                f"the emission uses ?{v.name}, which no (bind …) set",
                v.span,
                code="automaton/unbound",
            ) from None

    def walk(form: Form) -> list[Form]:
        if isinstance(form, SegVar):
            got = value(form)
            if isinstance(got, PartRef):
                return [value_to_form(x) for x in got.ref]
            if type(got) is tuple:
                return [value_to_form(x) for x in got]
            if got is None:
                return []
            raise AutomatonError(
                f"$?{form.name} splices a list or a part, not {got!r}",
                form.span,
                code="automaton/splice",
            )
        if isinstance(form, Var):
            got = value(form)
            if isinstance(got, PartRef):
                raise AutomatonError(
                    f"?{form.name} is a part: splice it with $?{form.name}",
                    form.span,
                    code="automaton/splice",
                )
            if isinstance(got, float):
                got = round(got, 1) + 0.0
            return [value_to_form(got)]
        if isinstance(form, List):
            items: list[Form] = []
            for item in form.items:
                items.extend(walk(item))
            return [List(tuple(items))]
        if isinstance(form, Send):
            raise AutomatonError(
                "an emission is a template, not an expression: bind the value first",
                form.span,
                code="automaton/template",
            )
        return [form]

    (out,) = walk(template)
    assert isinstance(out, List)
    return out
