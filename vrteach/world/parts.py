"""Part classes and message dispatch: DSL ``defclass`` and Python classes in one registry.

A :class:`ClassRegistry` holds :class:`PartClass` objects by lower-case name.
Every class has one parent (single inheritance) up to the built-in root
``object``, whose messages give a part's state (kind, colour, position, size,
what it rests on…). Classes come from two places and dispatch the same way:

* the DSL::

      (defclass peg (part)
        "A cylindrical peg, grasped near its top."
        (slots (grasp-fraction 0.8))
        (method grasp-point ()
          (v+ [self position] (vec 0 0 (* [self height] [self grasp-fraction]))))
        (method approach-height () (+ [super approach-height] 10)))

  Method bodies are evaluated by the DSL's evaluator with ``self`` bound to
  the part and ``super`` bound to an object that answers messages with the
  *parent* class's methods (still on ``self``). Parameters are symbols
  (``(target)``, used as ``target``) or variables (``(?target)``).

* Python::

      @registry.python_class("widget", parent="part", slots={"grasp-fraction": 0.5})
      class Widget:
          @message("grasp-point")
          def grasp_point(part: Part) -> Value:
              return part.send("position")

  A Python method receives the :class:`Part` first and the evaluated
  arguments after it; ``part.send(...)`` and ``part.send_super(owner, ...)``
  reach other methods, DSL or Python alike.

A message is looked up in the part's class, then its parent, and so on; the
first class that defines it answers. Slots are messages too (``[self
grasp-fraction]``): a class's slot default, overridden by a layout attribute of
the same name (``(bore 22)``). Methods win over slots and attributes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, TypeVar, cast

import numpy as np

from vrteach.lang.errors import EvalError, InternalError, UserError
from vrteach.lang.evaluator import Call, Environment, Evaluator, Limits
from vrteach.lang.forms import Form, Symbol
from vrteach.lang.registry import CORE, Registry
from vrteach.lang.span import Span
from vrteach.lang.values import Value, Vector, describe, is_receiver, new_vector, vector
from vrteach.world.purity import SHAPE_ROOT, is_local, is_quiet

if TYPE_CHECKING:
    from vrteach.world.layout import PartSpec

__all__ = [
    "ROOT",
    "ClassRegistry",
    "DslMethod",
    "Part",
    "PartClass",
    "PartError",
    "PyMethod",
    "WorldView",
    "message",
]

ROOT = "object"
"""The name of the built-in root class."""

READS_MORE, OWN_STATE, SHAPE = 0, 1, 2
"""What an answer is computed from (:meth:`PartClass.reads`): more than its part's state;
the part's own state; its shape alone (size, yaw, slots, layout attributes: no move changes it)."""

Vec3 = tuple[float, float, float]


class PartError(UserError):
    """A part class that cannot be defined, or a message a part cannot answer."""


class WorldView(Protocol):
    """What a part needs from the world it lives in (``vrteach.world.state.World``)."""

    def table_to_robot(self, point: Vec3) -> Vec3:
        """A table-frame point in the robot frame."""
        ...

    def robot_to_table(self, point: Vec3) -> Vec3:
        """A robot-frame point in the table frame."""
        ...

    def resting_on(self, part: Part) -> tuple[Part, ...]:
        """The parts that rest directly on ``part``, in layout order."""
        ...

    def inserted_into(self, part: Part) -> tuple[Part, ...]:
        """The parts inserted into ``part``, in layout order."""
        ...

    def held_part(self) -> Part | None:
        """The part in the gripper."""
        ...

    @property
    def evaluator(self) -> Evaluator:
        """The evaluator for DSL methods sent from Python (not from an expression)."""
        ...

    @property
    def version(self) -> int:
        """A number that changes whenever the world's state changes."""
        ...

    volatile_answers: int
    """How many answers volatile methods have given (grows; compared, never reset)."""

    def remembers(self, part: Part) -> None:
        """``part``'s memory holds answers that read more than its own state: forget it at a change.

        A memory of answers from the part's own state alone is forgotten only
        when the part changes (or a part it is a reader of, see
        ``Part._readers``); one that holds any other answer is forgotten at the
        next change of anything. Forgotten: the part gets the :data:`FORGOTTEN`
        memory again, so a memory read without a check holds only answers that
        are still true.
        """
        ...


