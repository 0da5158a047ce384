"""``vrteach render-cell``, ``vrteach locate`` and ``vrteach plan``: the task environment."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from vrteach.lang.forms import Form, List
from vrteach.lang.printer import to_text
from vrteach.lang.reader import read_file
from vrteach.resources import atomic_write, resolve
from vrteach.task.calibration import Calibration
from vrteach.task.camera import CameraSpec, render_cell
from vrteach.task.cells import hostile_render
from vrteach.task.errors import LocateError, TaskError
from vrteach.task.locate import LOCATORS, get_locator
from vrteach.task.network import ROBOT_MODELS
from vrteach.task.palette import Palette
from vrteach.task.plan import REPLANNERS, replan
from vrteach.world.layout import Layout, load_layout

PARTIAL = 4
"""``vrteach locate``'s exit status when some parts were located and some were not."""


class TaskCliError(TaskError):
    """A task command's file or argument that cannot be used."""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``render-cell``, ``locate`` and ``plan``."""
    render = sub.add_parser(
        "render-cell",
        help="render a task layout as a synthetic camera image",
        description="Render LAYOUT as the cell camera sees it (640x480 by default, ~850 mm "
        "above the table, tilted), with seeded lighting, shadows and noise; optionally a "
        "16-bit depth PNG in mm and the camera's calibration file.",
    )
    render.add_argument(
        "layout", metavar="LAYOUT", help="a .vrl file with a deflayout, or a shipped layout name"
    )
    render.add_argument(
        "--name", help="which deflayout, when the file has several (default: its only one)"
    )
    render.add_argument("-o", "--output", required=True, metavar="PNG", help="colour image out")
    render.add_argument(
        "--depth",
        metavar="PNG",
        help="also write the depth image (mm, 16 bit, for programs) and beside it "
        "PNG-preview.png, colour-mapped for people (near is warm)",
    )
    render.add_argument("--seed", type=int, default=0, help="lighting and noise seed (default 0)")
    render.add_argument("--calibration-out", metavar="JSON", help="write the calibration file")
    render.add_argument("--json", action="store_true", help="print the ground truth as JSON")
    render.add_argument(
        "--hostile",
        action="store_true",
        help="a hard cell, all seeded: an oblique camera 45-70 degrees below the horizontal "
        "from any side with lens distortion, colour casts, gain, vignetting, soft shadows, "
        "blur, noise, JPEG, a textured table, ArUco fiducials and look-alike distractors",
    )
    render.set_defaults(handler=_render)

    cal = sub.add_parser(
        "calibrate-camera",
        help="measure a camera's intrinsics and lens distortion from chessboard images",
        description="Find a chessboard in each IMAGE, measure the camera matrix and OpenCV's "
        "Brown-Conrady distortion, and write a vrteach-calibration/1 file with intrinsics "
        "only. Add the table's fiducials (--fiducials) and `vrteach locate` finds the "
        "camera's pose in every image by itself.",
    )
    cal.add_argument("images", nargs="+", metavar="IMAGE", help="views of the chessboard")
    cal.add_argument("--board", required=True, metavar="COLSxROWS", help="inner corners, e.g. 9x6")
    cal.add_argument("--square", required=True, type=float, metavar="MM", help="square side")
    cal.add_argument(
        "--fiducials",
        metavar="JSON",
        help='the table\'s ArUco markers: [{"id": 0, "center": [x, y], "size": mm}, ...]',
    )
    cal.add_argument(
        "--table-color", metavar="B,G,R", help="the table's colour under neutral light"
    )
    cal.add_argument("-o", "--output", required=True, metavar="JSON", help="calibration out")
    cal.set_defaults(handler=_calibrate)

    loc = sub.add_parser(
        "locate",
        help="find the parts of a layout in a camera image",
        description="Locate the parts listed by --parts (kinds, colours, heights) in IMG "
        "and print the task layout: positions corrected for each part's height, footprint "
        "sizes and yaw. On failure the debug overlay shows masks, blobs and labels. "
        "Exit status 0: every part located; 4: partial (the parts located are printed, "
        "each problem with its part on stderr); 1: nothing usable.",
    )
    loc.add_argument("image", metavar="IMG", help="8-bit colour PNG")
    loc.add_argument("--calibration", required=True, metavar="JSON", help="calibration file")
    loc.add_argument(
        "--parts",
        required=True,
        metavar="LAYOUT",
        help="the expected parts (.vrl, or a shipped layout name)",
    )
    loc.add_argument(
        "--name", help="which deflayout in --parts, when it has several (default: its only one)"
    )
    loc.add_argument("--depth", metavar="PNG", help="16-bit depth image in mm")
    loc.add_argument("--palette", metavar="JSON", help="colour palette (default: built in)")
    loc.add_argument("--locator", default="hsv", choices=sorted(LOCATORS), help="locator")
    loc.add_argument("--overlay", metavar="PNG", help="write the debug overlay (also on errors)")
    loc.add_argument(
        "--strict", action="store_true", help="fail on blobs of colours no expected part has"
    )
    loc.add_argument(
        "--table-only",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="search only over the table (x in [-w/2, w/2], y in [0, d] of the layout's "
        "table size, plus 30 mm) and up to the tallest part; --no-table-only searches the "
        "whole image (default: table only)",
    )
    loc.add_argument(
        "--pose",
        default="auto",
        choices=("auto", "fiducials", "calibration"),
        help="the camera's pose: the calibration's, or solved from the fiducials found in "
        "the image (auto: from the fiducials when the calibration has intrinsics only)",
    )
    loc.add_argument(
        "--balance",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="white-balance and flatten the image against the table first (default: on)",
    )
    loc.add_argument("--layout-out", metavar="VRL", help="write the located layout as deflayout")
    loc.add_argument("--json", action="store_true", help="print the reports as JSON")
    loc.set_defaults(handler=_locate)

    plan = sub.add_parser(
        "plan",
        help="check and replan the order of task-level commands",
        description="Build the precedence network of the operations in COMMANDS over the "
        "task layout, keep the operator's order where the robot can follow it, change it "
        "where it cannot, and explain every change. COMMANDS holds (pick_up …) and (put …) "
        "forms, or a (defscript …) of them.",
    )
    plan.add_argument(
        "commands", metavar="COMMANDS", help="file of command forms, or a shipped case name"
    )
    plan.add_argument(
        "--layout", required=True, metavar="TASK", help="task layout (.vrl or shipped name)"
    )
    plan.add_argument(
        "--name", help="which deflayout in --layout, when it has several (default: its only one)"
    )
    plan.add_argument(
        "--teach",
        metavar="TEACH",
        help="teaching layout: bind the commands to the task layout first (default: the "
        "commands already name the task layout's parts)",
    )
    plan.add_argument(
        "--robot-model", default="rv-m1", choices=sorted(ROBOT_MODELS), help="robot model"
    )
    plan.add_argument(
        "--replanner", default="precedence", choices=sorted(REPLANNERS), help="replanner"
    )
    plan.add_argument("--graph", metavar="OUT", help="draw the network: OUT.png or OUT.dot")
    plan.add_argument(
        "--commands-out",
        metavar="FILE",
        help="write the bound, replanned commands, one form a line, for vrteach expand",
    )
    plan.add_argument("--json", action="store_true", help="print the plan as JSON")
    plan.set_defaults(handler=_plan)


def _atomic_write(path: str, data: bytes) -> None:
    atomic_write(path, data)


def _write_png(path: str, image: npt.NDArray[np.generic]) -> None:
    data: npt.NDArray[np.uint8] | npt.NDArray[np.uint16] = (
        np.asarray(image, np.uint16) if image.dtype == np.uint16 else np.asarray(image, np.uint8)
    )
    ok, buf = cv2.imencode(".png", data)
    if not ok:
        raise TaskCliError(f"{path}: cannot encode the image as PNG", code="cli/write")
    _atomic_write(path, buf.tobytes())


def read_image(path: str, depth: bool = False) -> npt.NDArray[np.generic]:
    """A colour image, or a 16-bit depth image in mm, as a CLI argument; clear errors."""
    if not Path(path).is_file():
        raise TaskCliError(f"{path}: no such file", code="cli/no-file")
    flag = cv2.IMREAD_UNCHANGED if depth else cv2.IMREAD_COLOR
    # Decoding from memory keeps libpng's own complaints about a bad file off stderr
    # (the error below says it instead).
    try:
        data = np.fromfile(path, np.uint8)
    except OSError as exc:
        raise TaskCliError(f"{path}: cannot read: {exc.strerror or exc}", code="cli/read") from None
    img = _quiet_decode(data, flag) if data.size else None
    if img is None:
        raise TaskCliError(f"{path}: not an image OpenCV can read", code="cli/bad-image")
    if depth and (img.dtype != np.uint16 or img.ndim != 2):
        raise TaskCliError(
            f"{path}: a depth image must be a single-channel 16-bit PNG (mm)",
            code="cli/bad-depth",
        )
    return np.asarray(img)


def _quiet_decode(data: npt.NDArray[np.uint8], flag: int) -> npt.NDArray[np.generic] | None:
    """``cv2.imdecode`` with OpenCV's and libpng's own stderr lines kept out of the
    user's terminal (the caller reports a bad image in one line of its own)."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            try:
                img = cv2.imdecode(data, flag)
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)
    return None if img is None else np.asarray(img)


