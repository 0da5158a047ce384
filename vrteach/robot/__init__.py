"""The robot end: RV-M1 commands, kinematics, serial link, simulated controller, executor.

The public surface::

    from vrteach.robot import open_robot, run_program

    result = run_program(program, "movemaster+sim://?time_scale=0", layout=layout,
                         journal="run.jsonl")
    result.scene            # the simulated parts at the end (JSON), for a simulated backend

See ``docs/robot.md`` for URLs, line settings, the journal and resume.
"""

from vrteach.robot.backend import Backend, Robot, backends, open_robot, register_backend
from vrteach.robot.check import CheckConfig, check_program
from vrteach.robot.commands import Command, Limits, make_command, parse_command
from vrteach.robot.errors import (
    BackendError,
    CommandError,
    ControllerError,
    ForceLimitError,
    InterruptedRun,
    JournalError,
    LinkError,
    ProgramRejected,
    ReplyError,
    RobotError,
    UnreachableError,
)
from vrteach.robot.executor import Executor, RunConfig, RunResult, plan_program, run_program
from vrteach.robot.journal import Journal, JournalData, read_journal
from vrteach.robot.kinematics import RV_M1, ArmGeometry, Joints, Pose, fk, ik, reachable

__all__ = [
    "RV_M1",
    "ArmGeometry",
    "Backend",
    "BackendError",
    "CheckConfig",
    "Command",
    "CommandError",
    "ControllerError",
    "Executor",
    "ForceLimitError",
    "InterruptedRun",
    "Joints",
    "Journal",
    "JournalData",
    "JournalError",
    "Limits",
    "LinkError",
    "Pose",
    "ProgramRejected",
    "ReplyError",
    "Robot",
    "RobotError",
    "RunConfig",
    "RunResult",
    "UnreachableError",
    "backends",
    "check_program",
    "fk",
    "ik",
    "make_command",
    "open_robot",
    "parse_command",
    "plan_program",
    "reachable",
    "read_journal",
    "register_backend",
    "run_program",
]
