"""Replanning: the operator's order of operations, checked and changed only where it must be.

The default replanner (``"precedence"``) builds the precedence network of the
operations (:mod:`vrteach.task.network`) and orders it topologically, always
taking, among the operations whose predecessors are done, the one the
operator did first. That order *is* the operator's order whenever the
operator's order respects every edge, and otherwise moves as little as the
edges force (it is the lexicographically smallest order the network allows).
The result is checked by simulating it against the robot model; every
change is explained by the edge that forced it.

The paper's case: A and B on the table, C across them, D under C. The
RV-M1 places vertically, so once C is in place it covers D's place, and
op1-op2-op3-op4 becomes op1-op2-op4-op3.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from vrteach.lang.errors import InternalError
from vrteach.lang.forms import Form, List
from vrteach.lang.printer import to_text
from vrteach.task.errors import PlanError
from vrteach.task.network import (
    Edge,
    Network,
    Operation,
    RobotModel,
    build_network,
    operations,
    simulate,
)
from vrteach.task.network import robot_model as _robot_model
from vrteach.world.layout import Layout


@dataclass(frozen=True, slots=True)
class Change:
    """One constraint the operator's order broke, and what the plan does about it."""

    edge: Edge
    text: str

    def to_json(self) -> dict[str, object]:
        """The change as a JSON-ready mapping."""
        return {**self.edge.to_json(), "text": self.text}


@dataclass
class Plan:
    """A replanned task: the commands in the planned order, with the why of every change."""

    commands: list[List]
    """The task-level commands in the planned order (each pick_up followed by its put)."""
    operator_order: list[int]
    """Operation indices (0-based) in the operator's order: ``[0, 1, 2, …]``."""
    planned_order: list[int]
    changes: list[Change]
    network: Network
    moved: list[tuple[int, int, int]] = field(default_factory=list)
    """(operation, operator position, planned position) of every operation that moved."""

    @property
    def unchanged(self) -> bool:
        """Whether the operator's order was kept as it was."""
        return self.planned_order == self.operator_order

    def order_names(self, order: Sequence[int] | None = None) -> str:
        """``op1-op2-op4-op3``."""
        seq = self.planned_order if order is None else order
        return "-".join(f"op{i + 1}" for i in seq)

    def to_json(self) -> dict[str, object]:
        """The plan as a JSON-ready mapping."""
        return {
            "robot_model": self.network.robot.name,
            "operator_order": [f"op{i + 1}" for i in self.operator_order],
            "planned_order": [f"op{i + 1}" for i in self.planned_order],
            "unchanged": self.unchanged,
            "changes": [c.to_json() for c in self.changes],
            "moved": [{"op": f"op{i + 1}", "from": a + 1, "to": b + 1} for i, a, b in self.moved],
            "commands": [to_text(c) for c in self.commands],
            "network": self.network.to_json(),
        }

    def __str__(self) -> str:
        ops = self.network.operations
        lines = [f"robot model: {self.network.robot.name}"]
        for op in ops:
            lines.append(f"  {op.name}: {op.describe()}")
        lines.append(f"operator order: {self.order_names(self.operator_order)}")
        lines.append(f"planned order:  {self.order_names()}")
        if self.unchanged:
            lines.append("the operator's order is feasible; it is kept")
        for c in self.changes:
            lines.append(f"  {c.text}")
        return "\n".join(lines)


@runtime_checkable
class Replanner(Protocol):
    """Orders operations so the robot can perform them."""

    name: str

    def replan(self, commands: Sequence[Form], layout: Layout, robot: RobotModel) -> Plan:
        """The plan for ``commands`` over ``layout``; ``PlanError`` when none exists."""
        ...


REPLANNERS: dict[str, Callable[[], Replanner]] = {}
"""Replanner factories by name."""


def register_replanner(name: str, factory: Callable[[], Replanner]) -> None:
    """Make a replanner selectable by name."""
    REPLANNERS[name] = factory


def get_replanner(name: str = "precedence") -> Replanner:
    """A new replanner of the registered kind ``name``."""
    try:
        return REPLANNERS[name]()
    except KeyError:
        raise PlanError(
            f"no replanner called {name!r} (known: {', '.join(sorted(REPLANNERS))})",
            code="plan/unknown-replanner",
        ) from None


