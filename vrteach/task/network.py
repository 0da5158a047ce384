"""The precedence constraint network of task-level operations, and the robot models it uses.

An *operation* is a ``(pick_up K C)`` and the ``(put K C …)`` that follows
it. Simulating the operations in the operator's order gives every part's
successive poses (*versions*: the initial pose, then one per operation that
moves it), and from those poses the network's edges ``a → b`` ("operation a
must come before operation b"):

* **support** — what a part is put on (or into) must already be in place,
  and must stay there: the operation that brought the support to its pose
  comes first, the one that takes it away again comes after;
* **access** — the robot model's approach for a grasp or a placement must be
  free: every pose of another part that lies in the approach corridor must
  not exist at that moment, so the operation comes before the one that
  creates that pose or after the one that removes it. The RV-M1 approaches
  vertically, so its corridor is the part's footprint (plus finger clearance)
  from the part's bottom up; a pushing robot may instead slide a part in
  from the side under an overhang when the side is free;
* **sequence** — two operations on the same part keep their order.

A pose that nothing ever moves and that blocks an approach makes the task
impossible in any order; that is reported, as is a cycle of edges.

Geometry is axis-aligned boxes around each pose (conservative for turned
parts) in a uniform grid, so building the network is near-linear in the
number of operations.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from vrteach.lang.forms import Float, Form, Int, List, Symbol
from vrteach.lang.printer import to_text
from vrteach.lang.span import Span
from vrteach.task.errors import PlanError
from vrteach.world.layout import Layout, PartSpec

Key = tuple[str, str]
EPS = 0.5
"""mm: surfaces closer than this touch rather than overlap."""


def part_label(key: Key) -> str:
    """``BLOCK RED``: a part as the paper's commands print it."""
    return f"{key[0].upper()} {key[1].upper()}"


# -- operations ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Operation:
    """One task-level operation: pick a part up and put it somewhere."""

    index: int
    """0-based position in the operator's order (shown 1-based: ``op1``)."""
    part: Key
    relation: str
    """``"table"``, ``"on"`` or ``"into"``."""
    targets: tuple[Key, ...] = ()
    at: tuple[float, float] | None = None
    pick: List | None = field(default=None, compare=False)
    put: List | None = field(default=None, compare=False)

    @property
    def name(self) -> str:
        """``op3``."""
        return f"op{self.index + 1}"

    def describe(self) -> str:
        """The put command as text: ``put BLOCK BLUE on BLOCK RED and BLOCK GREEN``."""
        who = part_label(self.part)
        if self.relation == "table":
            assert self.at is not None
            return f"put {who} on TABLE at {self.at[0]:.1f} {self.at[1]:.1f}"
        return f"put {who} {self.relation} " + " and ".join(part_label(t) for t in self.targets)

    def to_json(self) -> dict[str, object]:
        """The operation as a JSON-ready mapping."""
        return {
            "op": self.name,
            "part": " ".join(self.part),
            "relation": self.relation,
            "targets": [" ".join(t) for t in self.targets],
            "at": None if self.at is None else [self.at[0], self.at[1]],
            "commands": [to_text(f) for f in (self.pick, self.put) if f is not None],
        }


def _words(form: List) -> list[Form]:
    return list(form.items)


def _part_at(items: list[Form], i: int, form: List) -> Key:
    if i + 1 >= len(items) or not all(isinstance(x, Symbol) for x in items[i : i + 2]):
        raise PlanError(
            f"expected a part (KIND COLOR) in {to_text(form)}",
            (items[i].span if i < len(items) else None) or form.span,
            code="plan/bad-command",
        )
    a, b = items[i], items[i + 1]
    assert isinstance(a, Symbol) and isinstance(b, Symbol)
    return (a.key, b.key)


