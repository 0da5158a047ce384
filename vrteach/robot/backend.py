"""Robot backends chosen by URL, like pyserial's ``serial_for_url``.

========================  ==========================================================
``movemaster:///dev/X``   a real RV-M1 on serial port ``/dev/X``
                          (``?baudrate=9600&bytesize=7&parity=E&stopbits=2&rtscts=0``)
``movemaster+sim://``     the simulated controller on a real pseudo-terminal, driven
                          through the same serial code as the real arm
``sim://``                the simulated controller in-process (no serial line)
========================  ==========================================================

Query-string options and keyword options are merged (keywords win). Every
backend takes ``timeout``, ``motion_timeout`` and ``er_retries``; the simulated
ones also ``time_scale`` (0 = no waiting), ``layout`` (a :class:`Layout` or a
layout file), ``tool_length``, ``stiffness``, and — in code — ``controller``
(an existing :class:`Controller`, to keep its state across connections) and
``faults``. :func:`register_backend` adds a scheme.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any, Protocol
from urllib.parse import parse_qsl, unquote, urlsplit

from vrteach.robot.commands import Command
from vrteach.robot.errors import BackendError
from vrteach.robot.kinematics import Pose
from vrteach.robot.link import Exchange, LineSettings, Link, LoopTransport, SerialTransport
from vrteach.robot.movemaster.physics import ROLL_FRAMES
from vrteach.robot.movemaster.ptyserver import PtyServer
from vrteach.robot.movemaster.simulator import Controller, Fault, SimConfig
from vrteach.robot.sensor import ForceSensor, Reading, SimulatedSensor
from vrteach.world.layout import Layout, load_layout


class Backend(Protocol):
    """What the executor needs from a connected robot (:class:`Robot` is the one in use;
    a plug-in backend may return another object of this shape from its factory)."""

    url: str
    sensor: ForceSensor | None

    def execute(
        self, command: Command, *, timeout: float | None = None, busy: float | None = None
    ) -> Exchange:
        """Send one command and read its reply and ``ER``."""

    def where(self) -> Pose:
        """The current pose by ``WH``."""

    @property
    def link(self) -> Link:
        """The protocol link (its waits, :meth:`Link.queue`)."""

    def read_force(self) -> Reading | None:
        """A force-torque reading, or ``None`` without a sensor."""

    def scene_json(self) -> dict[str, Any] | None:
        """The simulated parts' state, or ``None``."""

    def close(self) -> None:
        """Release the connection."""


class Robot:
    """A connected arm: the protocol link, an optional force-torque sensor, and for the
    simulated backends the controller (its scene and logs)."""

    def __init__(
        self,
        url: str,
        link: Link,
        *,
        sensor: ForceSensor | None = None,
        controller: Controller | None = None,
        server: PtyServer | None = None,
        settings: LineSettings | None = None,
    ) -> None:
        self.url = url
        self.link = link
        self.sensor = sensor
        self.controller = controller
        self.server = server
        self.settings = settings

    @property
    def simulated(self) -> bool:
        """Whether the arm is the simulated controller."""
        return self.controller is not None

    def execute(
        self, command: Command, *, timeout: float | None = None, busy: float | None = None
    ) -> Exchange:
        """Send one command and read ``ER`` (see :meth:`Link.exchange`); ``busy`` is the
        expected busy time in seconds (``None``: unknown)."""
        return self.link.exchange(command, timeout=timeout, busy=busy)

    def where(self) -> Pose:
        """The current pose by ``WH``."""
        return self.link.where()

    def read_force(self) -> Reading | None:
        """A force-torque reading, or ``None`` without a sensor."""
        return self.sensor.read() if self.sensor is not None else None

    def scene_json(self) -> dict[str, Any] | None:
        """The simulated parts' state (``None`` for a real arm or no layout)."""
        return self.controller.scene_json() if self.controller is not None else None

    def close(self) -> None:
        """Close the link (and stop a pseudo-terminal server)."""
        self.link.close()
        if self.server is not None:
            self.server.stop()

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


