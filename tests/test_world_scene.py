"""The geometric scene: carrying, settling, nearness, collisions and feedback."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vrteach.world.geometry import (
    Box,
    box_distance,
    box_penetration,
    boxes_within,
    clip_convex,
    footprint_distance,
    footprint_penetration,
    overlap_area,
    polygon_area,
)
from vrteach.world.layout import read_layouts
from vrteach.world.scene import (
    TABLE,
    Scene,
    SceneConfig,
    SceneError,
    Support,
    SupportKind,
    equivalent_noise,
)

LAYOUTS = {
    lay.name: lay
    for lay in read_layouts(
        """
(deflayout peg (table (size 600 400)) (gripper (position 0 250 200) (opening 60))
  (part peg green (position -100 250 0) (size 20 20 60))
  (part hole red (position 100 250 0) (size 60 60 30) (bore 22)))
(deflayout rings (table (size 600 400))
  (part pole green (position 0 300 0) (size 20 20 120))
  (part ring blue (position -120 250 0) (size 50 50 10) (inner 24))
  (part ring red (position 120 250 0) (size 50 50 10) (inner 24)))
(deflayout blocks (table (size 600 400))
  (part block red (position -30 300 0) (size 40 40 40))
  (part block green (position 30 300 0) (size 40 40 40))
  (part block yellow (position 0 220 0) (size 100 40 30)))
