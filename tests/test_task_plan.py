"""The precedence network and the replanner: the paper's case, robot models, errors, properties."""

from __future__ import annotations

import heapq
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vrteach.lang.forms import Form
from vrteach.lang.printer import to_text
from vrteach.lang.reader import read
from vrteach.resources import data_dir
from vrteach.task import PlanError, build_network, operations, replan, simulate
from vrteach.task.workload import random_workload
from vrteach.world.layout import load_layout, read_layouts

LAYOUTS = data_dir("rulesets") / "layouts"

MODELS = ("rv-m1", "pusher")
BRIDGE = load_layout(LAYOUTS / "bridge-task.vrl")
BRIDGE_COMMANDS = read(
    """(pick_up BLOCK BLUE) (put BLOCK BLUE on TABLE at -60.0 300.0)
       (pick_up BLOCK RED) (put BLOCK RED on TABLE at 60.0 300.0)
       (pick_up BLOCK GREEN) (put BLOCK GREEN on BLOCK BLUE and BLOCK RED)
       (pick_up BLOCK YELLOW) (put BLOCK YELLOW on TABLE at 0.0 300.0)""",
    "bridge.cmd",
)


def test_the_papers_case_becomes_op1_op2_op4_op3() -> None:
    plan = replan(BRIDGE_COMMANDS, BRIDGE)
    assert plan.order_names(plan.operator_order) == "op1-op2-op3-op4"
    assert plan.order_names() == "op1-op2-op4-op3"
    assert str(plan) == "\n".join(
        [
            "robot model: rv-m1",
            "  op1: put BLOCK BLUE on TABLE at -60.0 300.0",
            "  op2: put BLOCK RED on TABLE at 60.0 300.0",
            "  op3: put BLOCK GREEN on BLOCK BLUE and BLOCK RED",
            "  op4: put BLOCK YELLOW on TABLE at 0.0 300.0",
            "operator order: op1-op2-op3-op4",
            "planned order:  op1-op2-op4-op3",
            "  op4 (put BLOCK YELLOW on TABLE at 0.0 300.0) now comes before op3 (put BLOCK "
            "GREEN on BLOCK BLUE and BLOCK RED): access constraint: once BLOCK GREEN is in "
            "place it blocks the rv-m1 approach for the placement of BLOCK YELLOW",
        ]
    )
    assert [to_text(c) for c in plan.commands[4:]] == [
        "(pick_up BLOCK YELLOW)",
        "(put BLOCK YELLOW on TABLE at 0.0 300.0)",
        "(pick_up BLOCK GREEN)",
        "(put BLOCK GREEN on BLOCK BLUE and BLOCK RED)",
    ]
    edges = {(e.before, e.after): e.kind for e in plan.network.edges.values()}
    assert edges == {(0, 2): "support", (1, 2): "support", (3, 2): "access"}
    assert plan.moved == [(2, 2, 3), (3, 3, 2)]
    data = plan.to_json()
    assert data["planned_order"] == ["op1", "op2", "op4", "op3"]
    assert data["changes"][0]["kind"] == "access"
    assert data["changes"][0]["parts"] == ["block yellow", "block green"]


def test_a_robot_that_can_push_keeps_the_operators_order() -> None:
    plan = replan(BRIDGE_COMMANDS, BRIDGE, "pusher")
    assert plan.unchanged
    assert plan.changes == []
    assert str(plan).endswith("the operator's order is feasible; it is kept")


def test_rings_stack_on_the_pole_in_the_taught_order() -> None:
    lay = load_layout(LAYOUTS / "rings-on-pole-task.vrl")
    cmds = read(
        "(pick_up RING BLUE) (put RING BLUE on POLE GREEN) "
        "(pick_up RING RED) (put RING RED on POLE GREEN)"
    )
    plan = replan(cmds, lay)
    assert plan.unchanged
    (edge,) = plan.network.edges.values()
    assert (edge.before, edge.after, edge.kind) == (0, 1, "support")
    assert edge.reason == "RING RED is put on RING BLUE, which must be in place first"
    second = plan.network.versions[plan.network.result[1]].spec
    assert second.position == (60.0, 320.0, 12.0)  # on top of the blue ring (12 mm)


