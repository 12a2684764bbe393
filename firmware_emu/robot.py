"""The robot side in one object: three joint boards running the joint firmware, the arm's
stepper control unit, the plant, and the links the host opens as python-can buses.

::

    from firmware_emu.robot import EmulatedRobot
    robot = EmulatedRobot()          # nodes 1-3 (left wheel, right wheel, z screw), node 4 (arm)
    bus = robot.bus("isa")           # a python-can BusABC: the ISA interface card's driver
    robot.run_for(0.5)               # advance emulated time
    robot.now_s                      # emulated seconds
    robot.boards[1]                  # the JointBoard of node 1
    robot.clock                      # a hostpc.clock.Clock on emulated time (for host code)
    server = robot.serve("isa", interface="virtual", channel="robot")   # live mode

The configuration is ``firmware_emu/robot.toml`` (shipped defaults) with a TOML of your own and
keyword overrides on top.  The links are co-simulated: a bus's ``send`` enters the link at the
current emulated time and its ``recv(timeout)`` advances emulated time (DESIGN.md, "The bus").
Live mode (:meth:`EmulatedRobot.serve`, :mod:`firmware_emu.live`) runs the robot paced to the
wall clock in a background thread, bridged to a real python-can bus or to a pty per board.
Nothing here knows the host: host code sees only the buses and the clock.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import tomllib
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import can

from bus import framing
from bus.can_segment import CanNodeBase, CanSegment
from bus.emulated_can import frame_to_message, message_to_frame
from bus.isa import IsaLink
from bus.router import NodeRouterBus

from .board import JointBoard, load_board_config
from .board.config import BoardConfig
from .board.serial_host import serial_bus
from .errors import EmulationError
from .firmware import build_joint_firmware
from .firmware.can_link import host_can_bus
from .plant import RobotPlant, load_config
from .scheduler import PS_PER_S, Scheduler
from .stepper_unit import StepperUnit, StepperUnitConfig
from .tomlfile import read_toml

__all__ = ["EmulatedRobot", "RobotConfig", "RobotConfigError", "load_robot_config",
           "EmulatedClock", "JOINT_NODES", "STEPPER_NODE"]

DEFAULTS = Path(__file__).with_name("robot.toml")
#: Node IDs of the joint boards and which plant drive each one turns.
JOINT_NODES = {1: "left", 2: "right", 3: "z"}
STEPPER_NODE = 4
LINKS = ("isa", "can", "serial")


class RobotConfigError(EmulationError):
    def __init__(self, source: str, key: str, value, problem: str):
        self.source, self.key, self.value, self.problem = source, key, value, problem
        super().__init__(f"{source}: {key} = {value!r}: {problem}")


@dataclass(frozen=True)
class RobotConfig:
    links: tuple[str, ...] = ("isa",)
    stepper_unit: bool = True
    board_config: str = ""
    plant_config: str = ""
    isa_config: str = ""
    can_bitrate_kbit: int = 500
    #: the links the joint boards serve (their DIP switches); None: all of ``links``.  A subset
    #: lets the stepper unit (which has no serial port) sit on ISA while the boards are reached
    #: over their serial lines only: a board not serving ISA leaves its slot empty.
    board_links: tuple[str, ...] | None = None
    can_log: str = ""


def load_robot_config(path: str | Path | None = None, **overrides) -> RobotConfig:
    """The shipped ``robot.toml``, then ``path``, then ``overrides`` (keys of ``[robot]``)."""
    with DEFAULTS.open("rb") as f:
        data = dict(tomllib.load(f)["robot"])
    source = DEFAULTS.name
    if path is not None:
        source = str(path)
        user = read_toml(path, lambda p: RobotConfigError(source, "(file)", str(path), p))
        unknown = set(user) - {"robot"}
        if unknown:
            raise RobotConfigError(source, sorted(unknown)[0], user[sorted(unknown)[0]],
                                   "unknown section (known: robot)")
        data.update(user.get("robot", {}))
    data.update({k: v for k, v in overrides.items() if v is not None})
    fields = {f.name for f in dataclasses.fields(RobotConfig)}
    for key, value in data.items():
        if key not in fields:
            raise RobotConfigError(source, f"robot.{key}", value,
                                   f"unknown key (known: {', '.join(sorted(fields))})")
    links = data["links"]
    if isinstance(links, str):
        links = [links]
    if (not isinstance(links, (list, tuple)) or not links or len(set(links)) != len(links)
            or any(x not in LINKS for x in links)):
        raise RobotConfigError(source, "robot.links", links,
                               f"must be a non-empty list of distinct links from {LINKS}")
    if not isinstance(data["can_log"], str):
        raise RobotConfigError(source, "robot.can_log", data["can_log"],
                               "must be a file path (a string; \"\" for no log)")
    if data["can_log"] and "can" not in links:
        raise RobotConfigError(source, "robot.can_log", data["can_log"],
                               "a CAN log needs the CAN link (add \"can\" to robot.links)")
    if data["can_log"] and Path(data["can_log"]).suffix == "":
        raise RobotConfigError(source, "robot.can_log", data["can_log"],
                               "the file name needs a suffix naming the format (.log candump, "
                               ".asc, .blf, ...)")
    for key in ("board_config", "plant_config", "isa_config"):
        if not isinstance(data[key], str):
            raise RobotConfigError(source, f"robot.{key}", data[key], "must be a file path "
                                   "(a string; \"\" for the shipped defaults)")
    if type(data["stepper_unit"]) is not bool:
        raise RobotConfigError(source, "robot.stepper_unit", data["stepper_unit"],
                               "must be true or false")
    if data["can_bitrate_kbit"] not in (1000, 800, 500, 250, 125, 50, 20, 10):
        raise RobotConfigError(source, "robot.can_bitrate_kbit", data["can_bitrate_kbit"],
                               "must be a CiA 305 bit rate: 1000, 800, 500, 250, 125, 50, 20 "
                               "or 10")
    return RobotConfig(links=tuple(links), stepper_unit=data["stepper_unit"],
                       board_config=data["board_config"], plant_config=data["plant_config"],
                       isa_config=data["isa_config"],
                       can_bitrate_kbit=data["can_bitrate_kbit"],
                       board_links=(None if data.get("board_links") is None
                                    else tuple(data["board_links"])),
                       can_log=data["can_log"])


class EmulatedClock:
    """A ``hostpc.clock.Clock`` on the robot's emulated time: waiting runs the emulation."""

    def __init__(self, scheduler: Scheduler):
        self.scheduler = scheduler

    def now(self) -> float:
        return self.scheduler.now / PS_PER_S

    def sleep(self, seconds: float) -> None:
        # rounded up to whole ps: a float wait loop (``end - now()`` leaving a fraction of a
        # ps) must always make progress, never spin on a zero-length sleep
        if seconds > 0:
            self.scheduler.run_until(self.scheduler.now + max(1, math.ceil(seconds * PS_PER_S)))

    def sleep_until(self, t_s: float) -> None:
        target = round(t_s * PS_PER_S)
        if target > self.scheduler.now:
            self.scheduler.run_until(target)