@dataclass(frozen=True, slots=True)
class DslMethod:
    """A method written in the DSL: parameter binding names and body forms."""

    name: str
    owner: str
    params: tuple[str, ...]
    body: tuple[Form, ...]
    span: Span | None = None
    doc: str = ""
    code: Any = field(default=None, compare=False, repr=False)
    """The body compiled to Python (a ``vrteach.world.methodcode.MethodCode``), if it compiles."""

    arity: int = field(init=False, compare=False, repr=False)
    """The number of arguments the method takes."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "arity", len(self.params))


@dataclass(frozen=True, slots=True)
class PyMethod:
    """A method written in Python: ``fn(part, *args) -> Value``."""

    name: str
    owner: str
    fn: Callable[..., Any]
    arity: int | None
    doc: str = ""
    span: Span | None = None
    volatile: bool = False
    """Answers are never remembered (registered with ``volatile=True``)."""


Method = DslMethod | PyMethod


class PartClass:
    """One class of parts: its name, parent, own slots and methods, and the resolved tables."""

    __slots__ = (
        "_local",
        "_quiet",
        "_reads",
        "ancestors",
        "depth",
        "doc",
        "key",
        "messages",
        "methods",
        "name",
        "origin",
        "own_methods",
        "own_slots",
        "parent",
        "slots",
        "span",
    )

    def __init__(
        self,
        name: str,
        parent: PartClass | None,
        slots: Mapping[str, Value],
        methods: Mapping[str, Method],
        *,
        span: Span | None = None,
        doc: str = "",
        origin: str = "dsl",
    ) -> None:
        self.name = name
        self.key = name.lower()
        self.parent = parent
        self.own_slots = dict(slots)
        self.own_methods = dict(methods)
        self.span = span
        self.doc = doc
        self.origin = origin
        # Resolved once: a class's parent exists before it and never changes.
        self.ancestors: frozenset[str] = frozenset({self.key}) | (
            parent.ancestors if parent else frozenset()
        )
        self.depth: int = parent.depth + 1 if parent else 0
        self.methods: dict[str, Method] = dict(parent.methods) if parent else {}
        self.methods.update(self.own_methods)
        self.slots: dict[str, Value] = dict(parent.slots) if parent else {}
        self.slots.update(self.own_slots)
        self.messages: frozenset[str] = frozenset(self.methods) | frozenset(self.slots)
        self._quiet: dict[str, bool] = {}
        self._local: dict[str, bool] = {}
        self._reads: dict[object, int] = {}

    def quiet(self, message: str) -> bool:
        """Whether asking a part of this class for ``message`` has no effect but the answer.

        True for slots, the root class's methods (geometry and world state,
        read only) and DSL methods computed from those alone (see
        :mod:`vrteach.world.purity`). ``message`` is lower-case.
        """
        quiet = self._quiet.get(message)
        if quiet is None:
            quiet = self._quiet[message] = is_quiet(self, message, ROOT)
        return quiet

    def local(self, message: str) -> bool:
        """Whether a part of this class answers ``message`` from its own state alone.

        Its answer then stays true while that part does not change, whatever
        happens to the others (see :mod:`vrteach.world.purity`); ``message``
        is lower-case.
        """
        local = self._local.get(message)
        if local is None:
            local = self._local[message] = is_local(self, message, ROOT)
        return local

    def reads(self, message: str) -> int:
        """What a part of this class computes its answer to ``message`` from.

        :data:`SHAPE` (no move changes it), :data:`OWN_STATE` (it changes only
        when the part moves) or :data:`READS_MORE`; ``message`` is lower-case.
        """
        kind = self._reads.get(message)
        if kind is None:
            if is_local(self, message, ROOT, SHAPE_ROOT):
                kind = SHAPE
            else:
                kind = OWN_STATE if self.local(message) else READS_MORE
            self._reads[message] = kind
        return kind

    def is_a(self, other: str) -> bool:
        """Whether this class is ``other`` (a lower-case name) or inherits from it."""
        return other in self.ancestors

    def lineage(self) -> tuple[PartClass, ...]:
        """This class and its ancestors, nearest first."""
        out: list[PartClass] = []
        cls: PartClass | None = self
        while cls is not None:
            out.append(cls)
            cls = cls.parent
        return tuple(out)

    def defining(self, message: str) -> PartClass | None:
        """The class whose method (or slot) answers ``message`` for this class."""
        for cls in self.lineage():
            if message in cls.own_methods or message in cls.own_slots:
                return cls
        return None

    def __repr__(self) -> str:
        parent = self.parent.name if self.parent else "-"
        return f"PartClass({self.name} < {parent})"


_T = TypeVar("_T")


def message(
    name: str | None = None, *, doc: str | None = None, volatile: bool = False
) -> Callable[[Callable[..., _T]], Callable[..., _T]]:
    """Mark a function of a Python part class as the method for ``name``.

    ``name`` defaults to the function's name with ``_`` written as ``-``
    (``grasp_point`` → ``grasp-point``); a trailing ``_p`` becomes ``?``.
    Answers are remembered until the world changes (see
    :meth:`Part.vrteach_send`); ``volatile=True`` turns that off for a method
    whose answer depends on something else.
    """

    def mark(fn: Callable[..., _T]) -> Callable[..., _T]:
        key = name if name is not None else _py_name(fn.__name__)
        fn.__vrteach_volatile__ = volatile  # type: ignore[attr-defined]
        fn.__vrteach_message__ = key.lower()  # type: ignore[attr-defined]
        fn.__vrteach_doc__ = doc if doc is not None else (fn.__doc__ or "").strip()  # type: ignore[attr-defined]
        return fn

    return mark


def _py_name(name: str) -> str:
    if name.endswith("_p"):
        name = name[:-2] + "?"
    return name.replace("_", "-")


def _arity_of(fn: Callable[..., Any]) -> int | None:
    import inspect

    params = list(inspect.signature(fn).parameters.values())[1:]
    if any(p.kind is p.VAR_POSITIONAL for p in params):
        return None
    return len(params)


class ClassRegistry:
    """Part classes by lower-case name, always holding the root ``object``."""

    def __init__(self) -> None:
        self.classes: dict[str, PartClass] = {}
        self.functions: Registry = CORE
        """What methods' expressions can call: the core, and a ruleset's ``defun`` functions."""
        self._register_python_methods(ROOT, None, {}, _ROOT_METHODS, doc=_ROOT_DOC)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name.lower() in self.classes

    def __iter__(self) -> Iterable[PartClass]:
        return iter(self.classes.values())

    def __len__(self) -> int:
        return len(self.classes)

    def get(self, name: str) -> PartClass | None:
        """The class called ``name`` (case-insensitive), or ``None``."""
        return self.classes.get(name.lower())

    def __getitem__(self, name: str) -> PartClass:
        cls = self.classes.get(name.lower())
        if cls is None:
            raise PartError(f"no part class '{name}'", code="part/no-class")
        return cls

    def names(self) -> list[str]:
        """Every class name, in definition order."""
        return [c.name for c in self.classes.values()]

    def subclasses(self, name: str) -> list[PartClass]:
        """``name`` and every class below it, in definition order."""
        key = name.lower()
        return [c for c in self.classes.values() if key in c.ancestors]

    def copy(self) -> ClassRegistry:
        """A registry with the same classes that can be extended independently."""
        other = ClassRegistry.__new__(ClassRegistry)
        other.classes = dict(self.classes)
        other.functions = self.functions
        return other

    def define(
        self,
        name: str,
        parent: str | None,
        slots: Mapping[str, Value] | None = None,
        methods: Iterable[Method] = (),
        *,
        span: Span | None = None,
        doc: str = "",
        origin: str = "dsl",
    ) -> PartClass:
        """Add a class; its parent (default ``object``) must be defined already."""
        key = name.lower()
        if key in self.classes:
            first = self.classes[key]
            raise PartError(
                f"part class '{name}' is defined twice",
                span,
                code="part/duplicate-class",
                context=[("its first definition", first.span)] if first.span else (),
            )
        parent_key = (parent or ROOT).lower()
        base = self.classes.get(parent_key)
        if base is None:
            raise PartError(
                f"part class '{name}': its parent class '{parent or ROOT}' is not defined",
                span,
                code="part/no-parent",
                hint=f"define '{parent}' first, or derive from 'part' or 'object'",
            )
        table: dict[str, Method] = {}
        for method in methods:
            if method.name in table:
                raise PartError(
                    f"part class '{name}' defines method '{method.name}' twice",
                    method.span or span,
                    code="part/duplicate-method",
                )
            table[method.name] = method
        cls = PartClass(name, base, slots or {}, table, span=span, doc=doc, origin=origin)
        self.classes[key] = cls
        return cls

    def register_python(
        self,
        pyclass: type,
        name: str | None = None,
        parent: str | None = None,
        slots: Mapping[str, Value] | None = None,
    ) -> PartClass:
        """Add a Python class: its ``@message`` functions become the class's methods.

        ``name``, ``parent`` and ``slots`` default to the class attributes
        ``vrteach_name`` (else the class name in lower case), ``vrteach_parent``
        (else ``part`` when defined, else ``object``) and ``vrteach_slots``.
        """
        cls_name = name or getattr(pyclass, "vrteach_name", None) or pyclass.__name__.lower()
        default_parent = "part" if "part" in self.classes else ROOT
        parent_name = parent or getattr(pyclass, "vrteach_parent", None) or default_parent
        slot_values = dict(slots if slots is not None else getattr(pyclass, "vrteach_slots", {}))
        fns: dict[str, Callable[..., Any]] = {}
        for attr in sorted(vars(pyclass)):
            fn = getattr(pyclass, attr)
            key = getattr(fn, "__vrteach_message__", None)
            if key is not None:
                fns[key] = fn
        return self._register_python_methods(
            cls_name, parent_name, slot_values, fns, doc=(pyclass.__doc__ or "").strip()
        )

    def python_class(
        self,
        name: str | None = None,
        *,
        parent: str | None = None,
        slots: Mapping[str, Value] | None = None,
    ) -> Callable[[type[_T]], type[_T]]:
        """Decorator form of :meth:`register_python`."""

        def register(pyclass: type[_T]) -> type[_T]:
            self.register_python(pyclass, name, parent, slots)
            return pyclass

        return register

    def _register_python_methods(
        self,
        name: str,
        parent: str | None,
        slots: Mapping[str, Value],
        fns: Mapping[str, Callable[..., Any]],
        *,
        doc: str,
    ) -> PartClass:
        methods = [
            PyMethod(
                key,
                name.lower(),
                fn,
                _arity_of(fn),
                getattr(fn, "__vrteach_doc__", None) or (fn.__doc__ or "").strip(),
                volatile=bool(getattr(fn, "__vrteach_volatile__", False)),
            )
            for key, fn in fns.items()
        ]
        checked = {k: _check_slot_value(k, v) for k, v in slots.items()}
        if parent is None:
            cls = PartClass(
                name, None, checked, {m.name: m for m in methods}, doc=doc, origin="python"
            )
            self.classes[cls.key] = cls
            return cls
        return self.define(name, parent, checked, methods, doc=doc, origin="python")


def _check_slot_value(name: str, value: object) -> Value:
    if type(value) is Vector:
        return value
    if isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) for v in value):
        return vector([float(v) for v in value])
    if isinstance(value, bool) or value is None or isinstance(value, (int, float, str, Symbol)):
        return value
    if isinstance(value, np.ndarray):
        return vector(value)
    raise PartError(f"slot '{name}': {describe(value)} is not a DSL value", code="part/slot")


class _Forgotten(dict[object, Value]):
    """The memory of a part that remembers nothing now: empty, and never written to."""

    __slots__ = ()

    def __setitem__(self, key: object, value: Value) -> None:
        raise RuntimeError("a part's memory is written through Part._memory() (a vrteach bug)")


FORGOTTEN: dict[object, Value] = _Forgotten()
"""A part's memory before it answers in the world's current state (shared, always empty).