def test_peg_into_hole_and_block_on_blocks_are_kept() -> None:
    peg = replan(
        read("(pick_up PEG GREEN) (put PEG GREEN into HOLE RED)"),
        load_layout(LAYOUTS / "peg-in-hole-task.vrl"),
    )
    assert peg.unchanged
    assert peg.network.versions[peg.network.result[0]].spec.position == pytest.approx(
        (-90.0, 320.0, 6.4)
    )
    blocks = replan(
        read("(pick_up BLOCK YELLOW) (put BLOCK YELLOW on BLOCK RED and BLOCK GREEN)"),
        load_layout(LAYOUTS / "block-on-blocks-task.vrl"),
    )
    assert blocks.unchanged


SWAP = read_layouts(
    """(deflayout swap
  (part block red (position -50 300 0) (size 40 40 40))
  (part block green (position 50 300 0) (size 40 40 40))
  (part hole blue (position 0 200 0) (size 60 60 30)))"""
)[0]


def test_a_cycle_is_reported_with_the_cycle() -> None:
    cmds = read(
        "(pick_up BLOCK RED) (put BLOCK RED on TABLE at 50 300)\n"
        "(pick_up BLOCK GREEN) (put BLOCK GREEN on TABLE at -50 300)",
        "swap.cmd",
    )
    with pytest.raises(PlanError) as err:
        replan(cmds, SWAP)
    assert err.value.code == "plan/cycle"
    assert err.value.render() == "\n".join(
        [
            "swap.cmd:1:21: the operations cannot be ordered: the constraints form a cycle "
            "op1 -> op2 -> op1: op1 before op2 (access: once BLOCK GREEN is in place it blocks "
            "the rv-m1 approach for the grasp of BLOCK RED); op2 before op1 (access: BLOCK "
            "GREEN stands in the rv-m1 approach for the placement of BLOCK RED until it is "
            "moved)",
            "    (pick_up BLOCK RED) (put BLOCK RED on TABLE at 50 300)",
            "                        ^~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~",
            "hint: no sequence lets the robot do this; change the task or the robot model",
        ]
    )


def test_a_part_nothing_moves_can_block_for_ever() -> None:
    cmds = read("(pick_up BLOCK RED) (put BLOCK RED on TABLE at 10 210)", "b.cmd")
    with pytest.raises(PlanError) as err:
        replan(cmds, SWAP)
    assert err.value.code == "plan/blocked"
    assert str(err.value) == (
        "b.cmd:1:21: op1 (put BLOCK RED on TABLE at 10.0 210.0) is impossible in any order: "
        "the rv-m1 approach for the placement of BLOCK RED is blocked by HOLE BLUE, which no "
        "operation moves"
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "(put BLOCK RED on TABLE at 1 2)",
            "c:1:1: put BLOCK RED does not follow a pick_up of BLOCK RED",
        ),
        ("(pick_up BLOCK RED)", "c:1:1: pick_up BLOCK RED is never followed by a put"),
        (
            "(pick_up BLOCK RED) (pick_up BLOCK GREEN)",
            "c:1:21: pick_up BLOCK GREEN while still holding BLOCK RED",
        ),
        (
            "(pick_up BLOCK RED) (put BLOCK RED under BLOCK GREEN)",
            "c:1:36: expected 'on' or 'into' after the part in (put BLOCK RED under BLOCK GREEN)",
        ),
        (
            "(pick_up BLOCK RED) (put BLOCK RED on TABLE at 1)",
            "c:1:21: a table placement is (put K C on TABLE at X Y): (put BLOCK RED on TABLE at 1)",
        ),
        ("(move BLOCK RED)", "c:1:1: not a task-level command: (move BLOCK RED)"),
        (
            "(pick_up BLOCK WHITE) (put BLOCK WHITE on BLOCK RED)",
            "c:1:23: op1 (put BLOCK WHITE on BLOCK RED) names BLOCK WHITE, which the layout "
            "'swap' does not have",
        ),
    ],
)
def test_malformed_commands(text: str, message: str) -> None:
    with pytest.raises(PlanError) as err:
        replan(read(text, "c"), SWAP)
    assert str(err.value) == message


