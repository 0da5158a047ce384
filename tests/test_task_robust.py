"""The locator on what real cells do: white and black parts, casts, look-alikes, occlusion,
lens distortion, fiducials, bores, depth that disagrees, and binding a partial result."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pytest

from vrteach.lang.reader import read
from vrteach.task import (
    BindError,
    Calibration,
    CalibrationError,
    CameraSpec,
    HsvLocator,
    Lighting,
    Palette,
    TaskError,
    bind,
    default_palette,
    locate,
    render_cell,
)
from vrteach.task.balance import balance
from vrteach.task.calibration import Fiducial
from vrteach.task.cells import CONDITIONS, hostile_cell
from vrteach.task.palette import ColorRange, white
from vrteach.world.layout import Layout, PartSpec, read_layouts

TINTED = (118.0, 150.0, 176.0)  # a beige table, BGR

EIGHT = read_layouts(
    """(deflayout eight
 (part block red (position -200 120 0) (size 40 40 30))
 (part block orange (position -80 120 0) (size 44 36 28) (yaw 20))
 (part peg yellow (position 40 120 0) (size 20 20 50))
 (part hole green (position 170 130 0) (size 60 60 30) (bore 22))
 (part block blue (position -190 270 0) (size 38 46 40) (yaw -15))
 (part ring purple (position -60 280 0) (size 50 50 12))
 (part block white (position 60 280 0) (size 44 44 36) (yaw 10))
 (part pole black (position 190 290 0) (size 20 20 110)))"""
)[0]

FIDUCIALS = (
    Fiducial(0, (-260.0, 30.0), 30.0),
    Fiducial(1, (260.0, 30.0), 30.0),
    Fiducial(2, (260.0, 370.0), 30.0),
    Fiducial(3, (-260.0, 370.0), 30.0),
)


def _light(**changes: object) -> Lighting:
    base = Lighting(direction=(0.35, -0.3, 0.89), ambient=0.42, noise=2.5, shadow=0.45)
    fields = {name: getattr(base, name) for name in base.__dataclass_fields__}
    fields.update(changes)
    return Lighting(**fields)  # type: ignore[arg-type]


def _errors(found: Layout, truth: Layout) -> dict[str, float]:
    out = {}
    for p in truth.parts:
        got = found.part(p.kind, p.color)
        out[p.name] = float(
            np.hypot(got.position[0] - p.position[0], got.position[1] - p.position[1])
        )
    return out


@pytest.mark.parametrize("table", [(150.0, 155.0, 160.0), TINTED])
def test_all_eight_colours_including_white_and_black(table: tuple[float, float, float]) -> None:
    r = render_cell(EIGHT, seed=3, lighting=_light(table=table), fiducials=FIDUCIALS)
    loc = locate(r.image, r.calibration, EIGHT)
    assert loc.complete, [p.message for p in loc.problems]
    err = _errors(loc.layout, EIGHT)
    assert max(err.values()) <= 2.0, err
    # Shadows, the green hole's bore, the ring's hole and the fiducials' black checkers
    # are not black parts; nothing is left over.
    assert loc.unexpected == []
    assert all(r.warning is None for r in loc.reports)


@pytest.mark.parametrize(
    "changes",
    [
        {"tint": (1.2, 1.0, 0.8), "gain": 0.8},  # cold cast, under-exposed
        {"tint": (0.8, 1.0, 1.2), "gain": 1.05},  # warm cast (more would clip orange's red)
        {"tint": (0.85, 1.0, 1.15), "vignetting": 0.35, "jpeg": 75, "blur": 0.6},
    ],
)
def test_casts_gain_vignetting_and_jpeg_are_balanced_away(changes: dict[str, object]) -> None:
    light = _light(table=TINTED, penumbra=2.5, grain=0.05, **changes)
    r = render_cell(EIGHT, seed=5, lighting=light, fiducials=FIDUCIALS)
    loc = locate(r.image, r.calibration, EIGHT)
    assert loc.complete, [p.message for p in loc.problems]
    assert max(_errors(loc.layout, EIGHT).values()) <= 2.0
    assert loc.balance is not None
    want = np.asarray(TINTED) / np.asarray(changes["tint"]) / float(changes.get("gain", 1.0))
    assert loc.balance.gains == pytest.approx(tuple(want / TINTED * TINTED / want), abs=1.0)


def test_without_balance_a_warm_cast_breaks_the_colours() -> None:
    light = _light(table=TINTED, tint=(0.8, 1.0, 1.2), gain=1.0)
    r = render_cell(EIGHT, seed=5, lighting=light)
    raw = HsvLocator(balance=False).locate(r.image, r.calibration, EIGHT)
    assert not raw.complete
    assert HsvLocator().locate(r.image, r.calibration, EIGHT).complete


def test_balance_restores_the_table_colour() -> None:
    rng = np.random.default_rng(0)
    table = np.clip(rng.normal(0, 3, (240, 320, 3)) + TINTED, 0, 255)
    v, u = np.mgrid[0:240, 0:320]
    field = 1.0 - 0.3 * (((u - 160) / 160) ** 2 + ((v - 120) / 120) ** 2) / 2
    cast = np.array([1.2, 1.0, 0.85]) * 0.9
    img = np.clip(table * field[..., None] * cast, 0, 255).astype(np.uint8)
    img[100:140, 100:160] = (20, 40, 200)  # a red part in the middle
    mask = np.full((240, 320), 255, np.uint8)
    out, b, flat = balance(img, mask, TINTED)
    assert flat is not None
    fixed = out.astype(np.float64) * flat[..., None]
    corner = fixed[5:30, 5:30].reshape(-1, 3).mean(axis=0)
    centre = fixed[60:90, 200:240].reshape(-1, 3).mean(axis=0)
    assert corner == pytest.approx(TINTED, abs=4.0)
    assert centre == pytest.approx(TINTED, abs=4.0)
    assert b.vignetting == pytest.approx(0.7, abs=0.05)


def test_a_look_alike_next_to_its_colour_is_reported_never_bound() -> None:
    parts = EIGHT.with_parts([EIGHT.part("block", "orange"), EIGHT.part("block", "blue")])
    boxes = [
        PartSpec("box", "cardboard", (-20.0, 120.0, 0.0), (60.0, 50.0, 40.0)),
        PartSpec("box", "teal", (120.0, 250.0, 0.0), (50.0, 50.0, 30.0)),
    ]
    r = render_cell(parts, seed=2, lighting=_light(table=TINTED), distractors=boxes)
    loc = locate(r.image, r.calibration, parts)
    assert loc.complete
    assert max(_errors(loc.layout, parts).values()) <= 2.0
    why = sorted((b.color, b.why) for b in loc.unexpected)
    assert why == [
        ("cyan", "no expected part has this colour"),
        ("orange", "orange hue but not saturated like a orange part: another material"),
    ]


def test_a_part_hidden_behind_a_pole_is_placed_and_flagged() -> None:
    lay = read_layouts(
        """(deflayout behind
 (part block red (position 0 260 0) (size 50 50 25))
 (part pole yellow (position 23 215 0) (size 22 22 120)))"""
    )[0]
    r = render_cell(lay, seed=1, lighting=_light())
    assert 0.6 <= r.visible["block red"] < 0.97
    loc = locate(r.image, r.calibration, lay)
    block = loc.reports[0]
    assert block.found and block.warning is not None
    assert "partly hidden" in block.warning
    assert _errors(loc.layout, lay)["block red"] <= 5.0


def test_lens_distortion_is_modelled_and_undone() -> None:
    cam = CameraSpec(distortion=(-0.28, 0.08, 0.001, -0.001, 0.0))
    calib = cam.calibration()
    pts = np.array([(-250.0, 20.0, 0.0), (250.0, 380.0, 0.0), (0.0, 200.0, 60.0)])
    uv = calib.project(pts)
    pinhole = CameraSpec().calibration().project(pts)
    assert np.abs(uv - pinhole).max() > 5.0  # a real lens, not a rounding error
    back = calib.to_plane(uv[:2], 0.0)
    assert back == pytest.approx(pts[:2, :2], abs=1e-3)
    r = render_cell(EIGHT, cam, seed=4, lighting=_light(table=TINTED))
    loc = locate(r.image, r.calibration, EIGHT)
    assert loc.complete
    assert max(_errors(loc.layout, EIGHT).values()) <= 2.0
    naive = Calibration.from_camera(
        calib.camera_matrix, calib.rotation, calib.translation, calib.image_size
    ).with_extras(table_color=TINTED)
    wrong = locate(r.image, naive, EIGHT)
    assert max(_errors(wrong.layout, EIGHT).values()) > 3.0  # outside the 2 mm target


def test_distortion_table_colour_and_fiducials_round_trip(tmp_path: Path) -> None:
    cam = CameraSpec(distortion=(-0.2, 0.05, 0.0, 0.0, 0.01))
    calib = cam.calibration().with_extras(table_color=TINTED, fiducials=FIDUCIALS)
    path = tmp_path / "cal.json"
    calib.save(path)
    again = Calibration.load(path)
    assert again.distortion == pytest.approx(calib.distortion)
    assert again.table_color == TINTED
    assert again.fiducials == FIDUCIALS
    data = json.loads(path.read_text())
    assert data["distortion"] == [-0.2, 0.05, 0.0, 0.0, 0.01]
    del data["distortion"], data["table_color"], data["fiducials"]
    path.write_text(json.dumps(data))
    assert not Calibration.load(path).distorted  # old files still read
    data["distortion"] = [0.1, 0.2, 0.3]
    path.write_text(json.dumps(data))
    with pytest.raises(CalibrationError) as err:
        Calibration.load(path)
    assert str(err.value) == (
        f"{path}: calibration: distortion is OpenCV's k1, k2, p1, p2[, k3[, k4, k5, k6]] "
        "(4, 5 or 8 numbers), got 3"
    )


def test_depth_that_disagrees_with_the_calibration_is_refused() -> None:
    lay = EIGHT.with_parts(EIGHT.parts[:4])
    r = render_cell(lay, seed=1, lighting=_light())
    assert r.depth is not None
    ok = locate(r.image, r.calibration, lay, depth=r.depth)
    assert ok.complete and {x.height_from for x in ok.reports} == {"depth"}
    shifted = np.where(r.depth > 0, r.depth + 40, 0).astype(np.uint16)
    loc = locate(r.image, r.calibration, lay, depth=shifted)
    assert [(p.part, p.code) for p in loc.problems] == [(None, "locate/depth-disagrees")]
    assert loc.problems[0].message.startswith("the depth image puts the table at z = -")
    assert {x.height_from for x in loc.reports} == {"description"}
    assert max(_errors(loc.layout, lay).values()) <= 2.0


def test_achromatic_palette_json_and_checks() -> None:
    pal = default_palette()
    again = Palette.from_json(pal.to_json())
    assert again.to_json() == pal.to_json()
    assert again.get("white").achromatic == "light"
    with pytest.raises(TaskError) as err:
        Palette([white("white"), white("chalk")])
    assert (
        str(err.value) == "palette: colours 'white' and 'chalk' are both light achromatic colours"
    )
    with pytest.raises(TaskError) as err:
        Palette([ColorRange("grey", (), achromatic="mid")])
    assert err.value.code == "palette/achromatic"


def test_binding_decides_whether_a_missing_part_matters() -> None:
    teach = EIGHT
    r = render_cell(EIGHT, seed=3, lighting=_light(table=TINTED))
    gone = EIGHT.with_parts([*EIGHT.parts, PartSpec("block", "magenta", (0, 0, 0), (30, 30, 30))])
    loc = locate(r.image, r.calibration, gone)
    assert not loc.complete
    cmds = read("(pick_up BLOCK RED) (put BLOCK RED on TABLE at 0 200)")
    binding = bind(cmds, teach, loc.layout, unlocated=loc.missing)
    assert ("block", "red") in binding.mapping
    need = read("(pick_up BLOCK MAGENTA) (put BLOCK MAGENTA on TABLE at 0 200)")
    with pytest.raises(BindError) as err:
        bind(need, gone, loc.layout, unlocated=loc.missing)
    assert str(err.value).endswith(
        "but the camera did not locate it in the task cell 'eight': "
        "part 'block magenta' not found: no magenta blob"
    )


@functools.cache
def _cell(condition: str) -> object:
    return hostile_cell(0, condition, depth=False)


@pytest.mark.parametrize("condition", CONDITIONS)
def test_hostile_cells_are_seeded_and_located(condition: str) -> None:
    cell = hostile_cell(0, condition, depth=False)
    again = hostile_cell(0, condition, depth=False)
    r = cell.rendered
    assert np.array_equal(r.image, again.rendered.image)
    assert sorted(p.color for p in cell.expected.parts) == sorted(
        ["red", "orange", "yellow", "green", "blue", "purple", "white", "black"]
    )
    loc = locate(r.image, r.calibration, cell.expected)
    for rep, truth in zip(loc.reports, cell.expected.parts, strict=True):
        assert rep.found, (condition, truth.name, [p.message for p in loc.problems])
        err = np.hypot(
            rep.part.position[0] - truth.position[0], rep.part.position[1] - truth.position[1]
        )
        # Never a silent error: a part off by more than 2 mm says it is uncertain.
        assert err <= 2.0 or rep.warning is not None, (condition, truth.name, err)
