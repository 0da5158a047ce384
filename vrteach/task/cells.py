"""Hostile synthetic cells for tests and benchmarks: what real cells do to a locator.

:func:`hostile_cell` draws one cell from a seed under a named *condition*
(:data:`CONDITIONS`), every parameter randomised per seed:

* ``ordinary`` — the old, friendly cell: camera 20–40° off vertical, parts
  apart in the image, mild light;
* ``lighting`` — red/blue casts of ±20 %, gain 0.8–1.2, vignetting up to
  35 %, soft shadows from a lamp at any azimuth, blur, noise, JPEG 70–95, a
  tinted wood-grained table (:meth:`~vrteach.task.camera.Lighting.hostile`);
* ``oblique`` — the camera 45–70° below the horizontal from any side of the
  table, with Brown–Conrady lens distortion (k1 −0.3…0.1);
* ``touching`` — pairs of parts standing in contact;
* ``occluded`` — a tall part in front of a lower one, hiding 10–40 % of it;
* ``distractors`` — boxes of look-alike materials (cardboard beside the
  orange part, olive beside yellow, pink beside red) and of colours no part
  has;
* ``hostile`` — all of the above at once.

Every cell has eight parts, one of each of red, orange, yellow, green, blue,
purple, white and black, and four ArUco fiducials on the table (declared in
the cell's calibration) except ``ordinary``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vrteach.task.calibration import Calibration, Fiducial
from vrteach.task.camera import (
    KINDS,
    CameraSpec,
    Lighting,
    Rendered,
    box_corners,
    random_camera,
    random_layout,
    render_cell,
)
from vrteach.world.layout import Layout, PartSpec

CONDITIONS = ("ordinary", "lighting", "oblique", "touching", "occluded", "distractors", "hostile")
"""The named conditions of :func:`hostile_cell`, friendliest first."""

EIGHT = ("red", "orange", "yellow", "green", "blue", "purple", "white", "black")
"""The part colours of a hostile cell."""

LOOK_ALIKES = {"orange": "cardboard", "yellow": "olive", "red": "pink"}
"""The distractor material placed beside a part of each colour."""

OTHER_MATERIALS = ("grey-plastic", "teal", "magenta-foam", "dark-cardboard", "pale-wood")


@dataclass(frozen=True)
class Cell:
    """One generated cell: the rendering (truth, visibility, calibration) and its condition."""

    condition: str
    seed: int
    rendered: Rendered

    @property
    def expected(self) -> Layout:
        """The parts a locator is asked for (the truth's kinds, colours and sizes)."""
        return self.rendered.truth


def oblique_camera(rng: np.random.Generator, lens: bool = True) -> CameraSpec:
    """A camera 45–70° below the horizontal, from any azimuth, seeing the whole table."""
    elevation = math.radians(rng.uniform(45.0, 70.0))
    azimuth = rng.uniform(0.0, 2.0 * math.pi)
    dist = float(rng.uniform(950.0, 1200.0))
    target = (float(rng.uniform(-40, 40)), float(rng.uniform(170, 230)), 0.0)
    pos = (
        target[0] + dist * math.cos(elevation) * math.cos(azimuth),
        target[1] + dist * math.cos(elevation) * math.sin(azimuth),
        dist * math.sin(elevation),
    )
    distortion: tuple[float, ...] = ()
    if lens:
        distortion = (
            float(rng.uniform(-0.3, 0.1)),
            float(rng.uniform(-0.05, 0.1)),
            float(rng.uniform(-0.002, 0.002)),
            float(rng.uniform(-0.002, 0.002)),
            0.0,
        )
    focal = dist * 0.85
    table = [(x, y, 0.0) for x in (-300.0, 300.0) for y in (0.0, 400.0)]
    for _ in range(40):
        cam = CameraSpec(focal=focal, position=pos, target=target, distortion=distortion)
        uv = cam.calibration().project(table)
        inside = uv[:, 0].min() > 8 and uv[:, 1].min() > 8
        if inside and uv[:, 0].max() < 632 and uv[:, 1].max() < 472:
            return cam
        focal *= 0.95
    return cam


def _fiducials(rng: np.random.Generator) -> tuple[Fiducial, ...]:
    size = float(rng.uniform(28.0, 36.0))
    at = ((-255.0, 30.0), (255.0, 30.0), (255.0, 370.0), (-255.0, 370.0))
    return tuple(
        Fiducial(i, (x + float(rng.uniform(-5, 5)), y + float(rng.uniform(-5, 5))), size)
        for i, (x, y) in enumerate(at)
    )


def _footprint(p: PartSpec, grow: float = 0.0) -> np.ndarray:
    return box_corners(
        PartSpec(
            p.kind, p.color, p.position, (p.size[0] + grow, p.size[1] + grow, p.size[2]), p.yaw
        )
    )[:4, :2]


def _apart(a: PartSpec, b: PartSpec, gap: float) -> bool:
    # Separating axis test on the two (grown) footprints.
    pa, pb = _footprint(a, gap), _footprint(b, 0.0)
    for poly in (pa, pb):
        for i in range(4):
            e = poly[(i + 1) % 4] - poly[i]
            n = np.array([-e[1], e[0]])
            if (pa @ n).max() < (pb @ n).min() or (pb @ n).max() < (pa @ n).min():
                return True
    return False


def _random_part(rng: np.random.Generator, color: str, kind: str | None = None) -> PartSpec:
    kind = kind or str(rng.choice(list(KINDS)))
    (lo, hi), (hlo, hhi) = KINDS[kind]
    w = float(rng.uniform(lo, hi))
    d = w if kind in ("peg", "pole", "ring") else float(rng.uniform(lo, hi))
    attrs: tuple[tuple[str, tuple[float, ...]], ...] = ()
    if kind == "hole":
        attrs = (("bore", (round(0.4 * min(w, d), 1),)),)
    return PartSpec(
        kind,
        color,
        (0.0, 0.0, 0.0),
        (round(w, 1), round(d, 1), round(float(rng.uniform(hlo, hhi)), 1)),
        round(float(rng.uniform(-40.0, 40.0)), 1),
        attrs,
    )


def _place(
    rng: np.random.Generator, p: PartSpec, placed: list[PartSpec], gap: float, tries: int = 300
) -> PartSpec | None:
    for _ in range(tries):
        q = p.moved(
            (round(float(rng.uniform(-230, 230)), 1), round(float(rng.uniform(70, 330)), 1), 0.0)
        )
        if all(_apart(q, o, gap) for o in placed):
            return q
    return None


def _beside(
    rng: np.random.Generator, anchor: PartSpec, p: PartSpec, gap: float, placed: list[PartSpec]
) -> PartSpec | None:
    """``p`` placed ``gap`` mm beside ``anchor``'s footprint, on a random side."""
    for _ in range(60):
        ang = float(rng.uniform(0, 2 * math.pi))
        ux, uy = math.cos(ang), math.sin(ang)
        # Walk out from the anchor until the footprints no longer overlap, then stop.
        for r in np.arange(5.0, 200.0, 0.5):
            q = p.moved((anchor.position[0] + ux * r, anchor.position[1] + uy * r, 0.0))
            if _apart(q, anchor, gap):
                break
        x, y = q.position[:2]
        if abs(x) > 270 or not (40 <= y <= 360):
            continue
        if all(_apart(q, o, gap) for o in placed if o is not anchor):
            return q.moved((round(x, 2), round(y, 2), 0.0))
    return None


def _in_front(
    rng: np.random.Generator,
    target: PartSpec,
    color: str,
    calib: Calibration,
    placed: list[PartSpec],
) -> PartSpec | None:
    """A tall pole between ``target`` and the camera, hiding part of it."""
    foot = calib.centre[:2]
    tx, ty = target.position[:2]
    v = np.array([foot[0] - tx, foot[1] - ty])
    v /= np.linalg.norm(v)
    side = np.array([-v[1], v[0]])
    pole = _random_part(rng, color, "pole")
    pole = PartSpec(pole.kind, color, pole.position, (pole.size[0], pole.size[1], 120.0), 0.0)
    for _ in range(40):
        dist = max(target.size[:2]) / 2 + pole.size[0] / 2 + float(rng.uniform(4, 25))
        off = float(rng.uniform(-0.5, 0.5)) * max(target.size[:2])
        x, y = np.array([tx, ty]) + v * dist + side * off
        q = pole.moved((round(float(x), 1), round(float(y), 1), 0.0))
        if abs(x) < 270 and 30 < y < 370 and all(_apart(q, o, 3.0) for o in placed):
            return q
    return None


def hostile_cell(seed: int, condition: str = "hostile", *, depth: bool = True) -> Cell:
    """One seeded cell under ``condition`` (see :data:`CONDITIONS`)."""
    if condition not in CONDITIONS:
        raise ValueError(f"unknown condition {condition!r} (known: {', '.join(CONDITIONS)})")
    rng = np.random.default_rng([seed, CONDITIONS.index(condition)])
    if condition == "ordinary":
        cam = random_camera(rng)
        lay = random_layout(rng, 8, cam, colors=EIGHT, name=f"ordinary-{seed}", per_color=1)
        return Cell(condition, seed, render_cell(lay, cam, seed=seed, depth=depth))
    every = condition == "hostile"
    lens = every or condition == "oblique"
    cam = oblique_camera(rng, lens) if (lens or every) else random_camera(rng)
    light = Lighting.hostile(rng) if (every or condition == "lighting") else Lighting.random(rng)
    calib = cam.calibration()
    fiducials = _fiducials(rng)
    for _attempt in range(30):
        colors = list(EIGHT)
        rng.shuffle(colors)
        placed: list[PartSpec] = []
        distractors: list[PartSpec] = []
        intended: set[str] = set()
        if every or condition == "occluded":
            # One or two low parts, each behind a tall pole of another colour.
            for _ in range(2 if every else int(rng.integers(1, 3))):
                low = _random_part(rng, colors.pop(), str(rng.choice(["block", "hole", "ring"])))
                low_p = _place(rng, low, placed, 30.0)
                if low_p is None or not colors:
                    break
                pole = _in_front(rng, low_p, colors.pop(), calib, [*placed, low_p])
                if pole is None:
                    colors.append(low.color)
                    continue
                placed += [low_p, pole]
                intended.add(low_p.name)
        if every or condition == "touching":
            for _ in range(2):
                if len(colors) < 2:
                    break
                a = _place(rng, _random_part(rng, colors.pop()), placed, 25.0)
                if a is None:
                    continue
                b = _beside(rng, a, _random_part(rng, colors.pop()), 0.0, [*placed, a])
                if b is None:
                    continue
                placed += [a, b]
        while colors:
            q = _place(rng, _random_part(rng, colors.pop()), placed, 25.0)
            if q is not None:
                placed.append(q)
        if len(placed) < len(EIGHT):
            continue
        if every or condition == "distractors":
            for p in placed:
                material = LOOK_ALIKES.get(p.color)
                if material is None:
                    continue
                box = PartSpec("box", material, (0, 0, 0), _box_size(rng), 0.0)
                q = _beside(rng, p, box, float(rng.uniform(12, 30)), placed + distractors)
                if q is not None:
                    distractors.append(q)
            for material in rng.choice(OTHER_MATERIALS, 2, replace=False):
                box = PartSpec("box", str(material), (0, 0, 0), _box_size(rng), 0.0)
                q = _place(rng, box, placed + distractors, 20.0)
                if q is not None:
                    distractors.append(q)
        lay = Layout(f"{condition}-{seed}", tuple(placed))
        probe = render_cell(
            lay,
            cam,
            seed=seed,
            lighting=light,
            depth=False,
            supersample=1,
            distractors=distractors,
        )
        # Every part at least 60 % visible; the ones put behind a pole hidden by 5-45 %.
        if all(
            v >= (0.55 if name in intended else 0.6) and (name not in intended or v <= 0.95)
            for name, v in probe.visible.items()
        ):
            break
    rendered = render_cell(
        lay,
        cam,
        seed=seed,
        lighting=light,
        depth=depth,
        fiducials=fiducials,
        distractors=distractors,
    )
    return Cell(condition, seed, rendered)


def hostile_render(layout: Layout, seed: int, *, depth: bool = True) -> Rendered:
    """``layout`` rendered the hostile way: an oblique camera with a lens, hostile light,
    fiducials and a look-alike beside each part that has one (all from ``seed``)."""
    rng = np.random.default_rng([seed, 99])
    cam = oblique_camera(rng, True)
    light = Lighting.hostile(rng)
    placed = list(layout.parts)
    distractors: list[PartSpec] = []
    for p in layout.parts:
        material = LOOK_ALIKES.get(p.color)
        if material is not None:
            box = PartSpec("box", material, (0, 0, 0), _box_size(rng), 0.0)
            q = _beside(rng, p, box, float(rng.uniform(12, 30)), placed + distractors)
            if q is not None:
                distractors.append(q)
    return render_cell(
        layout,
        cam,
        seed=seed,
        lighting=light,
        depth=depth,
        fiducials=_fiducials(rng),
        distractors=distractors,
    )


def _box_size(rng: np.random.Generator) -> tuple[float, float, float]:
    return (
        round(float(rng.uniform(40, 90)), 1),
        round(float(rng.uniform(40, 90)), 1),
        round(float(rng.uniform(25, 70)), 1),
    )
