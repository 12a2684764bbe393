"""One run of the paper's experiment: build the emulated robot, the master and the main
controller from configuration, run the task, write the run folder.

The run folder (``RunOptions.out``)::

    summary.json      the measures (experiment.report.build_summary; keys in its docstring)
    timeseries.csv    one row per period: commanded and measured base pose, true pose, wheel and
                      screw velocities, commanded and drawn pen position, C.N., errors
    *.png             Fig. 5, Fig. 6, Figs. 7-8, the drawn pen path, error against C.N.
    can.log           with link "can": every frame on the CAN segment (candump format)
    plant_disturbance.toml   when a wheel-friction disturbance is set: the plant overrides used

Two runs with the same options give a byte-identical ``summary.json`` apart from the wall-time
fields (:data:`experiment.report.WALL_TIME_KEYS`): everything emulated is deterministic.

Links (a decision for ``serial``): the joint boards serve the link chosen; the stepper unit has
no serial port (issue 10, section 1: "ISA slot 4 and the CAN segment"), so with ``serial`` the
host reaches nodes 1-3 over their serial lines only (``EmulatedRobot(board_links=["serial"])``:
their ISA slots stay empty) and node 4 over the ISA card, one router bus; and Ts defaults to
:data:`SERIAL_PERIOD_S` there.

Disturbances (off by default):

* ``wheel_friction``: a factor on the wheels' rolling resistance (plant ``[wheel]
  rolling_resistance_coeff``, both wheels: the plant has one wheel section);
* ``slip``: a longitudinal slip ratio s of both wheels: the floor moves the base by (1 - s) of
  what the wheels roll, so the odometry (which sees the encoders) over-estimates the travel.
  The plant has no slip model; the run scales its body's effective rolling radius
  (``plant.base.body.wheel_radius_m``) by (1 - s) before the start -- a hook from outside
  ``firmware_emu``, which a slip model in the plant should replace.

``seed``: nothing in the emulation draws random numbers at present (the disturbances are
constant); the seed is recorded in the summary so that a disturbance that does draw can use it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from hostpc.config import ConfigError, load_config
from hostpc.controller import JOINT_NODES, STEPPER_NODE, MainController, RunResult
from hostpc.distribution import PlanningError
from hostpc.kinematics import BasePose
from hostpc.motion import MotionController
from hostpc.planner import plan_from_config

LINKS = ("isa", "can", "serial")
#: Ts on the serial link unless chosen: a 10 ms period does not fit a 46875 Bd line (the
#: host's SYNC and RPDO1 take 6.8 ms of it, the TPDO1 answer comes 7 ms after the SYNC's
#: start, so the next SYNC slips and the TPDO misses its deadline); 20 ms does.
SERIAL_PERIOD_S = 0.02
PS_PER_S = 1_000_000_000_000


class ExperimentError(ValueError):
    """A bad option or configuration value for a run (the message names it)."""


@dataclass(frozen=True)
class RunOptions:
    """What to run.  ``None`` leaves the configuration's value (``hostpc/defaults.toml``).

    ``max_time_s`` counts emulated seconds of the task, from the plan's start (after the
    start-up: boot, configuration, enable, the arm's move to its home pose); without it the run
    lasts the plan plus ``main_loop.settle_s``.  ``gains`` are k_x (1/s), k_y (1/m^2), k_phi
    (1/s), k_z (1/s) of :mod:`hostpc.motion`'s tracking law; ``ts_s`` the period Ts."""

    link: str = "isa"
    cn_star: float | None = None
    ts_s: float | None = None
    gains: tuple[float, float, float, float] | None = None   # k_x, k_y, k_phi, k_z
    seed: int = 0
    wheel_friction: float = 1.0
    slip: float = 0.0
    correction: bool = True
    max_time_s: float | None = None
    out: Path | None = None
    config: Path | None = None
    overrides: dict = field(default_factory=dict)
    progress: bool = False
    plots: bool = True

    def check(self) -> None:
        def bad(name, value, problem):
            raise ExperimentError(f"{name} = {value!r}: {problem}")

        def number(name, v):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                bad(name, v, "must be a finite number")

        if self.link not in LINKS:
            bad("link", self.link, f"must be one of {', '.join(LINKS)}")
        if self.cn_star is not None:
            number("cn_star", self.cn_star)
        if self.ts_s is not None:
            number("ts", self.ts_s)
        if self.gains is not None:
            if len(self.gains) != 4:
                bad("gains", self.gains, "needs four values: k_x, k_y, k_phi, k_z")
            for g in self.gains:
                number("gains", g)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            bad("seed", self.seed, "must be an integer >= 0")
        number("wheel_friction", self.wheel_friction)
        if not 0 <= self.wheel_friction <= 50:
            bad("wheel_friction", self.wheel_friction, "must be a factor in 0 .. 50")
        number("slip", self.slip)
        if not 0 <= self.slip < 0.5:
            bad("slip", self.slip, "must be a slip ratio in [0, 0.5)")
        if self.max_time_s is not None:
            number("max_time", self.max_time_s)
            if not self.max_time_s > 0:
                bad("max_time", self.max_time_s, "must be > 0 (emulated seconds of the task)")

    def config_overrides(self) -> dict:
        out = dict(self.overrides)
        if self.cn_star is not None:
            out["distribution.cn_star"] = self.cn_star
        if self.ts_s is not None:
            out["controller.period_s"] = self.ts_s
        elif self.link == "serial" and "controller.period_s" not in out:
            out["controller.period_s"] = SERIAL_PERIOD_S
        if self.gains is not None:
            for key, g in zip(("gain_along_per_s", "gain_lateral_per_m2", "gain_heading_per_s",
                               "gain_z_per_s"), self.gains, strict=True):
                out[f"controller.{key}"] = g
        if not self.correction:
            out["controller.correction"] = False
        return out


