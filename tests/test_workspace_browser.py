"""The workspace page in a real browser: headless Chromium driven by Playwright.

The operator is the page's own mouse/keyboard operator: keys go through
Playwright's keyboard into the page; the page runs on a manual clock
(``?clock=manual``) so that a held key moves the hand a known distance per tick
(2.5 mm in the plane, 1.667 mm up or down at 60 Hz) and the streams are the same
on every run. Screenshots go to each test's temporary folder.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from benchmarks.bench_workspace import ARGS
from vrteach.workspace.server import ServerThread, WorkspaceServer
from vrteach.workspace.session import Session, choose_layout

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DOCS = Path(__file__).resolve().parent.parent / "docs" / "images"
"""Where VRTEACH_DOC_SHOTS=1 copies the screenshots docs/workspace.md shows."""
DOC_SHOTS = {"peg-in-hole", "bridge-collision", "bridge-run"}

if CHROMIUM is None:
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail("CI=true and no chromium: .ci/run installs it", pytrace=False)
    pytest.skip("no chromium on PATH (apt-get install chromium)", allow_module_level=True)

playwright_api = pytest.importorskip("playwright.sync_api")


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with playwright_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        yield b
        b.close()


class Page:
    """A workspace page over a fresh session, with helpers to drive the hand."""

    def __init__(self, browser: Any, layout: str, tmp: Path) -> None:
        self.tmp = tmp
        self.session = Session(choose_layout(layout), tmp / "out")
        self.server = ServerThread(WorkspaceServer(self.session))
        self.page = browser.new_page(viewport={"width": 1100, "height": 700})
        self.errors: list[str] = []
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(self.server.url + "&clock=manual")
        self.page.wait_for_function("window.vrteach && window.vrteach.ready", timeout=30000)
        self.sent = 0
        self.shots = 0

    def close(self) -> None:
        self.page.close()
        self.server.stop()
        self.session.close()
        assert self.errors == []

    def eval(self, js: str) -> Any:
        return self.page.evaluate(js)

    def ticks(self, n: int) -> None:
        if n <= 0:
            return
        self.eval(f"window.vrteach.tick({n})")
        self.sent += n
        self.page.wait_for_function(
            f"window.vrteach.feedbacks >= {self.sent}", polling=10, timeout=30000
        )

    def hold(self, key: str, n: int) -> None:
        self.page.keyboard.down(key)
        self.ticks(n)
        self.page.keyboard.up(key)

    def rest(self, n: int = 30) -> None:
        self.ticks(n)

    def shot(self, name: str) -> Path:
        self.shots += 1
        path = self.tmp / f"{self.shots:02d}-{name}.png"
        self.page.wait_for_timeout(100)
        self.page.screenshot(path=path)
        if os.environ.get("VRTEACH_DOC_SHOTS") == "1" and name in DOC_SHOTS:
            import cv2

            img = cv2.imread(str(path))
            small = cv2.resize(img, (880, 560), interpolation=cv2.INTER_AREA)
            DOCS.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(
                str(DOCS / f"workspace-{name}.png"), small, [cv2.IMWRITE_PNG_COMPRESSION, 9]
            )
        return path

    def commands(self) -> list[str]:
        return list(self.eval("window.vrteach.commands"))

    def pick(self, dx: int, dy: int, down: int, up: int | None = None) -> None:
        """From above, move by (dx, dy) ticks, lower ``down`` ticks, rest, close (Space
        stays held until :meth:`place`), rest, raise back."""
        self.move(dx, dy)
        self.hold("KeyF", down)
        self.rest(20)
        self.page.keyboard.down("Space")
        self.ticks(30)
        self.hold("KeyR", down if up is None else up)
        self.rest(10)

    def place(self, dx: int, dy: int, down: int, up: int | None = None) -> None:
        """Carry by (dx, dy) ticks, lower, rest, open, rest, raise."""
        self.move(dx, dy)
        self.hold("KeyF", down)
        self.rest(20)
        self.page.keyboard.up("Space")
        self.ticks(30)
        self.hold("KeyR", down if up is None else up)
        self.rest(10)

    def move(self, dx: int, dy: int, rest: int = 10) -> None:
        """Move by (dx, dy) ticks: both keys together, then the longer one alone."""
        kx = "KeyD" if dx > 0 else "KeyA"
        ky = "KeyW" if dy > 0 else "KeyS"
        both = min(abs(dx), abs(dy))
        if both:
            self.page.keyboard.down(kx)
            self.page.keyboard.down(ky)
            self.ticks(both)
            self.page.keyboard.up(kx if abs(dx) == both else ky)
            self.ticks(max(abs(dx), abs(dy)) - both)
            self.page.keyboard.up(ky if abs(dx) == both else kx)
        elif dx or dy:
            self.hold(kx if dx else ky, abs(dx) or abs(dy))
        self.rest(rest)


@pytest.fixture
def page(browser: Any, tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[Page]:
    layout = getattr(request, "param", "peg-in-hole")
    p = Page(browser, layout, tmp_path)
    yield p
    p.close()


def _recognise_cli(folder: Path, layout: str) -> list[str]:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "vrteach",
            "recognise",
            str(folder / "demo.glove.jsonl"),
            "--layout",
            layout,
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


def _pixel(png: Path, x: float, y: float) -> tuple[int, int, int]:
    import cv2

    img = cv2.imread(str(png))
    b, g, r = (int(v) for v in img[round(y), round(x)])
    return r, g, b


@pytest.mark.parametrize("page", ["peg-in-hole"], indirect=True)
def test_peg_in_hole_by_keyboard_undo_save_and_recognise(page: Page) -> None:
    # Gripper at (0, 150, 200); peg green at (-80, 260), 60 tall; hole red at (80, 300).
    page.shot("start")
    # Headless Chromium has no immersive-vr: no Enter VR button.
    assert page.eval("document.getElementById('enter-vr').hidden") is True
    # A bad sample is answered in the error panel; the session goes on.
    page.eval("window.vrteach.conn.send({type: 'sample', epoch: 0, sample: {t: 0}})")
    page.page.wait_for_selector("#error:not([hidden])")
    assert page.eval("document.getElementById('error-title').textContent") == (
        "sample: protocol/missing-field"
    )
    assert page.eval("document.getElementById('error-text').textContent").startswith(
        "sample 1: sample has no 'pos' field"
    )
    page.page.click("#error-close")
    page.pick(dx=-32, dy=44, down=102)  # to (-80, 260, 30)
    # Held and lifted straight up, the peg would still settle where it was: its pick_up
    # waits until it has moved (a grasp that moves nothing is no command).
    assert page.commands() == []
    assert page.eval("window.vrteach.lastFeedback.scene.gripper.holding") == "peg green"
    page.place(dx=64, dy=16, down=27)  # to (80, 300, 65): the peg's foot 5 mm over the hole
    assert page.commands() == ["pick_up PEG GREEN", "put PEG GREEN into HOLE RED"]
    page.shot("peg-in-hole")
    state = page.eval("document.getElementById('state').textContent")
    assert state == "q0"
    # Undo: the put is taken back, the peg is in the hand again over the hole.
    page.page.click("#undo")
    page.page.wait_for_function("window.vrteach.commands.length === 1")
    assert page.eval("document.querySelectorAll('#commands li').length") == 1
    feedback_scene = page.session.scene
    assert feedback_scene.holding == ("peg", "green")
    # Demonstrate the put again from where the undo left the hand, then save.
    page.sent = page.eval("window.vrteach.feedbacks")
    page.rest(10)
    page.page.keyboard.up("Space")
    page.ticks(30)
    page.hold("KeyR", 30)
    page.rest(10)
    assert page.commands() == ["pick_up PEG GREEN", "put PEG GREEN into HOLE RED"]
    page.page.click("#save")
    page.page.wait_for_function("window.vrteach.saved !== undefined")
    folder = page.session.folder
    assert (folder / "storyboard.png").stat().st_size > 1000
    assert (folder / "commands.txt").read_text() == (
        "pick_up PEG GREEN\nput PEG GREEN into HOLE RED\n"
    )
    # The mouse: with Shift held the hand heads for the point under the cursor.
    z = page.eval("window.vrteach.lastFeedback.scene.gripper.position[2]")
    at = page.eval(f"window.vrteach.project([-150, 120, {z}])")
    page.page.keyboard.down("Shift")
    page.page.mouse.move(at["x"], at["y"])
    page.ticks(150)
    page.page.keyboard.up("Shift")
    x, y, _ = page.eval("window.vrteach.lastFeedback.scene.gripper.position")
    assert abs(x + 150) < 2 and abs(y - 120) < 2, (x, y)
    assert _recognise_cli(folder, "peg-in-hole") == [
        "(pick_up PEG GREEN)",
        "(put PEG GREEN into HOLE RED)",
    ]


BRIDGE = [
    "pick_up BLOCK BLUE",
    "put BLOCK BLUE on TABLE at -60.0 300.0",
    "pick_up BLOCK RED",
    "put BLOCK RED on TABLE at 60.0 300.0",
    "pick_up BLOCK GREEN",
    "put BLOCK GREEN on BLOCK BLUE and BLOCK RED",
    "pick_up BLOCK YELLOW",
    "put BLOCK YELLOW on TABLE at 0.0 300.0",
]


def _grey(rgb: tuple[int, int, int]) -> bool:
    return max(rgb) - min(rgb) <= 12 and max(rgb) >= 60


@pytest.mark.parametrize("page", ["bridge"], indirect=True)
def test_bridge_by_keyboard_collision_and_run_on_the_twin(page: Page) -> None:
    # Gripper at (0, 150, 200); A blue (-130, 220), B red (130, 220), C green (0, 370)
    # 160 x 40 x 30, D yellow (-140, 330); blocks 40 high, grasped at mid-height.
    page.pick(dx=-52, dy=28, down=108)  # blue, tip at z 20
    page.place(dx=28, dy=32, down=108)  # (-60, 300) on the table
    page.pick(dx=76, dy=-32, down=108)  # red
    page.place(dx=-28, dy=32, down=108)  # (60, 300)
    assert page.commands() == BRIDGE[:4]
    page.hold("KeyQ", 90)  # turn 90°: the fingers span C's 40 mm side
    page.pick(dx=-24, dy=28, down=111)  # green, tip at z 15
    page.place(dx=0, dy=-28, down=85, up=85)  # over A and B: C's foot 3 mm above their tops
    assert page.commands() == BRIDGE[:6]
    page.hold("KeyE", 90)
    page.pick(dx=-56, dy=12, down=108, up=6)  # yellow, lifted 10 mm only
    page.move(dx=0, dy=-52)  # to the front, clear of A
    page.move(dx=56, dy=0)  # in front of the gap between A and B
    page.hold("KeyF", 6)
    top = page.eval("window.vrteach.project([-66, 300, 70])")  # C's top over A
    before = page.shot("bridge-before-slide")
    page.move(dx=0, dy=40, rest=20)  # slide D under C: the fingers hit C
    colours = page.eval("window.vrteach.lastFeedback.scene.colours")
    assert colours == {"gripper": "white", "block green": "grey"}
    hit = page.shot("bridge-collision")
    r, g, b = _pixel(before, top["x"], top["y"])
    assert g > r + 40 and g > b + 40, (r, g, b)  # C drawn green before the hit
    assert _grey(_pixel(hit, top["x"], top["y"])), _pixel(hit, top["x"], top["y"])
    page.place(dx=0, dy=0, down=0, up=0)  # open where it is
    page.move(dx=0, dy=-40)
    assert page.commands() == BRIDGE
    page.hold("KeyR", 60)
    page.shot("bridge-taught")
    # Run: planned op1-op2-op4-op3 with the reason, then the arm twin builds it.
    page.page.click("#run")
    page.page.wait_for_function("window.vrteach.runResult !== null", timeout=120000)
    result = page.eval("window.vrteach.runResult")
    assert result["ok"], result["failure"]
    assert result["reasons"][0] == "operator order op1-op2-op3-op4 → planned op1-op2-op4-op3"
    assert "BLOCK GREEN is in place it blocks" in result["reasons"][1]
    assert result["order"] == BRIDGE[:4] + BRIDGE[6:] + BRIDGE[4:6]
    assert page.eval("document.querySelector('#plan .reason').textContent") == result["reasons"][0]
    page.eval(f"window.vrteach.seek({len(result['frames']) - 1})")
    tip = page.eval("window.vrteach.twinTip()")
    last = result["frames"][-1]["tip"]
    assert max(abs(a - b) for a, b in zip(tip, last, strict=True)) < 0.5, (tip, last)
    page.shot("bridge-run")


def test_view_replays_a_finished_run_with_a_time_slider(browser: Any, tmp_path: Path) -> None:
    from vrteach.teach import demonstrate, recognise
    from vrteach.workspace.replay import Replay
    from vrteach.workspace.twin import run_task, write_run

    folder = tmp_path / "bridge"
    folder.mkdir()
    stream = demonstrate("bridge", seed=1)
    stream.write(folder / "demo.glove.jsonl")
    choice = choose_layout("bridge")
    assert choice.cell is not None
    write_run(folder, run_task(stream, choice.layout, choice.cell))
    replay = Replay.load(folder)
    server = ServerThread(WorkspaceServer(replay))
    page = browser.new_page(viewport={"width": 1100, "height": 700})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(server.url)
        page.wait_for_function("window.vrteach && window.vrteach.ready", timeout=30000)
        assert page.evaluate("document.getElementById('undo').hidden")
        last = len(replay.demo["frames"]) - 1
        page.evaluate(f"window.vrteach.seekDemo({last})")
        taught = [t[1:-1] for t in recognise(stream, choice.layout).texts()]
        assert len(taught) == len(BRIDGE)
        assert page.evaluate("window.vrteach.commands") == taught
        page.evaluate(f"window.vrteach.seekDemo({last // 2})")
        half = page.evaluate("window.vrteach.commands")
        assert 0 < len(half) < len(taught) and half == taught[: len(half)]
        page.screenshot(path=tmp_path / "view-demo.png")
        page.click("#show-run")
        page.wait_for_function("window.vrteach.runResult !== null")
        frames = page.evaluate("window.vrteach.runResult.frames")
        page.evaluate(f"window.vrteach.seek({len(frames) - 1})")
        tip = page.evaluate("window.vrteach.twinTip()")
        assert max(abs(a - b) for a, b in zip(tip, frames[-1]["tip"], strict=True)) < 0.5
        page.screenshot(path=tmp_path / "view-run.png")
    finally:
        page.close()
        server.stop()
    assert errors == []