Readers may look answers up in ``part._cache`` without checking the world's
version: it is either this or the part's memory of the current state. Writers
take the memory from :meth:`Part._memory`, which starts a fresh one and tells
the world (:meth:`WorldView.remembers`)."""


class Part:
    """One part in a world: an evaluator :class:`~vrteach.lang.values.Receiver`.

    ``position`` (bottom centre) and ``yaw`` are in the *table* frame and are
    changed only by the world (``vrteach.world.state.World``) when rules'
    effects move the part; messages answer in the *robot* frame.
    """

    __slots__ = (
        "_cache",
        "_global",
        "_messages",
        "_readers",
        "_seed",
        "_seed_size",
        "attrs",
        "cls",
        "color",
        "index",
        "inserted_in",
        "kind",
        "position",
        "size",
        "spec",
        "supports",
        "world",
        "yaw",
    )

    def __init__(
        self,
        cls: PartClass,
        spec: PartSpec,
        world: WorldView,
        index: int,
    ) -> None:
        self.cls = cls
        self.spec = spec
        self.kind = spec.kind
        self.color = spec.color
        self.world = world
        self.index = index
        self.position: Vec3 = tuple(float(v) for v in spec.position)  # type: ignore[assignment]
        self.size: Vec3 = tuple(float(v) for v in spec.size)  # type: ignore[assignment]
        self.yaw = float(spec.yaw)
        self.supports: tuple[Part, ...] = ()
        self.inserted_in: Part | None = None
        self.attrs: dict[str, Value] = {
            k: (float(v[0]) if len(v) == 1 else vector(v)) for k, v in spec.attrs
        }
        self._messages = cls.messages | frozenset(self.attrs)
        self._cache: dict[object, Value] = FORGOTTEN
        self._global = False
        """The memory holds an answer that read more than this part: the world forgets it next."""
        self._readers: list[tuple[Part, dict[object, Any], object]] = []
        """Where firings computed from this part's answers are kept: ``(x, x's memory, key)``.

        A leaf rule's firing on ``x`` and this part is kept in ``x``'s memory at
        ``memory[key][this part]``; it is forgotten with this part's answers."""
        # Slots no method or layout attribute hides answer the same in every state: the
        # memory starts from them, so that sending one never needs a dispatch.
        self._seed: dict[object, Value] = self._slot_seed()
        self._seed_size = len(self._seed)  # larger once answers of the part's shape are added

    def _slot_seed(self) -> dict[object, Value]:
        """The memory a part starts from: its slots that no method or attribute hides.

        Answers of its shape alone (:data:`SHAPE`) are added as they are asked:
        no move changes them, so a memory started afresh after one starts with
        them too.
        """
        cls = self.cls
        return {k: v for k, v in cls.slots.items() if k not in cls.methods and k not in self.attrs}

    @property
    def name(self) -> str:
        """``"peg green"`` (``"table"`` for a part without a colour)."""
        return f"{self.kind} {self.color}" if self.color else self.kind

    @property
    def key(self) -> tuple[str, str]:
        """``(kind, colour)`` in lower case."""
        return (self.kind, self.color)

    def __repr__(self) -> str:
        return self.name

    # --- the Receiver protocol -------------------------------------------------

    def vrteach_messages(self) -> Sequence[str]:
        """Every message this part answers (methods, slots and layout attributes).

        A frozenset in fact: the evaluator only tests membership and sorts it,
        and a set makes the membership test of every send O(1).
        """
        return cast("Sequence[str]", self._messages)

    def vrteach_send(self, message: str, args: Sequence[Value], call: Call) -> Value:
        """Answer ``message`` with ``args`` (called by the evaluator).

        Answers are remembered until the world's effects change what they
        read: messages are queries of the part's and the world's state, so the
        same send gives the same answer until then. An answer from the part's
        own state alone (:meth:`PartClass.local`) is forgotten when this part
        changes; any other when anything does.
        Sends with arguments other than parts and symbols are not remembered
        (``1`` and ``1.0`` or ``0.0`` and ``-0.0`` are equal keys but may
        give answers that print differently).
        """
        cache = self._cache
        if cache is FORGOTTEN:
            cache = self._memory()
        if args:
            for arg in args:
                if type(arg) is not Part and type(arg) is not Symbol:
                    return self._dispatch(self.cls, message, args, call)
            key: object = (message, *args)
        else:
            key = message
        if key in cache:
            return cache[key]
        return self._remember(key, message, args, call)

    def answer(self, key: str, call: Call) -> Value:
        """The answer to ``key`` without arguments, computed and remembered (compiled sends).

        For a caller that found no remembered answer and knows the part
        understands ``key``: :meth:`vrteach_send` without its argument handling.
        """
        world = self.world
        version = world.version
        if self._cache is FORGOTTEN:  # _memory(), inline: after a change, every time
            self._cache = self._seed.copy()
        cls = self.cls
        method = cls.methods.get(key)
        if method is None or method.arity:  # a slot or attribute, or an arity error
            return self._remember(key, key, (), call)
        reads = cls._reads.get(key)
        if reads is None:
            reads = cls.reads(key)
        if not reads and not self._global:
            self._reads_more()
        # _remember and _dispatch in one, for the commonest send: answers of parts' geometry
        # and of DSL methods computed from them are most of what a firing on new parts asks.
        volatile = world.volatile_answers
        if type(method) is PyMethod:
            if method.volatile:
                world.volatile_answers = volatile + 1
                return method.fn(self)  # type: ignore[no-any-return]
            value: Value = method.fn(self)
        else:
            value = self._run_dsl(method, self.cls, (), call)  # type: ignore[arg-type]
        if version == world.version and volatile == world.volatile_answers:
            self._cache[key] = value
            if reads == SHAPE:
                self._seed[key] = value
        return value

    def _memory(self) -> dict[object, Value]:
        """The remembered answers, to read and write, started afresh if they were forgotten."""
        if self._cache is FORGOTTEN:
            self._cache = self._seed.copy()
        return self._cache

    def _reads_more(self) -> None:
        """The memory is to hold an answer that read more than this part: forget it at a change."""
        self._global = True
        self.world.remembers(self)

    def _remember(self, key: object, message: str, args: Sequence[Value], call: Call) -> Value:
        world = self.world
        version = world.version
        volatile = world.volatile_answers
        value = self._dispatch(self.cls, message, args, call)
        # Not when the world changed while answering (the answer may be the old state's); nor
        # when a volatile method answered on the way (this one or one it sent to).
        if version == world.version and volatile == world.volatile_answers:
            self._cache[key] = value
            cls = self.cls
            if (cls._reads.get(message) or cls.reads(message)) == SHAPE or (
                message in self.attrs and message not in cls.methods
            ):
                self._seed[key] = value
        return value

    # --- Python-side sends -----------------------------------------------------

    def send(self, message: str, *args: Value, call: Call | None = None) -> Value:
        """Send ``message`` from Python (a DSL method runs in the world's evaluator)."""
        key = message.lower()
        if key not in self._messages:
            raise self._unknown(key, call)
        if call is None:
            return self._dispatch(self.cls, key, args, call)
        return self.vrteach_send(key, args, call)

    def send_super(self, owner: str, message: str, *args: Value, call: Call | None = None) -> Value:
        """Send ``message`` looked up from the parent of class ``owner`` (a ``super`` call)."""
        start = self.cls
        for cls in self.cls.lineage():
            if cls.key == owner.lower():
                start = cls
                break
        parent = start.parent
        key = message.lower()
        if parent is None or key not in parent.messages:
            raise PartError(
                f"{self.name}: the parent of class '{start.name}' has no method '{message}'",
                call.span if call else None,
                code="part/no-super-method",
            )
        return self._dispatch(parent, key, args, call)

    def _dispatch(
        self, cls: PartClass, key: str, args: Sequence[Value], call: Call | None
    ) -> Value:
        # Whatever is remembered from here on may have read more than this part (a send
        # from Python or to super answers without being remembered, but its caller may be).
        # (A layout attribute not hidden by a method is the part's own.)
        if (
            not self._global
            and not (cls._reads.get(key) or cls.reads(key))
            and (key in cls.methods or key not in self.attrs)
        ):
            self._reads_more()
        method = cls.methods.get(key)
        if method is None:
            if key in self.attrs:
                value = self.attrs[key]
            elif key in cls.slots:
                value = cls.slots[key]
            else:
                raise self._unknown(key, call)
            if args:
                raise PartError(
                    f"{self.name}: slot '{key}' takes no arguments, got {len(args)}",
                    call.span if call else None,
                    code="part/arity",
                )
            return value
        if method.arity is not None and len(args) != method.arity:
            raise PartError(
                f"{self.name}: method '{key}' of class '{method.owner}' takes "
                f"{method.arity} argument{'s' if method.arity != 1 else ''}, got {len(args)}",
                call.span if call else None,
                code="part/arity",
            )
        if type(method) is PyMethod:
            if method.volatile:  # whatever is computed from this answer is not remembered
                self.world.volatile_answers += 1
            return method.fn(self, *args)  # type: ignore[no-any-return]
        return self._run_dsl(method, cls, args, call)  # type: ignore[arg-type]

    def _run_dsl(
        self, method: DslMethod, cls: PartClass, args: Sequence[Value], call: Call | None
    ) -> Value:
        evaluator = call.evaluator if call is not None else self.world.evaluator
        code = method.code
        if (
            code is not None
            and evaluator.compiled
            and evaluator.depth + code.reach < evaluator._max_depth
            and code.runs_in(evaluator)
        ):
            # Exactly the evaluator's answer, steps and errors (see methodcode), when the
            # body's nesting stays under the depth limit and the language is the code's.
            try:
                return code.fn(evaluator, self, cls, *args)  # type: ignore[no-any-return]
            except UserError as exc:
                exc.with_context(f"method '{method.name}' of class '{method.owner}'", method.span)
                raise
        owner = cls
        while owner.key != method.owner and owner.parent is not None:
            owner = owner.parent
        bindings: dict[str, Value] = {"self": self, "super": _Super(self, owner)}
        for param, value in zip(method.params, args, strict=True):
            bindings[param] = value
        try:
            return evaluator.eval_body(method.body, Environment(bindings))
        except UserError as exc:
            exc.with_context(f"method '{method.name}' of class '{method.owner}'", method.span)
            raise

    def _unknown(self, key: str, call: Call | None) -> PartError:
        known = ", ".join(sorted(self._messages))
        return PartError(
            f"{self.name} (a {self.cls.name}) does not understand '{key}'",
            call.span if call else None,
            code="part/unknown-message",
            hint=f"it understands: {known}",
        )

    # --- geometry helpers for Python methods -------------------------------------

    def robot_position(self) -> Vec3:
        """The bottom centre in the robot frame."""
        return self.world.table_to_robot(self.position)

    @property
    def top_z(self) -> float:
        """z of the top face in the robot frame."""
        return self.robot_position()[2] + self.size[2]