def operations(commands: Iterable[Form]) -> list[Operation]:
    """Pair every ``pick_up`` with the ``put`` that follows it; ``PlanError`` when malformed."""
    ops: list[Operation] = []
    held: tuple[Key, List] | None = None
    for form in commands:
        if not isinstance(form, List) or form.head_key not in ("pick_up", "put"):
            raise PlanError(
                f"not a task-level command: {to_text(form)}",
                form.span,
                code="plan/bad-command",
                hint="commands are (pick_up K C) and (put K C on|into …)",
            )
        items = _words(form)
        if form.head_key == "pick_up":
            part = _part_at(items, 1, form)
            if len(items) != 3:
                raise PlanError(
                    f"(pick_up KIND COLOR) takes one part: {to_text(form)}",
                    form.span,
                    code="plan/bad-command",
                )
            if held is not None:
                raise PlanError(
                    f"pick_up {part_label(part)} while still holding {part_label(held[0])}",
                    form.span,
                    code="plan/still-holding",
                    context=[("the earlier pick_up", held[1].span)],
                )
            held = (part, form)
            continue
        part = _part_at(items, 1, form)
        if held is None or held[0] != part:
            raise PlanError(
                f"put {part_label(part)} does not follow a pick_up of {part_label(part)}",
                form.span,
                code="plan/put-without-pick",
            )
        ops.append(_operation(len(ops), part, items, form, held[1]))
        held = None
    if held is not None:
        raise PlanError(
            f"pick_up {part_label(held[0])} is never followed by a put",
            held[1].span,
            code="plan/dangling-pick",
        )
    return ops


def _operation(index: int, part: Key, items: list[Form], put: List, pick: List) -> Operation:
    rel = items[3] if len(items) > 3 else None
    if not isinstance(rel, Symbol) or rel.key not in ("on", "into"):
        raise PlanError(
            f"expected 'on' or 'into' after the part in {to_text(put)}",
            (rel.span if rel is not None else None) or put.span,
            code="plan/bad-command",
        )
    rest = items[4:]
    if rel.key == "on" and rest and isinstance(rest[0], Symbol) and rest[0].key == "table":
        nums = rest[2:]
        if (
            len(rest) != 4
            or not isinstance(rest[1], Symbol)
            or rest[1].key != "at"
            or not all(isinstance(n, (Int, Float)) and not isinstance(n.value, bool) for n in nums)
        ):
            raise PlanError(
                f"a table placement is (put K C on TABLE at X Y): {to_text(put)}",
                put.span,
                code="plan/bad-command",
            )
        x, y = (float(n.value) for n in nums if isinstance(n, (Int, Float)))
        return Operation(index, part, "table", (), (x, y), pick, put)
    targets = [_part_at(items, 4, put)]
    i = 6
    while i < len(items):
        word = items[i]
        if not (isinstance(word, Symbol) and word.key == "and" and rel.key == "on"):
            raise PlanError(
                f"unexpected {to_text(word)} in {to_text(put)}",
                word.span or put.span,
                code="plan/bad-command",
            )
        targets.append(_part_at(items, i + 1, put))
        i += 3
    if part in targets:
        raise PlanError(
            f"cannot put {part_label(part)} on itself", put.span, code="plan/bad-command"
        )
    return Operation(index, part, rel.key, tuple(targets), None, pick, put)


# -- robot models ---------------------------------------------------------------------------


@runtime_checkable
class RobotModel(Protocol):
    """How a robot can approach a part: what the access constraints are made of."""

    @property
    def name(self) -> str:
        """The model's registry name."""
        ...

    @property
    def description(self) -> str:
        """One line for people."""
        ...

    @property
    def clearance(self) -> float:
        """mm of free space the gripper's fingers need around a part's footprint."""
        ...

    @property
    def can_push(self) -> bool:
        """Whether a part may be slid in from the side under an overhang."""
        ...


@dataclass(frozen=True, slots=True)
class ApproachModel:
    """A robot model given by its approach abilities."""

    name: str
    description: str
    clearance: float = 5.0
    can_push: bool = False


ROBOT_MODELS: dict[str, Callable[[], RobotModel]] = {}
"""Robot models by name; :func:`register_robot_model` adds one."""


def register_robot_model(name: str, factory: Callable[[], RobotModel]) -> None:
    """Make a robot model selectable by name (``--robot-model NAME``)."""
    ROBOT_MODELS[name] = factory


def robot_model(name: str | RobotModel) -> RobotModel:
    """The robot model called ``name`` (a model passes through)."""
    if not isinstance(name, str):
        return name
    try:
        return ROBOT_MODELS[name.lower()]()
    except KeyError:
        raise PlanError(
            f"no robot model called {name!r} (known: {', '.join(sorted(ROBOT_MODELS))})",
            code="plan/unknown-robot-model",
        ) from None


register_robot_model(
    "rv-m1",
    lambda: ApproachModel(
        "rv-m1",
        "MOVEMASTER RV-M1: 5 axes, grasps and places with a vertical approach only",
    ),
)
register_robot_model(
    "pusher",
    lambda: ApproachModel(
        "pusher",
        "vertical approach, or slides a part in from the side under an overhang",
        can_push=True,
    ),
)


