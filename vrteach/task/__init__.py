"""The task environment: find the parts with a camera, bind the commands to them, replan.

Pipeline::

    rendered = render_cell(layout, seed=1)                  # or a real camera image
    location = locate(rendered.image, rendered.calibration, task_parts, depth=rendered.depth)
    binding = bind(commands, teach_layout, location.layout)
    plan = replan(binding.commands, binding.layout, "rv-m1")

Plug points: :class:`Locator` (``"hsv"``), :class:`Replanner` (``"precedence"``),
:class:`RobotModel` (``"rv-m1"``, ``"pusher"``).
"""

from vrteach.task.bind import Binding, Placement, bind
from vrteach.task.calibration import Calibration, Fiducial, look_at
from vrteach.task.camera import CameraSpec, Lighting, Rendered, render_cell
from vrteach.task.errors import (
    BindError,
    CalibrationError,
    LocateError,
    PlanError,
    TaskError,
)
from vrteach.task.locate import (
    LOCATORS,
    HsvLocator,
    Locator,
    get_locator,
    locate,
    register_locator,
)
from vrteach.task.location import Location, PartReport, Problem
from vrteach.task.network import (
    ROBOT_MODELS,
    ApproachModel,
    Edge,
    Network,
    Operation,
    RobotModel,
    build_network,
    operations,
    register_robot_model,
    robot_model,
    simulate,
)
from vrteach.task.palette import ColorRange, Palette, default_palette
from vrteach.task.plan import (
    REPLANNERS,
    Change,
    Plan,
    PrecedenceReplanner,
    Replanner,
    get_replanner,
    register_replanner,
    replan,
)

__all__ = [
    "LOCATORS",
    "REPLANNERS",
    "ROBOT_MODELS",
    "ApproachModel",
    "BindError",
    "Binding",
    "Calibration",
    "CalibrationError",
    "CameraSpec",
    "Change",
    "ColorRange",
    "Edge",
    "Fiducial",
    "HsvLocator",
    "Lighting",
    "LocateError",
    "Location",
    "Locator",
    "Network",
    "Operation",
    "Palette",
    "PartReport",
    "Placement",
    "Plan",
    "PlanError",
    "PrecedenceReplanner",
    "Problem",
    "Rendered",
    "Replanner",
    "RobotModel",
    "TaskError",
    "bind",
    "build_network",
    "default_palette",
    "get_locator",
    "get_replanner",
    "locate",
    "look_at",
    "operations",
    "register_locator",
    "register_replanner",
    "register_robot_model",
    "render_cell",
    "replan",
    "robot_model",
    "simulate",
]