Factory = Callable[[str, dict[str, Any]], Robot]
_BACKENDS: dict[str, Factory] = {}

BAUDRATES = (300, 600, 1200, 2400, 4800, 9600)
"""The rates the RV-M1 drive unit's switches offer ([U]: 9600 is confirmed, 4800 seen on one
unit; the others are the usual steps of its generation)."""

_TRUE = ("1", "true", "yes", "on")
_FALSE = ("0", "false", "no", "off")


def _boolean(text: str) -> bool:
    value = text.strip().lower()
    if value in _TRUE:
        return True
    if value in _FALSE:
        return False
    raise ValueError(text)


_TYPES: dict[str, Callable[[str], Any]] = {
    "baudrate": int,
    "bytesize": int,
    "parity": str.upper,
    "stopbits": float,
    "rtscts": _boolean,
    "xonxoff": _boolean,
    "timeout": float,
    "motion_timeout": float,
    "er_retries": int,
    "time_scale": float,
    "tool_length": float,
    "stiffness": float,
    "layout": str,
    "roll": str,
}
LINK_OPTIONS = ("timeout", "motion_timeout", "er_retries")
LINE_OPTIONS = ("baudrate", "bytesize", "parity", "stopbits", "rtscts", "xonxoff")
SIM_OPTIONS = (
    "roll",
    "time_scale",
    "layout",
    "tool_length",
    "stiffness",
    "controller",
    "faults",
    "config",
)


def register_backend(scheme: str, factory: Factory) -> None:
    """Make ``open_robot`` open URLs of ``scheme`` with ``factory(url, options)``."""
    _BACKENDS[scheme.lower()] = factory


def unregister_backend(scheme: str) -> None:
    """Forget a scheme added by :func:`register_backend` (no error when it is unknown)."""
    _BACKENDS.pop(scheme.lower(), None)


def backends() -> list[str]:
    """The registered URL schemes, sorted."""
    return sorted(_BACKENDS)


def open_robot(url: str, **options: Any) -> Robot:
    """Connect to the robot named by ``url`` (see the module documentation)."""
    parts = urlsplit(url)
    scheme = parts.scheme.lower()
    factory = _BACKENDS.get(scheme)
    if factory is None:
        raise BackendError(
            f"unknown robot URL scheme {scheme or url!r}",
            code="robot/scheme",
            hint="use movemaster:///dev/ttyUSB0, movemaster+sim:// or sim://",
        )
    merged: dict[str, Any] = {}
    for key, value in parse_qsl(parts.query, keep_blank_values=True):
        convert = _TYPES.get(key)
        if convert is None:
            raise BackendError(
                f"unknown option {key!r} in robot URL {url!r}",
                code="robot/option",
                hint="options: " + ", ".join(sorted(_TYPES)),
            )
        try:
            merged[key] = convert(value)
        except ValueError:
            want = " (a boolean: 1/0, true/false, yes/no, on/off)" if convert is _boolean else ""
            raise BackendError(
                f"option {key}={value!r} in robot URL {url!r} is not a valid value{want}",
                code="robot/option",
            ) from None
    merged.update(options)
    return factory(url, merged)


def _pick(options: Mapping[str, Any], names: tuple[str, ...]) -> dict[str, Any]:
    return {k: options[k] for k in names if k in options}