def test_unknown_robot_model() -> None:
    with pytest.raises(PlanError) as err:
        replan(BRIDGE_COMMANDS, BRIDGE, "scara")
    assert str(err.value) == "no robot model called 'scara' (known: pusher, rv-m1)"


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000), st.integers(1, 40), st.floats(0.0, 1.0), st.sampled_from(MODELS))
def test_planned_orders_respect_every_edge_and_simulate(
    seed: int, n: int, under: float, model: str
) -> None:
    w = random_workload(seed, n, under=under)
    plan = replan(w.commands, w.layout, model)
    pos = {op: k for k, op in enumerate(plan.planned_order)}
    assert sorted(plan.planned_order) == list(range(len(plan.network.operations)))
    for a, b in plan.network.edges:
        assert pos[a] < pos[b]
    assert simulate(plan.network, plan.planned_order) == []
    assert all(c.edge.before > c.edge.after for c in plan.changes)
    assert bool(plan.changes) == (not plan.unchanged)
    # The plan itself, taught again, is feasible and so comes back unchanged.
    again = replan(plan.commands, w.layout, model)
    assert again.unchanged


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 10_000),
    st.integers(1, 40),
    st.randoms(use_true_random=False),
    st.sampled_from(MODELS),
)
def test_any_feasible_operator_order_is_kept(
    seed: int, n: int, rnd: random.Random, model: str
) -> None:
    w = random_workload(seed, n, under=0.5)
    net = build_network(operations(w.commands), w.layout, model)
    # A random topological order of the network: a feasible order the operator might teach.
    succ = net.successors()
    indeg = [0] * len(net.operations)
    for _, b in net.edges:
        indeg[b] += 1
    ready = [(rnd.random(), i) for i, d in enumerate(indeg) if d == 0]
    heapq.heapify(ready)
    order: list[int] = []
    while ready:
        _, i = heapq.heappop(ready)
        order.append(i)
        for j in succ[i]:
            indeg[j] -= 1
            if indeg[j] == 0:
                heapq.heappush(ready, (rnd.random(), j))
    assert simulate(net, order) == []
    pairs = [(net.operations[i].pick, net.operations[i].put) for i in order]
    commands: list[Form] = [f for p in pairs for f in p if f is not None]
    plan = replan(commands, w.layout, model)
    assert plan.unchanged
    assert [to_text(c) for c in plan.commands] == [to_text(c) for c in commands]


def test_an_infeasible_order_fails_the_simulation() -> None:
    net = build_network(operations(BRIDGE_COMMANDS), BRIDGE)
    problems = simulate(net, [0, 1, 2, 3])
    assert [(v.step, v.kind, v.message) for v in problems] == [
        (
            3,
            "access",
            "op4: BLOCK GREEN blocks the rv-m1 approach for the placement of BLOCK YELLOW",
        )
    ]
    assert simulate(net, [0, 1, 3, 2]) == []


def test_a_part_moved_twice_keeps_its_sequence() -> None:
    lay = read_layouts(
        """(deflayout twice
  (part block red (position -150 250 0) (size 40 40 40))
  (part block green (position 150 250 0) (size 40 40 40)))"""
    )[0]
    cmds = read(
        "(pick_up BLOCK RED) (put BLOCK RED on TABLE at 0 300)\n"
        "(pick_up BLOCK GREEN) (put BLOCK GREEN on BLOCK RED)\n"
        "(pick_up BLOCK GREEN) (put BLOCK GREEN on TABLE at 100 350)\n"
        "(pick_up BLOCK RED) (put BLOCK RED on TABLE at -100 350)"
    )
    plan = replan(cmds, lay)
    assert plan.unchanged
    kinds = {k: e.kind for k, e in plan.network.edges.items()}
    assert kinds[(0, 3)] == "sequence"  # both move BLOCK RED
    assert kinds[(0, 1)] == "support"
    assert kinds[(2, 3)] in ("support", "access")  # green must leave red before red moves
    assert simulate(plan.network, [0, 1, 3, 2]) != []
