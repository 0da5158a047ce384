"""Storyboards: one key frame per recognised command, top and side views, as a PNG.

Like the paper's Figure 4: each frame shows the scene at the moment the
command was recognised (before the automaton acts), seen from above (x to the
right, y away from the robot up the page) and from the front (x to the right,
z up), with the command written under it. Parts are drawn in their colours,
the gripper's fingers and palm in orange; in a collision the gripper or the
grasped part is drawn pure white (255, 255, 255) and the part it collides
with mid grey (128, 128, 128), the paper's visual feedback. Nothing else is
drawn in those two colours, so a test can find them; a legend under the frames
says what they mean.

Drawing uses OpenCV (no anti-aliasing on filled shapes, so colours are exact).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np
from numpy.typing import NDArray

from vrteach.lang.printer import to_text
from vrteach.teach.errors import TeachError
from vrteach.world.geometry import Box
from vrteach.world.scene import GREY, GRIPPER, WHITE, Scene

if TYPE_CHECKING:
    from vrteach.teach.session import Recognition

Image = NDArray[np.uint8]
BGR = tuple[int, int, int]

COLOURS: dict[str, BGR] = {
    "red": (40, 40, 210),
    "green": (60, 170, 60),
    "blue": (200, 110, 30),
    "yellow": (40, 210, 230),
    "orange": (20, 120, 240),
    "purple": (150, 50, 140),
    "black": (30, 30, 30),
    "brown": (40, 80, 130),
    "cyan": (200, 200, 40),
    "magenta": (200, 60, 200),
    "pink": (170, 140, 240),
}
"""Part colours by name (BGR); unknown colours are drawn in :data:`OTHER`."""

OTHER: BGR = (90, 140, 170)
FEEDBACK: dict[str, BGR] = {WHITE: (255, 255, 255), GREY: (128, 128, 128)}
BACKGROUND: BGR = (48, 36, 28)
TABLE_TOP: BGR = (78, 64, 52)
GRIPPER_COLOUR: BGR = (0, 150, 255)
BORE: BGR = (20, 20, 20)
TEXT: BGR = (200, 235, 250)
FAINT: BGR = (150, 170, 180)


@dataclass(frozen=True, slots=True)
class FrameGeometry:
    """Pixel geometry of one frame (all frames of a storyboard share it)."""

    width: int = 360
    scale: float = 0.55
    """Pixels per mm."""
    margin: int = 10
    side_height_mm: float = 200.0
    text_height: int = 58


@dataclass(frozen=True, slots=True)
class Frame:
    """What one frame shows: the scene, the caption lines."""

    scene: Scene
    title: str
    caption: str


def _colour(scene: Scene, name: str, color: str, feedback: dict[str, str]) -> BGR:
    mark = feedback.get(name)
    if mark is not None:
        return FEEDBACK[mark]
    return COLOURS.get(color, OTHER)


def _wrap(text: str, limit: int) -> list[str]:
    words, lines, line = text.split(), [], ""
    for w in words:
        if line and len(line) + 1 + len(w) > limit:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}" if line else w
    if line:
        lines.append(line)
    return lines


class FramePainter:
    """Draws frames of one layout; maps table-frame mm to a frame's pixels."""

    def __init__(self, scene: Scene, geo: FrameGeometry) -> None:
        self.scene = scene
        self.geo = geo
        tw, td = scene.layout.table_size
        self.table_w, self.table_d = tw, td
        self.s = min(geo.scale, (geo.width - 2 * geo.margin) / tw)
        self.top_h = round(td * self.s) + 2 * geo.margin
        self.side_h = round(geo.side_height_mm * self.s) + 2 * geo.margin
        self.height = self.top_h + self.side_h + geo.text_height

    def top_px(self, x: float, y: float) -> tuple[int, int]:
        """The top view's pixel ``(column, row)`` of table point ``(x, y)``."""
        g = self.geo
        return (
            round(g.margin + (x + self.table_w / 2) * self.s),
            round(g.margin + (self.table_d - y) * self.s),
        )

    def side_px(self, x: float, z: float) -> tuple[int, int]:
        """The side view's pixel ``(column, row)`` of ``(x, z)``."""
        g = self.geo
        return (
            round(g.margin + (x + self.table_w / 2) * self.s),
            round(self.top_h + g.margin + (g.side_height_mm - z) * self.s),
        )

    def paint(self, frame: Frame) -> Image:
        """One frame as a BGR image."""
        g = self.geo
        img = np.empty((self.height, g.width, 3), dtype=np.uint8)
        img[:] = BACKGROUND
        scene = frame.scene
        feedback = scene.feedback()
        # Top view: the table, then parts from the lowest up, then the gripper.
        x0, y0 = self.top_px(-self.table_w / 2, self.table_d)
        x1, y1 = self.top_px(self.table_w / 2, 0.0)
        cv2.rectangle(img, (x0, y0), (x1, y1), TABLE_TOP, thickness=-1)
        parts = sorted(scene, key=lambda st: (st.top, st.position[2]))
        for st in parts:
            colour = _colour(scene, st.name, st.spec.color, feedback)
            box = st.box()
            self._top_box(img, box, colour)
            hole = st.spec.attr("bore") or st.spec.attr("inner")
            if hole and st.name not in feedback:
                cx, cy = self.top_px(box.x, box.y)
                cv2.circle(img, (cx, cy), max(1, int(hole[0] / 2 * self.s)), BORE, -1)
        grip = FEEDBACK[WHITE] if GRIPPER in feedback else GRIPPER_COLOUR
        fingers = scene.gripper.boxes()
        for b in fingers[:2]:
            self._top_box(img, b, grip)
        palm = fingers[2]
        pts = np.array([self.top_px(float(x), float(y)) for x, y in palm.corners()], np.int32)
        cv2.polylines(img, [pts], True, grip, 1, cv2.LINE_8)
        # Side view, from the front: the far parts first.
        zx0, zy0 = self.side_px(-self.table_w / 2, 0.0)
        zx1, _ = self.side_px(self.table_w / 2, 0.0)
        cv2.line(img, (zx0, zy0), (zx1, zy0), TABLE_TOP, 3)
        for st in sorted(scene, key=lambda st: -st.position[1]):
            self._side_box(img, st.box(), _colour(scene, st.name, st.spec.color, feedback))
        for b in fingers:
            self._side_box(img, b, grip)
        # Captions.
        ty = self.top_h + self.side_h
        cv2.putText(img, frame.title, (g.margin, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.4, FAINT, 1)
        lines = _wrap(frame.caption, int((g.width - 2 * g.margin) / 7.2))
        for i, line in enumerate(lines[:3]):
            cv2.putText(
                img,
                line,
                (g.margin, ty + 18 + 17 * i),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.42,
                TEXT,
                1,
                cv2.LINE_AA,
            )
        return img

    def _top_box(self, img: Image, box: Box, colour: BGR) -> None:
        pts = np.array([self.top_px(float(x), float(y)) for x, y in box.corners()], np.int32)
        cv2.fillPoly(img, [pts], colour, cv2.LINE_8)

    def _side_box(self, img: Image, box: Box, colour: BGR) -> None:
        xs = box.corners()[:, 0]
        p0 = self.side_px(float(xs.min()), box.z1)
        p1 = self.side_px(float(xs.max()), max(box.z0, -5.0))
        cv2.rectangle(img, p0, p1, colour, thickness=-1)


def frames(result: Recognition) -> list[Frame]:
    """The key frames of a recognition: one per command (the initial scene when none)."""
    out = []
    for i, em in enumerate(result.emissions, start=1):
        step = result.steps[em.step]
        title = f"{i}  t={em.event.t:.2f}s  {step.source}->{step.target}  {em.event.symbol}"
        out.append(Frame(em.before, title, to_text(em.command)))
    if not out:
        out.append(Frame(Scene.from_layout(result.layout), "0", "(no command recognised)"))
    return out


def render(
    shown: Sequence[Frame], geometry: FrameGeometry | None = None, per_row: int = 4
) -> Image:
    """The storyboard image (BGR) of ``shown`` frames, ``per_row`` to a row."""
    geo = geometry or FrameGeometry()
    if not shown:
        raise TeachError("a storyboard needs at least one frame", code="teach/storyboard")
    painter = FramePainter(shown[0].scene, geo)
    tiles = [painter.paint(f) for f in shown]
    cols = min(per_row, len(tiles))
    rows = math.ceil(len(tiles) / cols)
    gap = 4
    h, w = tiles[0].shape[:2]
    body = rows * h + (rows - 1) * gap
    sheet = np.zeros((body + LEGEND_HEIGHT, cols * w + (cols - 1) * gap, 3), np.uint8)
    sheet[:] = (20, 16, 12)
    for i, tile in enumerate(tiles):
        r, c = divmod(i, cols)
        sheet[r * (h + gap) : r * (h + gap) + h, c * (w + gap) : c * (w + gap) + w] = tile
    _legend(sheet, body)
    return sheet


LEGEND_HEIGHT = 22
"""Pixels below the frames for the legend of the collision colours."""

# The swatches are a shade off white and grey: the exact colours stay the collisions' own.
_LEGEND = (
    ((250, 250, 250), "collision: the gripper or the held part"),
    ((136, 136, 136), "the part it collides with"),
)


def _legend(sheet: Image, top: int) -> None:
    x, y = 8, top + 6
    for colour, label in _LEGEND:
        cv2.rectangle(sheet, (x, y), (x + 12, y + 12), colour, thickness=-1)
        cv2.putText(
            sheet, label, (x + 18, y + 11), cv2.FONT_HERSHEY_SIMPLEX, 0.4, TEXT, 1, cv2.LINE_AA
        )
        x += 18 + cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.4, 1)[0][0] + 16


def frame_size(result: Recognition, geometry: FrameGeometry | None = None) -> tuple[int, int]:
    """``(width, height)`` in pixels of one frame of this recognition's storyboard."""
    painter = FramePainter(Scene.from_layout(result.layout), geometry or FrameGeometry())
    return painter.geo.width, painter.height


def write_storyboard(
    result: Recognition,
    path: str | Path,
    *,
    geometry: FrameGeometry | None = None,
    per_row: int = 4,
) -> Path:
    """Write the storyboard of ``result`` as a PNG at ``path``; return the path."""
    image = render(frames(result), geometry, per_row)
    ok, data = cv2.imencode(".png", image)
    if not ok:
        raise TeachError("could not encode the storyboard as PNG", code="teach/storyboard")
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    try:
        tmp.write_bytes(data.tobytes())
        tmp.replace(p)
    except OSError as exc:
        raise TeachError(f"{p}: cannot write: {exc.strerror}", code="teach/storyboard") from None
    return p