def _load_layout(path: str, name: str | None) -> Layout:
    return load_layout(resolve(path, "layout"), name)


def _render(args: argparse.Namespace) -> int:
    layout = _load_layout(args.layout, args.name)
    if args.hostile:
        rendered = hostile_render(layout, args.seed, depth=bool(args.depth))
    else:
        rendered = render_cell(layout, CameraSpec(), seed=args.seed, depth=bool(args.depth))
    _write_png(args.output, rendered.image)
    written = [args.output]
    if args.depth and rendered.depth is not None:
        from vrteach.demo import depth_preview

        _write_png(args.depth, rendered.depth)
        preview = str(Path(args.depth).with_suffix("")) + "-preview.png"
        _write_png(preview, depth_preview(rendered.depth))
        written += [args.depth, preview]
    if args.calibration_out:
        text = json.dumps(rendered.calibration.to_json(), indent=2) + "\n"
        _atomic_write(args.calibration_out, text.encode())
    if args.json:
        print(json.dumps(rendered.to_json(), indent=2))
    else:
        print(rendered)
        if args.calibration_out:
            written.append(args.calibration_out)
        print("wrote " + ", ".join(written))
    return 0


def _locate(args: argparse.Namespace) -> int:
    calib = Calibration.load(args.calibration)
    parts = _load_layout(args.parts, args.name)
    image = np.asarray(read_image(args.image), np.uint8)
    depth = np.asarray(read_image(args.depth, depth=True), np.uint16) if args.depth else None
    options: dict[str, object] = {"palette": Palette.load(args.palette)} if args.palette else {}
    if args.strict:
        options["strict"] = True
    if not args.table_only:
        options["table_only"] = False
    if not args.balance:
        options["balance"] = False
    if args.pose != "auto":
        options["pose"] = args.pose
    locator = get_locator(args.locator, **options)
    location = locator.locate(image, calib, parts, depth)
    if args.overlay:
        _write_png(args.overlay, location.overlay)
    if args.layout_out:
        _atomic_write(args.layout_out, location.layout.to_text().encode())
    try:
        location.check()
    except LocateError as exc:
        if args.overlay:
            exc.hint = f"the debug overlay (masks, blobs, labels) is in {args.overlay}"
        if not any(r.found for r in location.reports):
            raise
        if args.json:
            print(json.dumps(location.to_json(), indent=2))
        else:
            print(location)
        print(exc.render(), file=sys.stderr)
        return PARTIAL
    if args.json:
        print(json.dumps(location.to_json(), indent=2))
    else:
        print(location)
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from vrteach.task.calibration import Fiducial
    from vrteach.task.fiducials import calibrate_chessboard

    try:
        cols, rows = (int(v) for v in args.board.lower().split("x"))
    except ValueError:
        raise TaskCliError(
            f"--board {args.board}: inner corners as COLSxROWS, e.g. 9x6", code="cli/board"
        ) from None
    images = [np.asarray(read_image(p), np.uint8) for p in args.images]
    result = calibrate_chessboard(images, (cols, rows), args.square)
    calib = result.calibration
    if args.fiducials:
        try:
            data = json.loads(Path(args.fiducials).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise TaskCliError(f"{args.fiducials}: cannot read: {exc}", code="cli/read") from None
        if not isinstance(data, list):
            raise TaskCliError(
                f"{args.fiducials}: a list of fiducials expected", code="cli/fiducials"
            )
        calib = calib.with_extras(fiducials=[Fiducial.from_json(f) for f in data])
    if args.table_color:
        try:
            b, g, r = (float(v) for v in args.table_color.split(","))
        except ValueError:
            raise TaskCliError(
                f"--table-color {args.table_color}: three numbers B,G,R", code="cli/colour"
            ) from None
        calib = calib.with_extras(table_color=(b, g, r))
    _atomic_write(args.output, (json.dumps(calib.to_json(), indent=2) + "\n").encode())
    k = calib.camera_matrix
    print(
        f"board found in {len(result.used)} of {len(images)} images; reprojection error "
        f"{result.rms_px:.3f} px; focal {k[0, 0]:.1f} x {k[1, 1]:.1f} px, principal point "
        f"({k[0, 2]:.1f}, {k[1, 2]:.1f}), distortion "
        + ", ".join(f"{v:.4f}" for v in calib.distortion)
    )
    print(f"wrote {args.output}")
    return 0


def _commands(path: str) -> list[Form]:
    out: list[Form] = []
    for form in read_file(resolve(path, "script")):
        if isinstance(form, List) and form.head_key == "defscript":
            out.extend(
                f
                for f in form.items[2:]
                if isinstance(f, List) and f.head_key in ("pick_up", "put")
            )
        elif isinstance(form, List) and form.head_key in ("deflayout",):
            continue
        else:
            out.append(form)
    return out


def _plan(args: argparse.Namespace) -> int:
    layout = _load_layout(args.layout, args.name)
    commands = _commands(args.commands)
    binding = None
    if args.teach:
        from vrteach.task.bind import bind

        teach = _load_layout(args.teach, None)
        binding = bind(commands, teach, layout)
        commands, layout = binding.commands, binding.layout
    plan = replan(commands, layout, args.robot_model, replanner=args.replanner)
    if args.commands_out:
        text = "".join(to_text(c) + "\n" for c in plan.commands)
        _atomic_write(args.commands_out, text.encode())
    if args.graph:
        from vrteach.task.graph import draw, to_dot

        if args.graph.endswith(".dot"):
            _atomic_write(args.graph, to_dot(plan).encode())
        elif args.graph.endswith(".png"):
            _write_png(args.graph, draw(plan))
        else:
            raise TaskCliError(
                f"--graph {args.graph}: the file name must end in .png or .dot",
                code="cli/graph-format",
            )
    if args.json:
        data = plan.to_json()
        if binding is not None:
            data["binding"] = binding.to_json()
        print(json.dumps(data, indent=2))
    else:
        if binding is not None:
            print(binding)
        print(plan)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit("run as: vrteach render-cell|locate|plan …")