"""
    )
}


def carry(scene: Scene, part: str, to: tuple[float, float, float]) -> None:
    st = scene.part(part)
    scene.move_gripper((st.position[0], st.position[1], st.top - 10.0))
    scene.grasp(part)
    scene.move_gripper(to)


def test_grasped_part_moves_and_turns_with_the_gripper() -> None:
    scene = Scene.from_layout(LAYOUTS["peg"])
    scene.move_gripper((-100.0, 250.0, 50.0))
    assert scene.graspable() == ("peg", "green")
    assert scene.grasp() == ("peg", "green")
    assert scene.part("peg green").held and scene.part("peg green").support == ()
    scene.move_gripper((0.0, 300.0, 150.0), yaw=90.0)
    st = scene.part("PEG Green")
    assert st.position == pytest.approx((0.0, 300.0, 100.0))
    assert st.yaw == pytest.approx(90.0)
    assert scene.gripper.opening == pytest.approx(20.0)


def test_peg_released_over_the_bore_goes_in() -> None:
    scene = Scene.from_layout(LAYOUTS["peg"])
    carry(scene, "peg green", (104.0, 247.0, 130.0))  # 5 mm off the bore axis
    s = scene.release()
    assert s.kind is SupportKind.INTO and s.targets == (("hole", "red"),)
    st = scene.part("peg green")
    assert st.position == pytest.approx((100.0, 250.0, 6.0))  # bore floor = 0.2 * 30
    assert st.inserted_in == ("hole", "red") and not st.held
    assert scene.collisions() == []  # a peg in its bore is no collision


def test_peg_released_beside_the_bore_lands_on_the_hole_block() -> None:
    scene = Scene.from_layout(LAYOUTS["peg"])
    carry(scene, "peg green", (120.0, 250.0, 100.0))
    s = scene.release()
    assert s.kind is SupportKind.PARTS and s.resting_on == (("hole", "red"),)
    assert scene.part("peg green").position[2] == pytest.approx(30.0)


def test_second_ring_lands_on_the_first_around_the_pole() -> None:
    scene = Scene.from_layout(LAYOUTS["rings"])
    carry(scene, "ring blue", (2.0, 301.0, 150.0))
    s1 = scene.release()
    assert s1.kind is SupportKind.AROUND and s1.targets == (("pole", "green"),)
    assert s1.resting_on == (TABLE,) and s1.position == pytest.approx((0.0, 300.0, 0.0))
    carry(scene, "ring red", (-3.0, 298.0, 150.0))
    s2 = scene.release()
    assert s2.kind is SupportKind.AROUND and s2.resting_on == (("ring", "blue"),)
    assert s2.position == pytest.approx((0.0, 300.0, 10.0))
    assert scene.collisions() == []


def test_block_across_two_blocks_rests_on_both() -> None:
    scene = Scene.from_layout(LAYOUTS["blocks"])
    carry(scene, "block yellow", (0.0, 300.0, 80.0))
    assert scene.below() == (("block", "red"), ("block", "green"))
    s = scene.release()
    assert s.kind is SupportKind.PARTS
    assert s.targets == (("block", "red"), ("block", "green"))
    assert scene.part("block yellow").position[2] == pytest.approx(40.0)
    assert scene.part("block yellow").support == (("block", "red"), ("block", "green"))


def test_release_in_open_space_settles_on_the_table() -> None:
    scene = Scene.from_layout(LAYOUTS["blocks"])
    carry(scene, "block red", (-200.0, 150.0, 90.0))
    s = scene.release()
    assert (s.kind, s.resting_on, s.position) == (
        SupportKind.TABLE,
        (TABLE,),
        pytest.approx((-200.0, 150.0, 0.0)),
    )
    assert s.to_json()["resting_on"] == ["table"]


def test_near_is_configurable_and_ordered() -> None:
    scene = Scene.from_layout(LAYOUTS["peg"])
    assert scene.near((-100.0, 250.0, 80.0)) == [("peg", "green")]  # 20 mm above its top
    assert scene.near((-100.0, 250.0, 80.0), distance=10.0) == []
    scene.config.near_distance = 300.0
    assert scene.near((0.0, 250.0, 0.0)) == [("hole", "red"), ("peg", "green")]


def test_collision_marks_gripper_or_held_part_white_and_the_other_grey() -> None:
    scene = Scene.from_layout(LAYOUTS["peg"])
    scene.move_gripper((90.0, 250.0, 20.0))  # the right finger inside the hole block
    assert [(c.a, c.b) for c in scene.collisions()] == [("gripper", "hole red")]
    assert scene.feedback() == {"gripper": "white", "hole red": "grey"}
    scene.move_gripper((-100.0, 250.0, 50.0))
    scene.grasp()
    scene.move_gripper((80.0, 250.0, 40.0))  # the peg ploughs into the hole block
    assert ("peg green", "hole red") in [(c.a, c.b) for c in scene.collisions()]
    assert scene.feedback()["peg green"] == "white"
    assert scene.feedback()["hole red"] == "grey"


def test_contacts_include_parts_on_parts() -> None:
    scene = Scene.from_layout(LAYOUTS["blocks"])
    carry(scene, "block yellow", (0.0, 300.0, 80.0))
    scene.release()
    scene.move_gripper((0.0, 100.0, 200.0))
    assert ("block red", "block yellow") in scene.contacts()
    assert ("block red", "table") in scene.contacts()
    assert scene.collisions() == []


def test_errors_name_the_problem() -> None:
    scene = Scene.from_layout(LAYOUTS["peg"])
    with pytest.raises(SceneError, match="holds nothing"):
        scene.release()
    with pytest.raises(SceneError, match=r"no part 'peg blue' \(it has: peg green, hole red\)"):
        scene.grasp("peg blue")
    with pytest.raises(SceneError, match="no part between the fingers"):
        scene.grasp()
    scene.grasp("peg green")
    with pytest.raises(SceneError, match="already holds 'peg green'"):
        scene.grasp("hole red")


def test_copy_is_independent_and_json_is_deterministic() -> None:
    scene = Scene.from_layout(LAYOUTS["peg"], SceneConfig(near_distance=12.0))
    twin = scene.copy()
    carry(scene, "peg green", (0.0, 200.0, 100.0))
    assert twin.part("peg green").position == (-100.0, 250.0, 0.0)
    assert twin.holding is None and twin.config.near_distance == 12.0
    data = scene.to_json()
    assert json.dumps(data) == json.dumps(scene.copy().to_json())
    assert data["gripper"]["holding"] == "peg green"
    assert data["parts"][0] == {
        "part": "peg green",
        "position": [0.0, 200.0, 50.0],
        "yaw": 0.0,
        "size": [20.0, 20.0, 60.0],
        "held": True,
        "support": [],
        "inserted_in": None,
        "around": None,
    }


def test_geometry_of_turned_boxes() -> None:
    a = Box(0.0, 0.0, 0.0, 10.0, 20.0, 20.0)
    b = Box(20.0, 0.0, 0.0, 10.0, 20.0, 20.0, yaw=45.0)
    assert overlap_area(a, a) == pytest.approx(400.0)
    # The diamond's left corner reaches x = 20 - 14.14: a triangle of the square overlaps.
    assert overlap_area(a, b) == pytest.approx((10.0 - (20.0 - 200**0.5)) ** 2)
    assert box_penetration(a, b) > 0
    c = Box(40.0, 0.0, 20.0, 30.0, 20.0, 20.0)
    assert box_distance(a, c) == pytest.approx((20.0**2 + 10.0**2) ** 0.5)


boxes = st.builds(
    Box,
    st.floats(-60, 60),
    st.floats(-60, 60),
    st.just(0.0),
    st.just(10.0),
    st.floats(5, 80),
    st.floats(5, 80),
    st.sampled_from([0.0, 90.0, -90.0, 180.0, 30.0, 0.4, 271.0]),
)


@settings(max_examples=300, deadline=None)
@given(boxes, boxes)
def test_parallel_box_shortcuts_agree_with_the_general_polygon_code(a: Box, b: Box) -> None:
    ca, cb = a.corners(), b.corners()
    general_area = polygon_area(clip_convex(ca, cb))
    assert overlap_area(a, b) == pytest.approx(general_area, abs=1e-6)
    assert overlap_area(a, b) == pytest.approx(overlap_area(b, a), abs=1e-6)
    depth = footprint_penetration(a, b)
    gap = footprint_distance(a, b)
    assert (gap == 0.0) == (depth >= 0.0)
    if gap > 0:
        # The separating-axis gap is a lower bound of the true gap.
        assert -depth <= gap + 1e-9
    assert boxes_within(a, b, 10.0) == (box_distance(a, b) <= 10.0)


@settings(max_examples=60, deadline=None)
@given(
    moves=st.lists(
        st.tuples(
            st.floats(-200, 200), st.floats(100, 380), st.floats(5, 200), st.floats(-180, 180)
        ),
        min_size=1,
        max_size=6,
    )
)
def test_a_held_part_keeps_its_grasp_offset(moves: list[tuple[float, float, float, float]]) -> None:
    scene = Scene.from_layout(LAYOUTS["peg"])
    scene.move_gripper((-100.0, 250.0, 50.0))
    scene.grasp()
    for x, y, z, yaw in moves:
        scene.move_gripper((x, y, z), yaw)
        peg = scene.part("peg green")
        assert peg.position == pytest.approx((x, y, z - 50.0), abs=1e-9)
        assert peg.yaw == pytest.approx(yaw if yaw != -180.0 else 180.0, abs=1e-9)
    s = scene.release()
    assert s.position[2] in (0.0, 6.0, 30.0)  # table, the bore's floor, the hole block's top
    assert not scene.part("peg green").held and scene.holding is None


# --- tolerances tied to the tracker's noise ------------------------------------------------


def release_at(layout: str, part: str, bottom: tuple[float, float, float], **cfg: float) -> Support:
    """Where ``part`` settles when let go with its bottom centre at ``bottom``."""
    scene = Scene.from_layout(LAYOUTS[layout], SceneConfig(**cfg) if cfg else None)
    st = scene.part(part)
    grip = (st.position[0], st.position[1], st.position[2] + 5.0)
    scene.move_gripper(grip)
    scene.grasp(part)
    scene.move_gripper((bottom[0], bottom[1], bottom[2] + 5.0))
    return scene.predict_release()


def test_the_default_tolerances_are_those_of_a_2_mm_tracker() -> None:
    assert SceneConfig() == SceneConfig.from_tracker_noise(2.0)
    quiet = SceneConfig.from_tracker_noise(0.5)
    assert (quiet.position_tolerance, quiet.still_distance) == (1.0, 3.0)
    noisy = SceneConfig.from_tracker_noise(3.0, near_distance=40.0)
    assert (noisy.position_tolerance, noisy.still_distance, noisy.near_distance) == (
        4.5,
        9.0,
        40.0,
    )
    with pytest.raises(SceneError, match="the tracker noise must be a non-negative number"):
        SceneConfig.from_tracker_noise(-1.0)


def test_drift_widens_the_tolerances_as_an_equivalent_white_noise() -> None:
    # Six samples a pose: white jitter averages down, drift between grasp and release
    # does not; √(σ² + 6 d²) is the white σ with the same displacement error.
    assert equivalent_noise(1.2) == 1.2
    assert equivalent_noise(1.0, 1.0) == pytest.approx(7**0.5)
    assert SceneConfig.from_tracker_noise(2.0, drift=0.0) == SceneConfig.from_tracker_noise(2.0)
    drifting = SceneConfig.from_tracker_noise(1.0, drift=1.0)
    sigma = 7**0.5
    assert drifting.position_tolerance == pytest.approx(1.5 * sigma)
    assert drifting.still_distance == pytest.approx(3.0 * sigma)
    assert drifting.settle_tolerance == pytest.approx(2.5 * sigma)
    # Small drift under the floors changes nothing.
    assert SceneConfig.from_tracker_noise(0.3, drift=0.1) == SceneConfig.from_tracker_noise(0.3)
    with pytest.raises(SceneError, match="the tracker drift must be a non-negative number"):
        SceneConfig.from_tracker_noise(1.0, drift=float("nan"))


@pytest.mark.parametrize(
    ("dx", "kind"),
    # jitter 1 mm, drift 0.5 mm: σ √2.5 = 1.58 mm, position tolerance 2.37 mm.
    [(14.27, SupportKind.AROUND), (14.47, SupportKind.TABLE)],
)
def test_a_ring_threads_on_within_the_drift_tolerance(dx: float, kind: SupportKind) -> None:
    config = SceneConfig.from_tracker_noise(1.0, drift=0.5)
    assert config.position_tolerance == pytest.approx(1.5 * 2.5**0.5)
    scene = Scene.from_layout(LAYOUTS["rings"], config)
    st = scene.part("ring blue")
    scene.move_gripper((st.position[0], st.position[1], st.position[2] + 5.0))
    scene.grasp("ring blue")
    scene.move_gripper((dx, 300.0, 115.0))
    assert scene.predict_release().kind is kind


@pytest.mark.parametrize(
    ("dx", "kind"),
    # inner 24 mm: a ring's centre within 12 + 3 mm of the pole's axis threads on; let go
    # 10 mm below the pole's top further out, it falls past it to the table.
    [(14.9, SupportKind.AROUND), (15.1, SupportKind.TABLE)],
)
def test_a_ring_threads_on_within_the_tolerance_of_the_pole(dx: float, kind: SupportKind) -> None:
    support = release_at("rings", "ring blue", (dx, 300.0, 110.0))
    assert support.kind is kind
    # Above the pole's top and off its axis, the ring rests on the pole's top.
    assert release_at("rings", "ring blue", (15.1, 300.0, 121.0)).targets == (("pole", "green"),)


@pytest.mark.parametrize(
    ("z", "kind"),
    # Let go a fraction of a mm (or more) below the pole's top, while sliding down it.
    [(119.7, SupportKind.AROUND), (100.0, SupportKind.AROUND), (-2.9, SupportKind.AROUND)],
)
def test_a_ring_let_go_below_the_pole_top_is_on_the_pole(z: float, kind: SupportKind) -> None:
    support = release_at("rings", "ring blue", (0.8, 299.5, z))
    assert support.kind is kind
    assert support.targets == (("pole", "green"),)


def test_a_ring_estimated_beyond_the_pole_foot_tolerance_is_not_on_it() -> None:
    assert release_at("rings", "ring blue", (0.0, 300.0, -3.1)).kind is not (SupportKind.AROUND)


@pytest.mark.parametrize(
    ("dx", "kind"),
    # bore 22 mm: a peg's axis within 11 + 3 mm of the bore's goes in.
    [(13.9, SupportKind.INTO), (14.1, SupportKind.PARTS)],
)
def test_a_peg_goes_into_a_bore_within_the_tolerance(dx: float, kind: SupportKind) -> None:
    # Let go 1 mm inside the bore (below the hole's top).
    support = release_at("peg", "peg green", (100.0 + dx, 250.0, 29.0))
    assert support.kind is kind


@pytest.mark.parametrize(
    ("z", "on", "noted"),
    # settle_tolerance 5 mm: a block may be estimated up to 5 mm into the one below;
    # deeper, over it and in its upper half (red is 40 mm tall), it was on it (noted).
    [
        (35.1, True, False),
        (34.9, True, True),
        (20.1, True, True),
        (19.9, False, False),
        (42.0, True, False),
    ],
)
def test_a_block_on_a_block_within_the_settle_tolerance(z: float, on: bool, noted: bool) -> None:
    support = release_at("blocks", "block yellow", (-30.0, 300.0, z))
    assert (("block", "red") in support.targets) is on
    assert bool(support.note) is noted
    if noted:
        assert support.note == (
            f"block yellow let go {40.0 - z:.1f} mm into block red, beyond the 5 mm tolerance "
            "but over it and in its upper half: put on it"
        )


def test_a_block_let_go_low_beside_a_block_is_not_on_it() -> None:
    # Overlapping red by 3 mm only (the estimate's error), 10 mm below its top: beside it.
    support = release_at("blocks", "block yellow", (-97.0, 300.0, 30.0))
    assert support.kind is SupportKind.TABLE


def test_the_tolerances_are_configurable() -> None:
    strict = {"position_tolerance": 0.0}
    assert release_at("rings", "ring blue", (12.1, 300.0, 110.0), **strict).kind is (
        SupportKind.TABLE
    )
    assert release_at("rings", "ring blue", (11.9, 300.0, 110.0), **strict).kind is (
        SupportKind.AROUND
    )


@pytest.mark.parametrize(("shift", "unmoved"), [(5.9, True), (6.1, False)])
def test_unmoved_is_within_the_still_distance_on_the_same_support(
    shift: float, unmoved: bool
) -> None:
    scene = Scene.from_layout(LAYOUTS["blocks"])
    scene.move_gripper((-30.0, 300.0, 30.0))
    scene.grasp("block red")
    scene.move_gripper((-30.0 + shift * 0.6, 300.0 + shift * 0.8, 30.0))
    assert scene.unmoved() is unmoved
    if unmoved:
        key = scene.put_back()
        assert key == ("block", "red") and scene.holding is None
        assert scene.part("block red").position == (-30.0, 300.0, 0.0)
        assert scene.grasped_from is None


def test_a_part_put_elsewhere_at_its_old_spot_height_moved() -> None:
    # Lifted from the table and let go over the other block: not where it was.
    scene = Scene.from_layout(LAYOUTS["blocks"])
    scene.move_gripper((-30.0, 300.0, 30.0))
    scene.grasp("block red")
    scene.move_gripper((30.0, 300.0, 75.0))
    assert not scene.unmoved()
    with pytest.raises(SceneError, match="holds nothing"):
        Scene.from_layout(LAYOUTS["blocks"]).put_back()


@pytest.mark.parametrize(("gap", "near"), [(29.9, True), (30.1, False)])
def test_near_is_within_the_near_distance_of_a_part(gap: float, near: bool) -> None:
    # near_distance (30 mm) is an intention, ten times the noisiest tracker's σ: no
    # tolerance on top; the boundary is the part's surface plus 30 mm.
    scene = Scene.from_layout(LAYOUTS["peg"])
    point = (-100.0 + 10.0 + gap, 250.0, 30.0)  # beside the peg's +x face
    assert (("peg", "green") in scene.near(point)) is near