class _Super:
    """``super`` inside a DSL method: answers with the parent class's methods, on ``self``."""

    __slots__ = ("owner", "part")

    def __init__(self, part: Part, owner: PartClass) -> None:
        self.part = part
        self.owner = owner

    def __repr__(self) -> str:
        return f"super of {self.owner.name}"

    def vrteach_messages(self) -> Sequence[str]:
        parent = self.owner.parent
        return cast("Sequence[str]", parent.messages if parent is not None else frozenset())

    def vrteach_send(self, message: str, args: Sequence[Value], call: Call) -> Value:
        parent = self.owner.parent
        if parent is None:  # vrteach_messages is empty then; the evaluator never gets here
            raise InternalError("super of the root class")
        return self.part._dispatch(parent, message, args, call)


# --- the root class ``object``: a part's state, in the robot frame ----------------


def _vec3(p: Vec3) -> Value:
    return new_vector(Vector, (float(p[0]), float(p[1]), float(p[2])))


def _part_arg(value: Value, what: str) -> Part:
    if type(value) is not Part:
        raise EvalError(f"{what} must be a part, not {describe(value)}", code="part/type")
    return value


def _number(value: Value, what: str) -> float:
    if type(value) not in (int, float):
        raise EvalError(f"{what} must be a number, not {describe(value)}", code="part/type")
    return float(value)  # type: ignore[arg-type]