# -- geometry ------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Version:
    """One pose of a part, from the operation that creates it to the one that ends it."""

    part: Key
    spec: PartSpec
    created: int | None
    """Operation index that puts the part here (``None``: the initial layout)."""
    removed: int | None = None
    """Operation index that takes it away (``None``: it stays to the end)."""
    guides: tuple[Key, ...] = ()
    """Parts it is threaded on or inserted into (they pass through it, not in its way)."""
    box: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    """x0, y0, x1, y1, z0, z1 of its axis-aligned bounding box."""


def _box(p: PartSpec) -> tuple[float, float, float, float, float, float]:
    c, s = abs(math.cos(math.radians(p.yaw))), abs(math.sin(math.radians(p.yaw)))
    hx = c * p.size[0] / 2 + s * p.size[1] / 2
    hy = s * p.size[0] / 2 + c * p.size[1] / 2
    x, y, z = p.position
    return (x - hx, y - hy, x + hx, y + hy, z, z + p.size[2])


class _Grid:
    """Uniform grid over footprints, for near-linear corridor queries."""

    def __init__(self, cell: float) -> None:
        self.cell = cell
        self.cells: dict[tuple[int, int], list[int]] = {}

    def _range(self, x0: float, y0: float, x1: float, y1: float) -> Iterator[tuple[int, int]]:
        c = self.cell
        for i in range(math.floor(x0 / c), math.floor(x1 / c) + 1):
            for j in range(math.floor(y0 / c), math.floor(y1 / c) + 1):
                yield (i, j)

    def add(self, item: int, box: tuple[float, ...]) -> None:
        """File ``item`` under every cell its box's footprint touches."""
        for cell in self._range(box[0], box[1], box[2], box[3]):
            self.cells.setdefault(cell, []).append(item)

    def query(self, x0: float, y0: float, x1: float, y1: float) -> set[int]:
        """Every item filed in a cell the rectangle touches."""
        out: set[int] = set()
        for cell in self._range(x0, y0, x1, y1):
            out.update(self.cells.get(cell, ()))
        return out


@dataclass(frozen=True, slots=True)
class Edge:
    """``before`` must come before ``after`` (operation indices), and why."""

    before: int
    after: int
    kind: str
    """``"support"``, ``"access"`` (grasp or placement approach) or ``"sequence"``."""
    parts: tuple[Key, Key]
    """(the part whose operation is constrained, the part that constrains it)."""
    reason: str

    def to_json(self) -> dict[str, object]:
        """The edge as a JSON-ready mapping (operations 1-based as ``opN``)."""
        return {
            "before": f"op{self.before + 1}",
            "after": f"op{self.after + 1}",
            "kind": self.kind,
            "parts": [" ".join(p) for p in self.parts],
            "reason": self.reason,
        }


@dataclass(frozen=True, slots=True)
class Violation:
    """A step of a sequence the robot model cannot perform."""

    step: int
    """0-based position in the sequence."""
    op: int
    kind: str
    parts: tuple[Key, ...]
    message: str


@dataclass
class Network:
    """Operations, their poses and the precedence edges between them."""

    operations: list[Operation]
    versions: list[Version]
    robot: RobotModel
    edges: dict[tuple[int, int], Edge] = field(default_factory=dict)
    start: dict[int, int] = field(default_factory=dict)
    """Operation index → the version its part has before it."""
    result: dict[int, int] = field(default_factory=dict)
    """Operation index → the version it creates."""
    supports: dict[int, tuple[int, ...]] = field(default_factory=dict)
    """Operation index → the versions its placement rests on or goes into."""
    grid: _Grid | None = field(default=None, repr=False)

    def successors(self) -> list[list[int]]:
        """Adjacency lists ``after`` of every operation, in a deterministic order."""
        out: list[list[int]] = [[] for _ in self.operations]
        for a, b in sorted(self.edges):
            out[a].append(b)
        return out

    def to_json(self) -> dict[str, object]:
        """Operations and edges as JSON-ready mappings."""
        return {
            "robot_model": self.robot.name,
            "operations": [op.to_json() for op in self.operations],
            "edges": [self.edges[k].to_json() for k in sorted(self.edges)],
        }