@dataclass
class RunOutcome:
    out_dir: Path
    summary: dict
    result: RunResult
    controller: MainController


def _out_dir(opts: RunOptions) -> Path:
    if opts.out is not None:
        return Path(opts.out)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    base = Path("runs") / stamp
    out, n = base, 1
    while out.exists():
        n += 1
        out = base.with_name(f"{stamp}-{n}")
    return out


class _FrameCounter:
    """Frames per link as the host's bus sees them (the master's on_frame callback)."""

    def __init__(self, link: str):
        self.link = link
        self.counts: dict[str, dict[str, int]] = {}

    def _links_of(self, msg, direction: str) -> list[tuple[str, int]]:
        if self.link != "serial":
            return [(self.link, 1)]
        cob = msg.arbitration_id
        node = cob & 0x7F
        if direction == "tx" and (cob < 0x180 or node == 0):   # NMT, SYNC: every line
            return [("serial", len(JOINT_NODES)), ("isa", 1)]
        return [("isa", 1)] if node == STEPPER_NODE else [("serial", 1)]

    def __call__(self, msg, direction: str, _t: float) -> None:
        for link, n in self._links_of(msg, direction):
            c = self.counts.setdefault(link, {"tx": 0, "rx": 0})
            c[direction] += n


def build_robot(opts: RunOptions, out_dir: Path):
    """The emulated robot for ``opts`` (imports firmware_emu: the composition root's job)."""
    from firmware_emu.plant import default_config
    from firmware_emu.robot import EmulatedRobot

    plant_config = ""
    if opts.wheel_friction != 1.0:
        c = default_config().wheel.rolling_resistance_coeff * opts.wheel_friction
        path = out_dir / "plant_disturbance.toml"
        path.write_text("# wheel-friction disturbance of this run (tools/run_emulation.py)\n"
                        f"[wheel]\nrolling_resistance_coeff = {c!r}\n", encoding="utf-8")
        plant_config = str(path)
    links = {"isa": ["isa"], "can": ["can"], "serial": ["serial", "isa"]}[opts.link]
    # with serial the boards serve only their lines (the unit alone in ISA slot 4)
    board_links = ["serial"] if opts.link == "serial" else None
    robot = EmulatedRobot(links=links, plant_config=plant_config, board_links=board_links)
    if opts.slip:
        body = robot.plant.base.body
        body.wheel_radius_m = body.wheel_radius_m * (1.0 - opts.slip)
    return robot


def host_bus(robot, link: str):
    if link != "serial":
        return robot.bus(link)
    from bus.router import NodeRouterBus

    lines = {n: robot.bus("serial", n) for n in JOINT_NODES}
    lines[STEPPER_NODE] = robot.bus("isa")
    return NodeRouterBus(lines, robot.clock, channel="serial+isa")


def truth_of(robot, start: BasePose):
    """``truth(t_s)``: the plant's base pose (in the host's world frame, whose origin is the
    configured start pose) and arm joint angles at emulated time ``t_s``."""
    from firmware_emu.plant import PlantError

    plant = robot.plant
    p0 = plant.base.pose(robot.scheduler.now)
    x0, y0, h0 = p0.x_m, p0.y_m, p0.heading_rad
    z0 = plant.z.position_m(robot.scheduler.now)
    rot = start.heading_rad - h0
    c, s = math.cos(rot), math.sin(rot)

    def truth(t_s: float):
        t_ps = round(t_s * PS_PER_S)
        p = plant.base.pose(t_ps)
        dx, dy = p.x_m - x0, p.y_m - y0
        pose = BasePose(start.x_m + c * dx - s * dy, start.y_m + s * dx + c * dy,
                        start.heading_rad + (p.heading_rad - h0),
                        start.z_m + plant.z.position_m(t_ps) - z0)
        try:
            q = plant.arm.angles_rad(t_ps)
        except PlantError:
            # the unit has re-planned a joint from a pulse after t_ps (a set-point's "next
            # pulse"): the plant no longer answers for t_ps.  Without lost steps the joints
            # are where the step counters say (the TPDO's values, sampled at the SYNC):
            # the controller uses those (None).
            q = None
        return pose, q

    return truth