def _o_kind(p: Part) -> Value:
    return Symbol(p.kind)


def _o_color(p: Part) -> Value:
    return Symbol(p.color) if p.color else None


def _o_name(p: Part) -> Value:
    return p.name


def _o_class(p: Part) -> Value:
    return Symbol(p.cls.name)


def _o_is_a(p: Part, name: Value) -> Value:
    if type(name) is not Symbol:
        raise EvalError(f"is-a? takes a class name, not {describe(name)}", code="part/type")
    return p.cls.is_a(name.key)


def _o_position(p: Part) -> Value:
    return _vec3(p.world.table_to_robot(p.position))


def _o_table_position(p: Part) -> Value:
    return _vec3(p.position)


def _o_center(p: Part) -> Value:
    x, y, z = p.robot_position()
    return vector((x, y, z + p.size[2] / 2.0))


def _o_size(p: Part) -> Value:
    return _vec3(p.size)


def _o_width(p: Part) -> Value:
    return p.size[0]


def _o_depth(p: Part) -> Value:
    return p.size[1]


def _o_height(p: Part) -> Value:
    return p.size[2]


def _o_yaw(p: Part) -> Value:
    return p.yaw


def _o_bottom(p: Part) -> Value:
    return p.world.table_to_robot(p.position)[2]