def _hole_floor(q: PartSpec) -> float:
    bore = q.attr("floor")
    return q.position[2] + (bore[0] if bore else 0.2 * q.size[2])


def build_network(
    ops: Sequence[Operation], layout: Layout, robot: RobotModel | str = "rv-m1"
) -> Network:
    """The precedence network of ``ops`` (in the operator's order) over ``layout``'s parts."""
    model = robot_model(robot)
    parts = {p.key: p for p in layout.parts}
    for op in ops:
        for key in (op.part, *op.targets):
            if key not in parts:
                raise PlanError(
                    f"{op.name} ({op.describe()}) names {part_label(key)}, "
                    f"which the layout {layout.name!r} does not have",
                    op.put.span if op.put is not None else None,
                    code="plan/unknown-part",
                )
    versions: list[Version] = []
    current: dict[Key, int] = {}
    for p in layout.parts:
        current[p.key] = len(versions)
        versions.append(Version(p.key, p, None, box=_box(p)))
    net = Network(list(ops), versions, model)
    sizes = sorted(max(p.size[0], p.size[1]) for p in layout.parts) or [50.0]
    grid = _Grid(max(2.0 * sizes[len(sizes) // 2], 20.0))
    for i, v in enumerate(versions):
        grid.add(i, v.box)

    for op in ops:
        before = current[op.part]
        old = versions[before]
        spec, guides = _placed(
            op, old.spec, {k: versions[current[k]] for k in op.targets}, versions, current, grid
        )
        versions[before] = _ended(old, op.index)
        new_index = len(versions)
        new = Version(op.part, spec, op.index, None, guides, _box(spec))
        versions.append(new)
        grid.add(new_index, new.box)
        net.start[op.index] = before
        net.result[op.index] = new_index
        # What the placement rests on: the targets and whatever it sits on geometrically.
        rest = {current[k] for k in op.targets}
        for j in grid.query(*new.box[:4]):
            w = versions[j]
            if w.part == op.part or j == before:
                continue
            if (
                _alive(w, op.index)
                and abs(w.box[5] - new.box[4]) <= EPS
                and _overlap_xy(w.box, new.box, 1.0)
            ):
                rest.add(j)
        net.supports[op.index] = tuple(sorted(rest))
        current[op.part] = new_index
    net.grid = grid
    _add_edges(net, grid)
    return net


def _alive(v: Version, op_index: int) -> bool:
    """Whether version ``v`` exists while operation ``op_index`` (operator's order) runs."""
    started = v.created is None or v.created < op_index
    ended = v.removed is not None and v.removed < op_index
    return started and not ended


def _ended(v: Version, op_index: int) -> Version:
    return Version(v.part, v.spec, v.created, op_index, v.guides, v.box)


def _overlap_xy(a: tuple[float, ...], b: tuple[float, ...], margin: float = 0.0) -> bool:
    return (
        a[0] < b[2] - margin
        and b[0] < a[2] - margin
        and a[1] < b[3] - margin
        and b[1] < a[3] - margin
    )


def _placed(
    op: Operation,
    old: PartSpec,
    targets: dict[Key, Version],
    versions: list[Version],
    current: dict[Key, int],
    grid: _Grid,
) -> tuple[PartSpec, tuple[Key, ...]]:
    """Where ``op`` leaves its part (in the operator's order), and the parts guiding it."""
    if op.relation == "table":
        assert op.at is not None
        return old.moved((op.at[0], op.at[1], 0.0)), ()
    tvs = [targets[k] for k in op.targets]
    x = sum(t.spec.position[0] for t in tvs) / len(tvs)
    y = sum(t.spec.position[1] for t in tvs) / len(tvs)
    if op.relation == "into":
        q = tvs[0].spec
        return old.moved((x, y, _hole_floor(q))), (q.key,)
    if len(tvs) == 1 and old.kind == "ring" and tvs[0].spec.kind == "pole":
        # A ring slides down the pole onto whatever is already threaded on it.
        pole = tvs[0].spec
        z = pole.position[2]
        for i in grid.query(
            pole.position[0] - 1, pole.position[1] - 1, pole.position[0] + 1, pole.position[1] + 1
        ):
            v = versions[i]
            if current.get(v.part) == i and pole.key in v.guides:
                z = max(z, v.spec.top)
        return old.moved((x, y, z)), (pole.key,)
    guides: tuple[Key, ...] = ()
    if len(tvs) == 1 and old.kind == "ring":
        guides = tvs[0].guides
    return old.moved((x, y, max(t.spec.top for t in tvs))), guides


def _add(net: Network, a: int, b: int, kind: str, parts: tuple[Key, Key], reason: str) -> None:
    if a == b:
        return
    old = net.edges.get((a, b))
    # One edge per pair; the most telling reason wins (support explains more than access).
    if old is None or _RANK[kind] < _RANK[old.kind]:
        net.edges[(a, b)] = Edge(a, b, kind, parts, reason)


_RANK = {"support": 0, "sequence": 1, "access": 2}


def _corridor(v: Version, clearance: float) -> tuple[float, float, float, float, float]:
    x0, y0, x1, y1, z0, _ = v.box
    return (x0 - clearance, y0 - clearance, x1 + clearance, y1 + clearance, z0 + EPS)


def _in_corridor(w: Version, cor: tuple[float, float, float, float, float]) -> bool:
    x0, y0, x1, y1, _, z1 = w.box
    return x0 < cor[2] and cor[0] < x1 and y0 < cor[3] and cor[1] < y1 and z1 > cor[4]


def blockers(net: Network, v: Version, grid: _Grid | None = None) -> list[int]:
    """Versions of other parts inside the vertical approach corridor of pose ``v``."""
    cor = _corridor(v, net.robot.clearance)
    if grid is None:
        candidates: Iterable[int] = range(len(net.versions))
    else:
        candidates = sorted(grid.query(*cor[:4]))
    out = []
    for j in candidates:
        w = net.versions[j]
        if w.part == v.part or w.part in v.guides or v.part in w.guides:
            continue
        if _in_corridor(w, cor):
            out.append(j)
    return out


def _pushable(net: Network, v: Version, blocker: Version, grid: _Grid) -> bool:
    """A pushing robot can slide pose ``v`` in under ``blocker`` from a free side.

    It sets the part down beside the overhang and pushes it in, so the blocker must leave
    room above the part, a patch the part's size just outside the overhang must be free
    from the table up, and the way from there to the place free at the part's height — of
    every pose any part ever has there: the answer must not depend on the order, or the
    network and the simulation would disagree.
    """
    if not net.robot.can_push or blocker.box[4] < v.box[5] - EPS:
        return False
    x0, y0, x1, y1, z0, z1 = v.box
    bx0, by0, bx1, by1 = blocker.box[:4]
    c = net.robot.clearance
    w, d = x1 - x0 + c, y1 - y0 + c
    right, left, back, front = max(x1, bx1), min(x0, bx0), max(y1, by1), min(y0, by0)
    for patch, path in (
        ((right, y0 - c, right + w, y1 + c), (x1, y0, right, y1)),
        ((left - w, y0 - c, left, y1 + c), (left, y0, x0, y1)),
        ((x0 - c, back, x1 + c, back + d), (x0, y1, x1, back)),
        ((x0 - c, front - d, x1 + c, front), (x0, front, x1, y0)),
    ):
        if _free(net, grid, patch, z0, None, v.part, None) and _free(
            net, grid, path, z0, z1, v.part, blocker.part
        ):
            return True
    return False


def _free(
    net: Network,
    grid: _Grid,
    area: tuple[float, float, float, float],
    z0: float,
    z1: float | None,
    me: Key,
    ignore: Key | None,
) -> bool:
    """No pose of another part meets ``area`` between heights z0 and z1 (None: no top)."""
    ax0, ay0, ax1, ay1 = area
    if ax0 >= ax1 or ay0 >= ay1:
        return True
    for j in sorted(grid.query(ax0, ay0, ax1, ay1)):
        o = net.versions[j]
        if o.part in (me, ignore):
            continue
        ox0, oy0, ox1, oy1, oz0, oz1 = o.box
        meets = ox0 < ax1 and ax0 < ox1 and oy0 < ay1 and ay0 < oy1 and oz1 > z0 + EPS
        if meets and (z1 is None or oz0 < z1 - EPS):
            return False
    return True


def _add_edges(net: Network, grid: _Grid) -> None:
    vs = net.versions
    last_op: dict[Key, int] = {}
    for op in net.operations:
        i = op.index
        if op.part in last_op:
            _add(
                net,
                last_op[op.part],
                i,
                "sequence",
                (op.part, op.part),
                f"both operations move {part_label(op.part)}",
            )
        last_op[op.part] = i
        for j in net.supports[i]:
            w = vs[j]
            if w.created is not None:
                _add(
                    net,
                    w.created,
                    i,
                    "support",
                    (op.part, w.part),
                    f"{part_label(op.part)} is put on {part_label(w.part)}, "
                    "which must be in place first",
                )
            if w.removed is not None:
                _add(
                    net,
                    i,
                    w.removed,
                    "support",
                    (op.part, w.part),
                    f"{part_label(w.part)} must stay in place under {part_label(op.part)}",
                )
        for what, v in (("grasp", vs[net.start[i]]), ("placement", vs[net.result[i]])):
            for j in blockers(net, v, grid):
                w = vs[j]
                if what == "placement" and _pushable(net, v, w, grid):
                    continue
                _access_edge(net, op, what, w)


def _access_edge(net: Network, op: Operation, what: str, w: Version) -> None:
    i = op.index
    who, other = part_label(op.part), part_label(w.part)
    approach = f"the {net.robot.name} approach for the {what} of {who}"
    if w.created is None and w.removed is None:
        raise PlanError(
            f"{op.name} ({op.describe()}) is impossible in any order: {approach} is blocked "
            f"by {other}, which no operation moves",
            op.put.span if op.put is not None else None,
            code="plan/blocked",
            hint="move the blocking part away first, or choose a robot model that can push",
        )
    # The blocking pose must not exist during op: op comes before it appears or after it goes.
    before_ok = w.created is not None
    after_ok = w.removed is not None
    if before_ok and after_ok:
        assert w.created is not None
        use_before = i < w.created  # keep the operator's choice
    else:
        use_before = before_ok
    if use_before:
        assert w.created is not None
        _add(
            net,
            i,
            w.created,
            "access",
            (op.part, w.part),
            f"once {other} is in place it blocks {approach}",
        )
    else:
        assert w.removed is not None
        _add(
            net,
            w.removed,
            i,
            "access",
            (op.part, w.part),
            f"{other} stands in {approach} until it is moved",
        )


def simulate(net: Network, order: Sequence[int]) -> list[Violation]:
    """Run ``order`` (operation indices) against the robot model; every step it cannot do."""
    vs = net.versions
    alive = {j for j, v in enumerate(vs) if v.created is None}
    out: list[Violation] = []
    seen: set[int] = set()
    for step, i in enumerate(order):
        op = net.operations[i]
        if i in seen:
            out.append(Violation(step, i, "repeat", (op.part,), f"{op.name} appears twice"))
            continue
        seen.add(i)
        start, result = net.start[i], net.result[i]
        if start not in alive:
            out.append(
                Violation(
                    step,
                    i,
                    "sequence",
                    (op.part,),
                    f"{op.name}: {part_label(op.part)} is not where it is expected",
                )
            )
        for j in net.supports[i]:
            if j not in alive:
                out.append(
                    Violation(
                        step,
                        i,
                        "support",
                        (op.part, vs[j].part),
                        f"{op.name}: {part_label(vs[j].part)} is not in place "
                        f"to hold {part_label(op.part)}",
                    )
                )
        for what, v in (("grasp", vs[start]), ("placement", vs[result])):
            for j in blockers(net, v, _full_grid(net)):
                if j not in alive:
                    continue
                if what == "placement" and _pushable(net, v, vs[j], _full_grid(net)):
                    continue
                out.append(
                    Violation(
                        step,
                        i,
                        "access",
                        (op.part, vs[j].part),
                        f"{op.name}: {part_label(vs[j].part)} blocks the "
                        f"{net.robot.name} approach for the {what} of "
                        f"{part_label(op.part)}",
                    )
                )
        alive.discard(start)
        alive.add(result)
    if len(seen) != len(net.operations):
        missing = [net.operations[i].name for i in range(len(net.operations)) if i not in seen]
        out.append(Violation(len(order), -1, "missing", (), "missing " + ", ".join(missing)))
    return out


def _full_grid(net: Network) -> _Grid:
    if net.grid is None:
        sizes = sorted(v.box[2] - v.box[0] for v in net.versions) or [50.0]
        net.grid = _Grid(max(2.0 * sizes[len(sizes) // 2], 20.0))
        for j, v in enumerate(net.versions):
            net.grid.add(j, v.box)
    return net.grid


def span_of_op(op: Operation) -> Span | None:
    """The source span of an operation's put command (for error messages)."""
    return op.put.span if op.put is not None else None