class FramedPort:
    """The stepper unit's side of its ISA slot: the card sees a mailbox (``host_write``,
    ``host_read``, ``host_status``, ``on_board_write``, ``depth``), the unit sees frames.

    Bytes from the host go through the mailbox framing decoder (bus/PROTOCOL.md) to the unit
    at the instant of the write (the SYNC token is a SYNC); frames from the unit are encoded
    into the board-to-host FIFO at the instant the unit sends them.  The unit consumes at once,
    so the host-to-unit FIFO is always empty."""

    HOST_RX_AVAIL, HOST_TX_FULL, HOST_TX_HALF, HOST_TX_EMPTY = 0x01, 0x02, 0x04, 0x08

    def __init__(self, unit: StepperUnit, scheduler: Scheduler, depth: int = 64):
        self.unit = unit
        self.scheduler = scheduler
        self.depth = depth
        self.to_host: deque[int] = deque()
        self.decoder = framing.FrameDecoder()
        self.on_board_write = None
        self.dropped = 0

    def host_write(self, value: int, time_ps: int | None = None) -> bool:
        t = self.scheduler.now if time_ps is None else time_ps
        for frame in self.decoder.feed(bytes([value & 0xFF])):
            self.unit.receive(framing.frame_to_message(frame, t / PS_PER_S), t)
        return True

    def host_read(self) -> int:
        return self.to_host.popleft() if self.to_host else 0xFF

    def host_status(self) -> int:
        return (self.HOST_RX_AVAIL if self.to_host else 0) | self.HOST_TX_EMPTY

    def unit_transmit(self, msg: can.Message, time_ps: int) -> None:
        data = framing.encode_frame(framing.frame_from_message(msg))
        if len(self.to_host) + len(data) > self.depth:
            self.dropped += 1
            return
        self.to_host.extend(data)
        hook = self.on_board_write
        if hook is not None:
            for b in data:
                hook(b, time_ps)


