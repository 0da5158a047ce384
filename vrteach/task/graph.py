"""Pictures of a plan's precedence network: Graphviz ``.dot`` text and a PNG drawn with OpenCV.

Both show every operation, every edge (support in blue, access in red,
sequence in grey, labelled with the constrained and constraining parts),
the operator's order and the planned order; operations the plan moved are
drawn with a thick orange border.
"""

from __future__ import annotations

import itertools

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.task.errors import PlanError
from vrteach.task.network import part_label
from vrteach.task.plan import Plan

EDGE_BGR = {"support": (200, 90, 20), "access": (40, 40, 220), "sequence": (130, 130, 130)}
EDGE_DOT = {"support": "blue", "access": "red", "sequence": "gray50"}
MAX_DRAWN = 120
"""The PNG is for small networks; larger ones are better read as ``.dot``."""


def _esc(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')


def to_dot(plan: Plan) -> str:
    """The network as Graphviz text (``dot -Tpng``), with both orders as dashed chains."""
    net = plan.network
    moved = {i for i, _, _ in plan.moved}
    lines = [
        "digraph precedence {",
        "  rankdir=LR;",
        '  node [shape=box, fontname="Helvetica", fontsize=10];',
        '  edge [fontname="Helvetica", fontsize=8];',
        f'  label="robot model {_esc(net.robot.name)}\\noperator order: '
        f'{plan.order_names(plan.operator_order)}\\nplanned order: {plan.order_names()}";',
    ]
    for op in net.operations:
        style = ', penwidth=3, color="orange"' if op.index in moved else ""
        lines.append(f'  {op.name} [label="{op.name}\\n{_esc(op.describe())}"{style}];')
    for key in sorted(net.edges):
        e = net.edges[key]
        a, b = net.operations[e.before].name, net.operations[e.after].name
        lines.append(
            f'  {a} -> {b} [color="{EDGE_DOT[e.kind]}", label="{e.kind}: '
            f'{_esc(part_label(e.parts[1]))}", tooltip="{_esc(e.reason)}"];'
        )
    chains: list[tuple[str, list[int], str]] = [
        ("operator", plan.operator_order, "gray70"),
        ("planned", plan.planned_order, "darkgreen"),
    ]
    for name, order, colour in chains:
        for i, j in itertools.pairwise(order):
            lines.append(
                f"  op{i + 1} -> op{j + 1} [style=dashed, color={colour}, constraint=false, "
                f'arrowhead=none, tooltip="{name} order"];'
            )
    lines.append("}")
    return "\n".join(lines) + "\n"


def draw(plan: Plan) -> npt.NDArray[np.uint8]:
    """The network as a BGR picture: operations in columns by depth, both orders below."""
    net = plan.network
    n = len(net.operations)
    if n > MAX_DRAWN:
        raise PlanError(
            f"{n} operations are too many to draw legibly (at most {MAX_DRAWN}); "
            "write the network as .dot instead",
            code="plan/graph-too-big",
        )
    depth = [0] * n
    succ = net.successors()
    for i in plan.planned_order:  # a topological order: predecessors come first
        for j in succ[i]:
            depth[j] = max(depth[j], depth[i] + 1)
    columns: dict[int, list[int]] = {}
    position = {op: k for k, op in enumerate(plan.planned_order)}
    for i in sorted(range(n), key=lambda k: position[k]):
        columns.setdefault(depth[i], []).append(i)
    # Boxes are sized to their text: the description wrapped to the box width, never cut.
    box_w, gap_x, gap_y, margin, line_h = 240, 80, 26, 30, 15
    wrapped = {i: _wrap(net.operations[i].describe(), box_w - 12, 0.38) for i in range(n)}
    box_h = 26 + line_h * max((len(w) for w in wrapped.values()), default=1)
    rows = max((len(c) for c in columns.values()), default=1)
    per_line = 12  # op names per line of the orders below
    order_lines = 1 + (n - 1) // per_line if n else 1
    footer = 40 + 2 * 24 * order_lines
    width = margin * 2 + len(columns) * box_w + max(len(columns) - 1, 0) * gap_x
    width = max(width, margin + 140 + 52 * min(n, per_line) + 200)
    height = margin * 2 + rows * box_h + (rows - 1) * gap_y + footer
    img = np.full((height, width, 3), 255, np.uint8)
    centre: dict[int, tuple[int, int]] = {}
    for col, ops in columns.items():
        for row, i in enumerate(ops):
            x = margin + col * (box_w + gap_x)
            y = margin + row * (box_h + gap_y)
            centre[i] = (x, y)
    moved = {i for i, _, _ in plan.moved}
    labels: list[tuple[str, tuple[int, int], tuple[int, int, int]]] = []
    for key in sorted(net.edges):
        e = net.edges[key]
        ax, ay = centre[e.before]
        bx, by = centre[e.after]
        p0 = (ax + box_w, ay + box_h // 2)
        p1 = (bx, by + box_h // 2)
        if bx <= ax:  # same column cannot happen for a DAG drawn by depth, but be safe
            p0, p1 = (ax + box_w // 2, ay + box_h), (bx + box_w // 2, by)
        cv2.arrowedLine(img, p0, p1, EDGE_BGR[e.kind], 2, cv2.LINE_AA, tipLength=0.04)
        mid = ((p0[0] + p1[0]) // 2, (p0[1] + p1[1]) // 2)
        labels.append((f"{e.kind}: {part_label(e.parts[1]).lower()}", mid, EDGE_BGR[e.kind]))
    boxes: list[tuple[int, int, int, int]] = []
    for i, (x, y) in centre.items():
        border = (0, 140, 255) if i in moved else (60, 60, 60)
        cv2.rectangle(img, (x, y), (x + box_w, y + box_h), (245, 245, 245), -1)
        cv2.rectangle(img, (x, y), (x + box_w, y + box_h), border, 3 if i in moved else 1)
        _text(img, net.operations[i].name, (x + 6, y + 17), (0, 0, 0), 0.5)
        for k, line in enumerate(wrapped[i]):
            _text(img, line, (x + 6, y + 20 + line_h * (k + 1)), (40, 40, 40), 0.38)
        boxes.append((x, y, x + box_w, y + box_h))
    placed: list[tuple[int, int, int, int]] = []
    for text, (mx, my), colour in labels:  # on a white ground, clear of boxes and each other
        (tw, th), _ = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.36, 1)
        rect = _free_spot(mx - tw // 2, my - th // 2, tw + 6, th + 6, boxes + placed, height)
        placed.append(rect)
        cv2.rectangle(img, rect[:2], rect[2:], (255, 255, 255), -1)
        cv2.rectangle(img, rect[:2], rect[2:], colour, 1)
        _text(img, text, (rect[0] + 3, rect[3] - 4), colour, 0.36)
    base = height - footer + 10
    _text(img, f"robot model: {net.robot.name}", (margin, base), (0, 0, 0), 0.45)
    y = base
    for k, (label, order) in enumerate(
        (("operator order:", plan.operator_order), ("planned order: ", plan.planned_order))
    ):
        for start in range(0, max(len(order), 1), per_line):
            y += 24
            if start == 0:
                _text(img, label, (margin, y), (0, 0, 0), 0.45)
            x = margin + 140
            for i in order[start : start + per_line]:
                colour = (0, 110, 230) if (k == 1 and i in moved) else (0, 0, 0)
                _text(img, f"op{i + 1}", (x, y), colour, 0.45)
                x += 52
    legend = [("support", "support"), ("access", "access"), ("sequence", "sequence")]
    lx = width - 150
    for k, (label, kind) in enumerate(legend):
        ly = base + 20 * k
        cv2.line(img, (lx, ly - 4), (lx + 30, ly - 4), EDGE_BGR[kind], 2, cv2.LINE_AA)
        _text(img, label, (lx + 38, ly), (0, 0, 0), 0.4)
    return img


def _wrap(text: str, width: int, scale: float) -> list[str]:
    """``text`` in lines no wider than ``width`` pixels (a word longer than that gets a line)."""
    lines: list[str] = []
    for word in text.split():
        trial = f"{lines[-1]} {word}" if lines else word
        fits = cv2.getTextSize(trial, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)[0][0] <= width
        if lines and fits:
            lines[-1] = trial
        else:
            lines.append(word)
    return lines or [""]


def _free_spot(
    x: int, y: int, w: int, h: int, taken: list[tuple[int, int, int, int]], limit: int
) -> tuple[int, int, int, int]:
    """The first rectangle w×h at (x, y), or stepped below or above it, that overlaps none taken."""
    for step in range(0, 40):
        dy = (step + 1) // 2 * (h + 2) * (1 if step % 2 else -1)
        rect = (x, max(0, y + dy), x + w, max(0, y + dy) + h)
        if rect[3] < limit and not any(_overlap(rect, t) for t in taken):
            return rect
    return (x, y, x + w, y + h)


def _overlap(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _text(
    img: npt.NDArray[np.uint8],
    text: str,
    org: tuple[int, int],
    colour: tuple[int, int, int],
    scale: float,
) -> None:
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)