def _check(scheme: str, options: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
    extra = sorted(set(options) - set(allowed))
    if extra:
        raise BackendError(
            f"{scheme}:// does not take option{'s' if len(extra) > 1 else ''} {', '.join(extra)}",
            code="robot/option",
            hint="it takes: " + ", ".join(sorted(allowed)),
        )


def _settings(options: Mapping[str, Any]) -> LineSettings:
    settings = LineSettings(**_pick(options, LINE_OPTIONS))
    for name in ("rtscts", "xonxoff"):
        if not isinstance(getattr(settings, name), bool):
            raise BackendError(
                f"option {name} must be a boolean, got {getattr(settings, name)!r}",
                code="robot/option",
            )
    if isinstance(settings.baudrate, bool) or settings.baudrate not in BAUDRATES:
        raise BackendError(
            f"baudrate={settings.baudrate!r} is not a rate the RV-M1 offers",
            code="robot/option",
            hint="use one of " + ", ".join(map(str, BAUDRATES)) + " (9600 is the default)",
        )
    if (
        settings.bytesize not in (7, 8)
        or settings.parity not in ("N", "E", "O")
        or settings.stopbits not in (1, 2)
    ):
        raise BackendError(
            f"bad line settings {settings.bytesize}{settings.parity}{settings.stopbits:g}",
            code="robot/option",
            hint="the RV-M1 uses 7 or 8 data bits, parity N, E or O, 1 or 2 stop bits (7E2)",
        )
    return settings


def _controller(options: Mapping[str, Any]) -> Controller:
    existing = options.get("controller")
    if existing is not None:
        if not isinstance(existing, Controller):
            raise BackendError("option controller must be a Controller", code="robot/option")
        if "time_scale" in options:
            existing.config = replace(existing.config, time_scale=float(options["time_scale"]))
        return existing
    config: SimConfig = options.get("config") or SimConfig()
    if "time_scale" in options:
        config = replace(config, time_scale=float(options["time_scale"]))
    if "roll" in options:
        if options["roll"] not in ROLL_FRAMES:
            raise BackendError(
                f"option roll must be one of {', '.join(ROLL_FRAMES)}, got {options['roll']!r}",
                code="robot/option",
            )
        config = replace(config, roll_frame=options["roll"])
    if "tool_length" in options:
        config = replace(config, arm=config.arm.with_tool(float(options["tool_length"])))
    layout = options.get("layout")
    if isinstance(layout, str):
        layout = load_layout(layout)
    if layout is not None and not isinstance(layout, Layout):
        raise BackendError("option layout must be a Layout or a layout file", code="robot/option")
    faults: list[Fault] = list(options.get("faults") or [])
    return Controller(layout, config, faults)


def _sensor(controller: Controller, options: Mapping[str, Any]) -> SimulatedSensor:
    return SimulatedSensor(controller, stiffness=float(options.get("stiffness", 5.0)))


def _open_serial(url: str, options: dict[str, Any]) -> Robot:
    _check("movemaster", options, LINK_OPTIONS + LINE_OPTIONS)
    parts = urlsplit(url)
    port = unquote(parts.netloc + parts.path)
    if not port:
        raise BackendError(
            f"robot URL {url!r} names no serial port",
            code="robot/option",
            hint="movemaster:///dev/ttyUSB0",
        )
    settings = _settings(options)
    transport = SerialTransport(port, settings)
    link = Link(transport, settings=settings, **_pick(options, LINK_OPTIONS))
    return Robot(url, link, settings=settings)


def _open_pty_sim(url: str, options: dict[str, Any]) -> Robot:
    _check("movemaster+sim", options, LINK_OPTIONS + LINE_OPTIONS + SIM_OPTIONS)
    controller = _controller(options)
    server = PtyServer(controller).start()
    settings = _settings(options)
    try:
        transport = SerialTransport(server.path, settings)
    except BaseException:
        server.stop()
        raise
    link = Link(transport, settings=settings, **_pick(options, LINK_OPTIONS))
    return Robot(
        url,
        link,
        sensor=_sensor(controller, options),
        controller=controller,
        server=server,
        settings=settings,
    )


def _open_sim(url: str, options: dict[str, Any]) -> Robot:
    _check("sim", options, LINK_OPTIONS + SIM_OPTIONS)
    controller = _controller(options)
    link = Link(LoopTransport(controller), **_pick(options, LINK_OPTIONS))
    return Robot(url, link, sensor=_sensor(controller, options), controller=controller)


register_backend("movemaster", _open_serial)
register_backend("movemaster+sim", _open_pty_sim)
register_backend("sim", _open_sim)