def _o_top(p: Part) -> Value:
    return p.world.table_to_robot(p.position)[2] + p.size[2]


def _o_held_p(p: Part) -> Value:
    return p.world.held_part() is p


def _o_gripper_part(p: Part) -> Value:
    """The part in the gripper (any part can be asked), or nil."""
    return p.world.held_part()


def _o_supports(p: Part) -> Value:
    return p.supports


def _o_resting(p: Part) -> Value:
    return p.world.resting_on(p)


def _o_inserted_in(p: Part) -> Value:
    return p.inserted_in


def _o_contents(p: Part) -> Value:
    return p.world.inserted_into(p)


def _o_stack_top(p: Part) -> Value:
    """z of the highest top among the parts resting on this one, else this part's bottom."""
    tops = [q.top_z for q in p.world.resting_on(p)]
    return max(tops) if tops else p.robot_position()[2]


def _o_rest_position(p: Part, other: Value) -> Value:
    """Where ``other`` rests when put on this part: on the top face, at its centre."""
    _part_arg(other, "rest-position's argument")
    x, y, _ = p.robot_position()
    tops = [q.top_z for q in p.world.resting_on(p) if q is not other]
    return vector((x, y, max([p.top_z, *tops])))


def _o_insert_position(p: Part, other: Value) -> Value:
    """Where ``other`` stands when inserted into this part: at the centre, on the top face."""
    _part_arg(other, "insert-position's argument")
    x, y, _ = p.robot_position()
    return vector((x, y, p.top_z))