def stable_order(n: int, edges: Iterable[tuple[int, int]]) -> list[int] | None:
    """The smallest topological order of ``0..n-1`` by index; ``None`` on a cycle."""
    succ: list[list[int]] = [[] for _ in range(n)]
    indeg = [0] * n
    for a, b in edges:
        succ[a].append(b)
        indeg[b] += 1
    ready = [i for i in range(n) if indeg[i] == 0]
    heapq.heapify(ready)
    order: list[int] = []
    while ready:
        i = heapq.heappop(ready)
        order.append(i)
        for j in succ[i]:
            indeg[j] -= 1
            if indeg[j] == 0:
                heapq.heappush(ready, j)
    return order if len(order) == n else None


def find_cycle(n: int, edges: Iterable[tuple[int, int]]) -> list[int]:
    """One directed cycle ``[a, b, …, a]`` among ``edges`` (``[]`` when acyclic)."""
    succ: list[list[int]] = [[] for _ in range(n)]
    for a, b in sorted(edges):
        succ[a].append(b)
    colour = [0] * n  # 0 new, 1 on the stack, 2 done
    for root in range(n):
        if colour[root]:
            continue
        stack: list[tuple[int, int]] = [(root, 0)]
        path = [root]
        colour[root] = 1
        while stack:
            node, k = stack[-1]
            if k < len(succ[node]):
                stack[-1] = (node, k + 1)
                nxt = succ[node][k]
                if colour[nxt] == 1:
                    return [*path[path.index(nxt) :], nxt]
                if colour[nxt] == 0:
                    colour[nxt] = 1
                    stack.append((nxt, 0))
                    path.append(nxt)
            else:
                colour[node] = 2
                stack.pop()
                path.pop()
    return []


class PrecedenceReplanner:
    """The default: precedence network + stable topological order + feasibility simulation."""

    name = "precedence"

    def replan(self, commands: Sequence[Form], layout: Layout, robot: RobotModel) -> Plan:
        """Plan ``commands`` (operator's order) over ``layout`` for ``robot``."""
        ops = operations(commands)
        net = build_network(ops, layout, robot)
        n = len(ops)
        order = stable_order(n, net.edges)
        if order is None:
            raise _cycle_error(net)
        problems = simulate(net, order)
        if problems:
            raise PlanError(
                "no order of the operations passes the feasibility simulation: "
                + "; ".join(v.message for v in problems[:5]),
                code="plan/infeasible",
            )
        operator = list(range(n))
        position = {op: k for k, op in enumerate(order)}
        changes = [
            Change(e, _explain(e, ops))
            for (a, b), e in sorted(net.edges.items())
            if a > b  # an edge against the operator's order forces a change
        ]
        moved = [(i, i, position[i]) for i in operator if position[i] != i]
        cmds: list[List] = []
        for i in order:
            op = ops[i]
            if op.pick is None or op.put is None:
                raise InternalError("operation without its commands")
            cmds.extend([op.pick, op.put])
        return Plan(cmds, operator, order, changes, net, moved)


def _explain(e: Edge, ops: Sequence[Operation]) -> str:
    a, b = ops[e.before], ops[e.after]
    return (
        f"{a.name} ({a.describe()}) now comes before {b.name} ({b.describe()}): "
        f"{e.kind} constraint: {e.reason}"
    )


def _cycle_error(net: Network) -> PlanError:
    ops = net.operations
    cycle = find_cycle(len(ops), net.edges)
    steps = []
    for a, b in itertools.pairwise(cycle):
        e = net.edges[(a, b)]
        steps.append(f"{ops[a].name} before {ops[b].name} ({e.kind}: {e.reason})")
    names = " -> ".join(ops[i].name for i in cycle)
    first = ops[cycle[0]] if cycle else None
    return PlanError(
        f"the operations cannot be ordered: the constraints form a cycle {names}: "
        + "; ".join(steps),
        first.put.span if first is not None and first.put is not None else None,
        code="plan/cycle",
        hint="no sequence lets the robot do this; change the task or the robot model",
    )


register_replanner("precedence", PrecedenceReplanner)


def replan(
    commands: Sequence[Form],
    layout: Layout,
    robot_model: str | RobotModel = "rv-m1",
    *,
    replanner: str = "precedence",
) -> Plan:
    """Check the operator's order of ``commands`` over ``layout`` and change it where it must."""
    return get_replanner(replanner).replan(commands, layout, _robot_model(robot_model))