@dataclass
class Setup:
    """Everything a run is made of, built by :func:`prepare` (tests use the pieces)."""

    opts: RunOptions
    out_dir: Path
    cfg: object
    plan: object
    timeline: object
    robot: object
    bus: object
    motion: MotionController
    controller: MainController
    frames: _FrameCounter
    can_logger: object = None


def prepare(opts: RunOptions, out_dir: Path | None = None, wrap_bus=None) -> Setup:
    """Check the options, plan the task, build the robot, the host's bus (``wrap_bus(bus)``
    may wrap it) and the main controller.  Raises :class:`ExperimentError` for a bad option or
    configuration value, or a task that cannot be planned."""
    opts.check()
    try:
        cfg = load_config(opts.config, opts.config_overrides())
        plan, timeline = plan_from_config(cfg)
        loop = cfg.main_loop()
    except ConfigError as exc:
        raise ExperimentError(str(exc)) from None
    except PlanningError as exc:
        raise ExperimentError(f"the task cannot be planned: {exc}") from None
    out_dir = out_dir if out_dir is not None else _out_dir(opts)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExperimentError(f"out = {str(out_dir)!r}: cannot create the folder "
                              f"({exc.strerror})") from None
    robot = build_robot(opts, out_dir)
    can_logger = None
    if opts.link == "can":
        from bus.can_log import log_segment

        can_logger = log_segment(robot.segment, out_dir / "can.log")
    bus = host_bus(robot, opts.link)
    if wrap_bus is not None:
        bus = wrap_bus(bus)
    motion = MotionController(plan, timeline, cfg.robot(), cfg.base(), cfg.stepper(),
                              cfg.controller())
    truth = truth_of(robot, plan.prepositioning.start)
    ctl = MainController(bus, robot.clock, motion, loop, truth=truth)
    frames = _FrameCounter(opts.link)
    ctl.master.on_frame(frames)
    return Setup(opts, out_dir, cfg, plan, timeline, robot, bus, motion, ctl, frames,
                 can_logger)


def run_experiment(opts: RunOptions, setup: Setup | None = None) -> RunOutcome:
    """Run the experiment for ``opts`` (or the pieces ``setup`` made by :func:`prepare`) and
    write its folder; raises :class:`ExperimentError` for a bad option or configuration value,
    or a task that cannot be planned."""
    from .report import build_summary, write_outputs

    wall0, cpu0 = time.perf_counter(), time.process_time()
    if setup is None:
        setup = prepare(opts)
    opts = setup.opts
    robot, motion, ctl, frames = setup.robot, setup.motion, setup.controller, setup.frames
    loop = ctl.loop
    bar = None
    progress = None
    if opts.progress:
        from tqdm import tqdm

        total = motion.end_s + loop.settle_s
        if opts.max_time_s is not None:
            total = min(total, opts.max_time_s)
        bar = tqdm(total=round(total, 2), unit="s", desc="emulated", dynamic_ncols=True,
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s "
                              "[{elapsed}<{remaining}]")

        def progress(t: float, _end: float) -> None:
            bar.update(round(t, 2) - bar.n)

    try:
        result = ctl.run(opts.max_time_s, progress)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    if setup.can_logger is not None:
        setup.can_logger.stop()
        frames.counts.setdefault("can", {"tx": 0, "rx": 0})["segment"] = \
            setup.can_logger.frames
    boards = {}
    for node, board in robot.boards.items():
        cpu_ = board.chip.cpu
        boards[str(node)] = {
            "instructions": int(cpu_.instructions),
            "states": int(board.chip.states),
            "idle_skipped_instructions": int(cpu_.skipped_instructions),
            "idle_skipped_states": int(cpu_.skipped_states),
            "servo_isr_worst_states": result.servo_isr_worst_states.get(node),
        }
    summary = build_summary(opts, setup.cfg, setup.plan, setup.timeline, motion, ctl, result,
                            emulated_s=robot.now_s, wall_s=wall, cpu_s=cpu, boards=boards,
                            frames=frames.counts)
    write_outputs(setup.out_dir, summary, ctl, setup.plan, motion, plots=opts.plots)
    setup.bus.shutdown()
    robot.shutdown()
    return RunOutcome(setup.out_dir, summary, result, ctl)