def _o_robot_point(p: Part, x: Value, y: Value, z: Value) -> Value:
    """A table-frame point in the robot frame (for table placements)."""
    point = (_number(x, "x"), _number(y, "y"), _number(z, "z"))
    return _vec3(p.world.table_to_robot(point))


def _o_distance(p: Part, other: Value) -> Value:
    """The horizontal distance between the two parts' centres."""
    q = _part_arg(other, "distance's argument")
    a, b = p.robot_position(), q.robot_position()
    return math.hypot(a[0] - b[0], a[1] - b[1])


_ROOT_DOC = "The root of every part class: a part's identity, geometry and world state."

_ROOT_METHODS: dict[str, Callable[..., Any]] = {
    "kind": _o_kind,
    "color": _o_color,
    "name": _o_name,
    "class": _o_class,
    "is-a?": _o_is_a,
    "position": _o_position,
    "table-position": _o_table_position,
    "center": _o_center,
    "size": _o_size,
    "width": _o_width,
    "depth": _o_depth,
    "height": _o_height,
    "yaw": _o_yaw,
    "bottom": _o_bottom,
    "top": _o_top,
    "held?": _o_held_p,
    "gripper-part": _o_gripper_part,
    "supports": _o_supports,
    "resting": _o_resting,
    "inserted-in": _o_inserted_in,
    "contents": _o_contents,
    "stack-top": _o_stack_top,
    "rest-position": _o_rest_position,
    "insert-position": _o_insert_position,
    "robot-point": _o_robot_point,
    "distance": _o_distance,
}

ROOT_MESSAGES: tuple[str, ...] = tuple(_ROOT_METHODS)
"""The messages of the root class, in documentation order."""


def default_evaluator(classes: ClassRegistry | None = None) -> Evaluator:
    """A fresh evaluator for DSL methods sent from Python, in the language of ``classes``:
    the core and the ``defun`` functions of the ruleset that defined them (none: the core)."""
    return Evaluator(Limits(), registry=classes.functions if classes is not None else None)


_ = is_receiver