class UnitCanNode(CanNodeBase):
    """The stepper unit's CAN controller on the segment (a behavioural one: a transmit queue,
    every received frame handed to the unit)."""

    def __init__(self, unit: StepperUnit, segment: CanSegment, bit_time_ps: int):
        self.unit = unit
        self.name = f"node{unit.config.node_id}"
        self.tx: deque = deque()
        self.port = segment.attach(self, self.name)
        self.port.set_online(segment.scheduler.now if hasattr(segment, "scheduler") else 0,
                             bit_time_ps)

    def unit_transmit(self, msg: can.Message, time_ps: int) -> None:
        self.tx.append(message_to_frame(msg))
        self.port.request(time_ps)

    def can_offer(self, sof_ps):
        return self.tx[0] if self.tx else None

    def can_transmitted(self, time_ps, frame):
        if self.tx:
            self.tx.popleft()
        if self.tx:
            self.port.request(time_ps)

    def can_received(self, time_ps, frame):
        self.unit.receive(frame_to_message(frame, time_ps), time_ps)

    def can_recovered(self, time_ps):
        if self.tx:
            self.port.request(time_ps)


class EmulatedRobot:
    """The robot side: ``boards`` (node ID -> JointBoard), ``stepper`` (node 4), ``plant``,
    ``scheduler``, and the links (:meth:`bus`)."""

    def __init__(self, config: RobotConfig | str | Path | None = None, **overrides):
        if isinstance(config, RobotConfig):
            cfg = dataclasses.replace(config, **{k: v for k, v in overrides.items()
                                                 if v is not None})
            if isinstance(cfg.links, str):
                cfg = dataclasses.replace(cfg, links=(cfg.links,))
        else:
            cfg = load_robot_config(config, **overrides)
        self.config = cfg
        self._live = None  # the LiveServer serving this robot (firmware_emu.live)
        self.scheduler = Scheduler()
        self.clock = EmulatedClock(self.scheduler)
        self.plant = RobotPlant(load_config(cfg.plant_config or None))
        board_cfg = load_board_config(cfg.board_config or None)
        self.segment = None
        if "can" in cfg.links:
            self.segment = CanSegment(self.scheduler, bitrate=cfg.can_bitrate_kbit * 1000,
                                      name="can0")
        self.boards: dict[int, JointBoard] = {}
        for node, drive_name in JOINT_NODES.items():
            bcfg = _with_dip(board_cfg, node, cfg)
            board = JointBoard(bcfg, self.scheduler, getattr(self.plant, drive_name),
                               name=f"node{node} {drive_name}", can_segment=self.segment)
            board.load_firmware(build_joint_firmware(bcfg))
            self.boards[node] = board
        self.stepper: StepperUnit | None = None
        self._stepper_links: list = []
        if cfg.stepper_unit:
            self.stepper = StepperUnit(self.scheduler, self.plant.arm, StepperUnitConfig(),
                                       transmit=self._stepper_transmit)
        self._buses: dict = {}
        self._isa: IsaLink | None = None
        if "isa" in cfg.links:
            slots = [self.boards[n].mailbox if "isa" in _board_links(cfg) else None
                     for n in JOINT_NODES]
            if self.stepper is not None:
                port = FramedPort(self.stepper, self.scheduler)
                self._stepper_links.append(port)
                slots.append(port)
            self._isa = IsaLink(self.scheduler, slots, cfg.isa_config or None)
        if self.segment is not None and self.stepper is not None:
            bit_ps = PS_PER_S // (cfg.can_bitrate_kbit * 1000)
            self._stepper_links.append(UnitCanNode(self.stepper, self.segment, bit_ps))
        self._can_logs: list = []
        if cfg.can_log:
            self.log_can(cfg.can_log)

    def log_can(self, path: str | Path, errors: bool = False):
        """Write every frame on the CAN segment to ``path`` with python-can's writer for its
        suffix (``.log`` candump, ``.asc``, ``.blf``, ...), stamped with emulated seconds
        (``errors``: error frames too); closed by :meth:`shutdown` (or the returned
        :class:`~bus.can_log.SegmentLogger`'s ``stop``).  ``robot.can_log`` in the config
        does this at construction."""
        if self.segment is None:
            raise RobotConfigError("EmulatedRobot.log_can", "path", str(path),
                                   "there is no CAN segment (robot.links has no \"can\")")
        from bus.can_log import SegmentLogger

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            logger = SegmentLogger(self.segment, path, errors=errors)
        except (ValueError, OSError) as exc:
            raise RobotConfigError("EmulatedRobot.log_can", "path", str(path), str(exc)) from None
        self._can_logs.append(logger)
        return logger

    def _stepper_transmit(self, msg: can.Message, time_ps: int) -> None:
        for link in self._stepper_links:
            link.unit_transmit(msg, time_ps)

    # --- the host's side of the links -------------------------------------------------------
    def bus(self, link: str = "isa", node: int | None = None) -> can.BusABC:
        """The host's python-can bus on ``link``: ``"isa"`` (the interface card's driver, to
        every node), ``"can"`` (a PC CAN adapter on the segment, every node) or ``"serial"``
        (joint board ``node``'s own serial line: one bus per board; with ``node=None`` the
        three lines behind a :class:`~bus.router.NodeRouterBus`).  The same object is returned
        for the same arguments."""
        if link not in LINKS:
            raise RobotConfigError("EmulatedRobot.bus", "link", link, f"must be one of {LINKS}")
        if link not in self.config.links:
            raise RobotConfigError("EmulatedRobot.bus", "link", link,
                                   f"the boards do not serve it (robot.links = "
                                   f"{list(self.config.links)})")
        key = (link, node)
        bus = self._buses.get(key)
        if bus is None:
            if link == "isa":
                bus = self._isa.bus()
            elif link == "can":
                bus = host_can_bus(list(self.boards.values()), self.segment, channel="can0")
            elif node is None:  # every board's line behind one router
                bus = NodeRouterBus({n: self.bus("serial", n) for n in self.boards},
                                    self.clock, channel="serial", wake_on_arrival=True)
            else:
                if node not in self.boards:
                    raise RobotConfigError("EmulatedRobot.bus", "node", node,
                                           f"the serial link is one line per joint board: "
                                           f"give node= one of {sorted(self.boards)}")
                bus = serial_bus(self.boards[node], channel=f"serial{node}")
                # A line's recv (and the router over the lines) returns a frame at the instant
                # it arrives, and the host may answer at once, on this line or another.  A
                # board the scheduler advanced in the same round must not be so far past that
                # instant that the answer's first byte (received 9.5 bit times after it
                # starts) is already behind it: a lookahead of 9 bit times keeps every board
                # within it (the frame's last byte took 10 bit times from the SBUF write that
                # announced it).
                self.scheduler.limit_slice(int(9 * bus.bit_time_ps))
            self._buses[key] = bus
        return bus

    # --- live mode -------------------------------------------------------------------------
    def serve(self, link: str | None = None, interface: str | None = "virtual",
              channel="robot", *, pty: bool = False, start: bool = True, **options):
        """Serve the robot live on ``link`` (default: the first of ``robot.links``): paced to
        the wall clock in a background thread and bridged to the python-can bus
        ``interface``/``channel`` (``interface=None, pty=True`` on the serial link: a pty per
        board).  Returns the running :class:`~firmware_emu.live.LiveServer` (a context
        manager; ``stop()`` ends it).  ``options``: ``timestamps``, ``max_step_s``,
        ``idle_wait_s``, ``lag_warn_s``, ``warmup_s``, ``max_spacing_s``,
        ``gil_switch_interval_s``, ``gc_freeze``, ``bus_kwargs`` (see :mod:`firmware_emu.live`)."""
        from .live import LiveServer

        server = LiveServer(self, link, interface, channel, pty=pty, **options)
        return server.start() if start else server

    def _check_not_live(self, what: str) -> None:
        live = self._live
        if live is not None and live.running and threading.current_thread() is not live._thread:
            raise EmulationError(f"{what}: the robot is served live (its thread runs the "
                                 "emulation); stop the server first, or use server.call(fn)")

    # --- time ----------------------------------------------------------------------------
    @property
    def now_s(self) -> float:
        return self.scheduler.now / PS_PER_S

    def run_for(self, seconds: float) -> None:
        self._check_not_live("run_for")
        if seconds < 0:
            raise EmulationError(f"run_for({seconds}): a duration cannot be negative")
        self.scheduler.run_until(self.scheduler.now + round(seconds * PS_PER_S))

    def run_until(self, t_s: float) -> None:
        self._check_not_live("run_until")
        target = round(t_s * PS_PER_S)
        if target < self.scheduler.now:
            raise EmulationError(f"run_until({t_s} s) is before now ({self.now_s} s)")
        self.scheduler.run_until(target)

    def shutdown(self) -> None:
        if self._live is not None:
            self._live.stop()
        for bus in self._buses.values():
            bus.shutdown()
        self._buses.clear()
        for logger in self._can_logs:
            logger.stop()
        self._can_logs.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.shutdown()


def _board_links(cfg: RobotConfig) -> tuple[str, ...]:
    if cfg.board_links is None:
        return tuple(cfg.links)
    links = (cfg.board_links,) if isinstance(cfg.board_links, str) else tuple(cfg.board_links)
    if not links or any(x not in cfg.links for x in links):
        raise RobotConfigError("EmulatedRobot", "board_links", cfg.board_links,
                               f"must be a non-empty subset of links {list(cfg.links)}")
    return links


def _with_dip(board_cfg: BoardConfig, node: int, cfg: RobotConfig) -> BoardConfig:
    from .board.devices import DipSwitches

    links = tuple(x for x in _board_links(cfg) if x in DipSwitches.LINK_BITS)
    dip = dataclasses.replace(board_cfg.dip, node_id=node, links=links,
                              bitrate_kbit=cfg.can_bitrate_kbit)
    return dataclasses.replace(board_cfg, dip=dip)
