"""The main controller of the paper: the period loop over the bus (issue 10, section 3).

What it is for: driving the robot's four CANopen nodes -- the joint boards 1 (left wheel),
2 (right wheel), 3 (z screw) and the arm's stepper control unit 4 -- through one task plan,
exactly as the paper's IBM-PC did over its bus: start-up, one SYNC-framed exchange every
period Ts, and a safe stop.  The mathematics of a period is :class:`hostpc.motion.
MotionController`'s; this module is the bus side around it.  It knows only ``hostpc`` and
``bus``: a python-can bus and a :class:`~hostpc.clock.Clock` are passed in (an emulated bus
with the emulation's clock, or a real one with a wall clock); it never imports
``firmware_emu``.

Start-up (:meth:`MainController.start_up`)
------------------------------------------
1. Every node's boot-up or heartbeat (the nodes may have booted before the master listened);
   identity checked against its EDS (``bus/joint.eds``, ``bus/stepper.eds``).
2. Configuration in pre-operational: joint boards' TPDO2 off (the loop needs only TPDO1's
   statusword and position; a decision that saves three frames a period, which matters on the
   serial lines and on CAN), command timeout 0x2007 = 0 while the drives are enabled one by one
   (else the first would time out while the others are being enabled), the servo gains
   2001H-2003H (``wheel_gains``, ``screw_gains``: the z screw needs lower ones); the stepper
   unit's four
   RPDOs event-driven (type 255: a set-point takes effect on reception, the timing
   :mod:`hostpc.motion` assumes for the arm), its axes' profile acceleration and deceleration.
3. NMT start, the SYNC producer at Ts, heartbeat consumers on every node, CiA 402 enable of
   the three joint drives and the five axes (statusword from the TPDOs), command timeout back
   to its configured value (RPDO1 is then sent every period).
4. The arm is brought to the plan's first joint targets (its home pose) by one coordinated
   set-point and the controller waits for "target reached" on every axis: the plan starts with
   the arm there (a decision: the unit powers up in its own start pose).

The period (:meth:`MainController.run`)
---------------------------------------
At t_k = t_0 + k Ts the SYNC goes out (the master's producer); the loop waits for TPDO1 of
every joint board and TPDO1-4 of the stepper unit (the positions latched at that SYNC), feeds
the encoder counts and step counters to :meth:`MotionController.step` with t = k Ts, and sends

* RPDO1 (controlword, target velocity in counts/s) to each joint board: it takes effect at the
  first servo tick after the next SYNC (``command_delay_periods`` = 1);
* the arm's set-point, when a step target changed: for every axis whose coordinated step rate
  changed by more than ``arm_velocity_tolerance``, its profile velocity 0x6081 by SDO (the
  mapping is static, it cannot go in a PDO; ``arm_coordinated_velocity = false`` leaves every
  axis at its maximum); then the five targets in RPDO1-3 and the set-point edge (controlword
  bit 4, bit 5 "change immediately") in RPDO3-4, then the same two RPDOs with bit 4 low, ready
  for the next edge.  The rates come from the step counters (an axis that lags is driven
  harder), never from the previous targets.

Between the period's exchange and the next SYNC the controller sleeps on its clock and then
reads what the links buffered (``idle_poll = false``; true polls the bus all along): the same
frames, read later, and an emulation then runs its boards in long slices.

Any fault ends the loop: an EMCY from any node, a heartbeat lost, a missing TPDO, a statusword
out of Operation enabled, an SDO abort or time-out, a bus error.  Then :meth:`safe_stop`:
target velocities 0 for two periods, the arm halted on its current positions, every drive and
axis disabled (each step tried, its failure recorded).  Nothing is ignored: every fault is in
:attr:`RunResult.faults` and the stop's own errors in :attr:`RunResult.stop_errors`.

``truth`` (optional): a callable ``truth(t_s) -> (BasePose, q_arm_rad)`` giving the true base
pose and arm joints at controller clock time ``t_s``, for the measures only (an emulation can
give it; on hardware it would be an external tracker).  Without it the measures use the
odometry and the step counters.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import can
import numpy as np

from bus.canopen import NmtState, State402

from .clock import Clock
from .kinematics import BasePose
from .manipulability import xz_condition_number
from .master import (
    Drive402,
    EmcyReceived,
    HeartbeatLost,
    Master,
    MasterError,
)
from .motion import MODE_NUMBERS, MotionController, PeriodResult

__all__ = ["LoopSettings", "MainController", "RunResult", "ControllerFault",
           "JOINT_NODES", "STEPPER_NODE", "ARM_AXES", "default_eds"]

#: CANopen node IDs of the joint boards and what each drives.
JOINT_NODES = {1: "left wheel", 2: "right wheel", 3: "z screw"}
Z_NODE = 3
STEPPER_NODE = 4
ARM_AXES = 5

#: Controlword of a drive in Operation enabled, and of a profile-position set-point edge
#: (bit 4 new set-point, bit 5 change immediately).
CW_ENABLED = 0x000F
CW_SETPOINT = 0x003F
CW_SETPOINT_LOW = 0x002F


def default_eds(name: str) -> Path:
    """Path of a shipped EDS file of ``bus`` (``"joint.eds"``, ``"stepper.eds"``)."""
    return Path(str(resources.files("bus").joinpath(name)))


class ControllerFault(MasterError):
    """A fault that ends the loop (the message says which node and what)."""


@dataclass(frozen=True)
class LoopSettings:
    """The ``[main_loop]`` section of ``defaults.toml`` (see there for the decisions)."""

    sdo_timeout_s: float = 0.05
    sdo_retries: int = 1
    boot_timeout_s: float = 1.0
    heartbeat_timeout_s: float = 0.35
    command_timeout_ms: int = 50
    tpdo_timeout_periods: float = 0.9
    wheel_gains: tuple[int, int, int] = (20, 480, 4)   # Kp, Kd, shift of nodes 1 and 2
    screw_gains: tuple[int, int, int] = (20, 480, 6)   # of node 3
    arm_accel_steps_s2: int = 40_000
    arm_max_velocity_steps_s: int = 1000
    arm_velocity_tolerance: float = 0.05
    arm_home_timeout_s: float = 30.0
    settle_s: float = 1.0
    stop_periods: int = 2
    idle_poll: bool = False
    arm_coordinated_velocity: bool = True

    def __post_init__(self):
        def bad(name, problem):
            raise ValueError(f"LoopSettings.{name} = {getattr(self, name)!r}: {problem}")

        for name in ("sdo_timeout_s", "boot_timeout_s", "heartbeat_timeout_s",
                     "tpdo_timeout_periods", "arm_home_timeout_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and v > 0):
                bad(name, "must be a finite number > 0")
        for name, lo, hi in (("sdo_retries", 0, 10), ("command_timeout_ms", 0, 65535),
                             ("arm_accel_steps_s2", 100, 10_000_000),
                             ("arm_max_velocity_steps_s", 1, 100_000), ("stop_periods", 1, 100)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                bad(name, f"must be an integer in {lo} .. {hi}")
        for name in ("wheel_gains", "screw_gains"):
            g = getattr(self, name)
            if (not isinstance(g, (tuple, list)) or len(g) != 3
                    or any(isinstance(x, bool) or not isinstance(x, int) for x in g)
                    or not (0 <= g[0] <= 32767 and 0 <= g[1] <= 32767 and 0 <= g[2] <= 15)):
                bad(name, "must be three integers Kp, Kd (0 .. 32767) and shift (0 .. 15)")
        for name in ("idle_poll", "arm_coordinated_velocity"):
            if not isinstance(getattr(self, name), bool):
                bad(name, "must be True or False")
        v = self.arm_velocity_tolerance
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < 1:
            bad("arm_velocity_tolerance", "must be a number in [0, 1)")
        v = self.settle_s
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                math.isfinite(v) and v >= 0):
            bad("settle_s", "must be a finite number >= 0")
        if self.tpdo_timeout_periods >= 1:
            bad("tpdo_timeout_periods", "must be < 1 (the TPDOs of a SYNC are due before the "
                "next SYNC)")


@dataclass
class RunResult:
    """What a run did.  ``status``: "completed" (the plan ran to its end and the settle time),
    "max_time" (stopped by ``max_time_s``), "fault" (a fault ended it; ``faults`` says which),
    "error" (start-up failed).  Times are controller clock seconds; ``t0_s`` the plan's start."""

    status: str = "error"
    faults: list[str] = field(default_factory=list)
    stop_errors: list[str] = field(default_factory=list)
    stopped_safely: bool = False
    t0_s: float | None = None
    plan_time_s: float = 0.0
    periods: int = 0
    late_periods: int = 0
    syncs_skipped: int = 0
    emcy: list[dict] = field(default_factory=list)
    servo_isr_worst_states: dict[int, int | None] = field(default_factory=dict)
    frames_tx: int = 0
    frames_rx: int = 0
    sdo_velocity_writes: int = 0
    arm_setpoints: int = 0
    correction_failures: int = 0
    saturated_periods: int = 0
    startup_s: float = 0.0


class MainController:
    """The paper's main controller on ``bus`` with ``clock`` (module notes).

    ``motion`` is the period core (plan, timeline and settings in it); ``loop`` the bus-side
    settings; ``joint_eds``/``stepper_eds`` the nodes' EDS files (default: the shipped ones).
    ``on_period(result, record)`` is called after each period with the
    :class:`~hostpc.motion.PeriodResult` and the flat record of the time series."""

    def __init__(self, bus: can.BusABC, clock: Clock, motion: MotionController,
                 loop: LoopSettings = LoopSettings(), *, joint_eds=None, stepper_eds=None,
                 truth: Callable[[float], tuple[BasePose, tuple[float, ...]]] | None = None,
                 on_period: Callable[[PeriodResult, dict], None] | None = None,
                 record_series: bool = True):
        self.motion = motion
        self.loop = loop
        self.clock = clock
        self.truth = truth
        self.on_period = on_period
        self.record_series = record_series
        self.series: list[dict] = []
        # rows of the series still to get their "cn", each with the joint targets it is of:
        # with no on_period to see each row at once, the C.N. is computed for all of them in
        # one vectorised call at the end of the run (about 2 us a row instead of 250; the same
        # numbers, element by element)
        self._cn_rows: list[tuple[dict, tuple[float, ...]]] = []
        self.master = Master(bus, clock, sdo_timeout_s=loop.sdo_timeout_s,
                             sdo_retries=loop.sdo_retries)
        self.joint_eds = joint_eds if joint_eds is not None else default_eds("joint.eds")
        self.stepper_eds = stepper_eds if stepper_eds is not None else default_eds(
            "stepper.eds")
        self.result = RunResult()
        self._drives: dict[tuple[int, int], Drive402] = {}
        self._velocity: list[int] = [loop.arm_max_velocity_steps_s] * ARM_AXES
        self._steps_sent: tuple[int, ...] | None = None
        self._faults_seen: list[str] = []
        self._started = False
        self.master.on_event(self._on_event)

    # -- events -------------------------------------------------------------------------------

    def _on_event(self, event) -> None:
        if isinstance(event, EmcyReceived):
            e = event.emcy
            self.result.emcy.append({"t_s": event.time_s, "node": event.node_id,
                                     "code": f"0x{e.code:04X}", "register": e.register,
                                     "text": str(e)})
            if not e.is_reset:
                self._faults_seen.append(f"node {event.node_id}: EMCY {e}")
        elif isinstance(event, HeartbeatLost):
            self._faults_seen.append(f"node {event.node_id}: heartbeat lost (none for "
                                     f"{event.timeout_s} s)")

    def _check(self) -> None:
        if self._faults_seen:
            raise ControllerFault("; ".join(self._faults_seen))

    # -- start-up -----------------------------------------------------------------------------

    def drive(self, node: int, axis: int = 1) -> Drive402:
        d = self._drives.get((node, axis))
        if d is None:
            d = self._drives[(node, axis)] = self.master.drive(
                node, axis, statusword_by="auto", step_timeout_s=0.2)
        return d

    def start_up(self) -> None:
        """Steps 1-4 of the module notes; raises :class:`MasterError` on any failure."""
        m, lp = self.master, self.loop
        t_start = self.clock.now()
        for node in JOINT_NODES:
            m.add_node(node, self.joint_eds)
        m.add_node(STEPPER_NODE, self.stepper_eds)
        nodes = [*JOINT_NODES, STEPPER_NODE]
        for node in nodes:   # a boot-up or a heartbeat: the node is alive
            if m.node(node).heartbeats == 0:
                m.wait_for(lambda n=node: m.node(n).heartbeats > 0, lp.boot_timeout_s,
                           what=f"node {node}: boot-up or heartbeat")
            m.verify_identity(node)
        for node in JOINT_NODES:
            tp2 = m.tpdo(node, 2)
            m.write(node, 0x1801, tp2.cob_id | 0x80000000, 1)
            tp2.valid = False
            m.write(node, 0x2007, 0)
            gains = lp.screw_gains if node == Z_NODE else lp.wheel_gains
            for index, value in zip((0x2001, 0x2002, 0x2003), gains, strict=True):
                m.write(node, index, value)
        m._reindex_tpdos()
        for n in range(1, 5):
            m.write(STEPPER_NODE, 0x1400 + n - 1, 255, 2)
            m.rpdo(STEPPER_NODE, n).transmission_type = 255
        for k in range(ARM_AXES):
            off = 0x800 * k
            m.write(STEPPER_NODE, 0x6083 + off, lp.arm_accel_steps_s2)
            m.write(STEPPER_NODE, 0x6084 + off, lp.arm_accel_steps_s2)
            m.write(STEPPER_NODE, 0x607F + off, lp.arm_max_velocity_steps_s)
            m.write(STEPPER_NODE, 0x6081 + off, lp.arm_max_velocity_steps_s)
        m.start(0)
        for node in nodes:
            m.wait_for_heartbeat(node, lp.boot_timeout_s, NmtState.OPERATIONAL)
            m.watch_heartbeat(node, lp.heartbeat_timeout_s)
        ts = self.motion.settings.period_s
        m.start_sync(ts)
        for node in JOINT_NODES:
            m.set_rpdo_values(node, 1, [0, 0])
            self.drive(node).enable()
        for k in range(1, ARM_AXES + 1):
            self.drive(STEPPER_NODE, k).enable()
        for node in JOINT_NODES:
            m.write(node, 0x2010, 0)    # the servo ISR worst case counts from here
        for node in JOINT_NODES:
            # RPDO1 to every board before each SDO: on a slow link (serial, ~10 ms an SDO) a
            # board whose timeout is armed must not wait for the others' writes
            self._keep_joints_alive()
            m.write(node, 0x2007, lp.command_timeout_ms)
        self._keep_joints_alive()
        self._started = True
        self._check()
        self._home_arm()
        self.result.startup_s = self.clock.now() - t_start

    def _keep_joints_alive(self) -> None:
        for node in JOINT_NODES:
            self.master.send_rpdo(node, 1, [CW_ENABLED, 0])

    def _stepper_positions(self) -> tuple[int, ...]:
        v = self.master.node(STEPPER_NODE).values
        return tuple(int(v[(0x6064 + 0x800 * k, 0)]) for k in range(ARM_AXES))

    def _stepper_statuswords(self) -> tuple[int, ...]:
        v = self.master.node(STEPPER_NODE).values
        return tuple(int(v.get((0x6041 + 0x800 * k, 0), 0)) for k in range(ARM_AXES))

    def _home_arm(self) -> None:
        """Bring the arm to the plan's first joint targets (module notes, step 4)."""
        lp = self.loop
        ts = self.motion.settings.period_s
        q0 = self.motion.trajectory.at(0.0).q_rad
        target = self.motion.arm.steps_for(q0)
        self._wait_period_tpdos(ts)
        start = self._stepper_positions()
        dist = [abs(b - a) for a, b in zip(start, target, strict=True)]
        longest = max(dist)
        if longest == 0:
            return
        move = max(longest / lp.arm_max_velocity_steps_s, ts)
        rates = [max(1, min(lp.arm_max_velocity_steps_s, math.ceil(d / move))) for d in dist]
        self._send_arm(target, rates)
        deadline = self.clock.now() + lp.arm_home_timeout_s
        while True:
            self._idle_until(self._next_sync_time())
            self._keep_joints_alive()
            self._wait_period_tpdos(ts)
            self._check()
            sw = self._stepper_statuswords()
            if self._stepper_positions() == tuple(target) and all(
                    w & 0x1400 == 0x0400 for w in sw):
                return
            if self.clock.now() > deadline:
                raise ControllerFault(f"the arm did not reach its home pose {list(target)} "
                                      f"(steps) within {lp.arm_home_timeout_s} s; it is at "
                                      f"{list(self._stepper_positions())}")

    def _next_sync_time(self) -> float:
        m = self.master
        return m._sync_next

    # -- the period ---------------------------------------------------------------------------

    def _idle_until(self, t: float) -> None:
        """Let time pass until ``t`` (the next SYNC), then send what is due and read what
        arrived meanwhile.  With ``idle_poll`` off the clock sleeps in one piece (the links
        buffer the few frames of an idle stretch: heartbeats), so an emulation runs its boards
        in long slices instead of one per driver poll; on, the master polls the bus all along."""
        if self.loop.idle_poll:
            self.master.sleep_until(t)
            return
        now = self.clock.now()
        if t > now:
            self.clock.sleep_until(t)
        self.master.poll()

    def _wait_period_tpdos(self, ts: float) -> None:
        m = self.master
        pdos = [m.tpdo(n, 1) for n in JOINT_NODES] + [m.tpdo(STEPPER_NODE, n)
                                                      for n in range(1, 5)]
        counts = [p.count for p in pdos]

        def fresh() -> bool:
            return all(p.count > c for p, c in zip(pdos, counts, strict=True))

        if not m.wait_for(fresh, self.loop.tpdo_timeout_periods * ts):
            late = [f"node {p.node_id} TPDO{p.number}" for p, c in
                    zip(pdos, counts, strict=True) if p.count <= c]
            raise ControllerFault(f"no {', '.join(late)} within "
                                  f"{self.loop.tpdo_timeout_periods * ts * 1e3:.3g} ms of the "
                                  "SYNC")

    def _send_arm(self, steps, rates) -> None:
        m, lp = self.master, self.loop
        tol = lp.arm_velocity_tolerance
        for k in range(ARM_AXES if lp.arm_coordinated_velocity else 0):
            if rates[k] < 1e-9:
                # no step to go: keep the velocity.  A profile velocity of 1 step/s here
                # would make the axis' next move start from a pulse a second away (the
                # unit re-plans a running move from its next pulse): found in the full run,
                # where an axis stood 2 s while its targets ran away from it
                continue
            r = max(1, min(lp.arm_max_velocity_steps_s, math.ceil(rates[k])))
            old = self._velocity[k]
            if r != old and abs(r - old) > tol * old:
                m.write(STEPPER_NODE, 0x6081 + 0x800 * k, r)
                self._velocity[k] = r
                self.result.sdo_velocity_writes += 1
        s = [int(v) for v in steps]
        m.send_rpdo(STEPPER_NODE, 1, s[0:2])
        m.send_rpdo(STEPPER_NODE, 2, s[2:4])
        m.send_rpdo(STEPPER_NODE, 3, [s[4], CW_SETPOINT, CW_SETPOINT])
        m.send_rpdo(STEPPER_NODE, 4, [CW_SETPOINT] * 3)
        m.send_rpdo(STEPPER_NODE, 3, [s[4], CW_SETPOINT_LOW, CW_SETPOINT_LOW])
        m.send_rpdo(STEPPER_NODE, 4, [CW_SETPOINT_LOW] * 3)
        self._steps_sent = tuple(s)
        self.result.arm_setpoints += 1

    def _check_states(self) -> None:
        m = self.master
        for node in JOINT_NODES:
            sw = m.node(node).values.get((0x6041, 0), 0)
            if sw & 0x6F != 0x27:
                raise ControllerFault(f"node {node} ({JOINT_NODES[node]}): statusword "
                                      f"0x{sw:04X}, not operation enabled")
        for k, sw in enumerate(self._stepper_statuswords(), start=1):
            if sw & 0x6F != 0x27:
                raise ControllerFault(f"node {STEPPER_NODE} axis {k}: statusword 0x{sw:04X}, "
                                      "not operation enabled")

    def _record(self, res: PeriodResult, t_clock: float, truth) -> dict:
        if self.on_period is None:
            row = res.row()
            row["cn"] = None  # (its column's place; _fill_cn sets it)
            self._cn_rows.append((row, res.arm.q_rad))
        else:
            row = res.row(self.motion.robot, self.motion.trajectory.plan.settings.cn_measure)
        row["mode"] = MODE_NUMBERS[res.reference.mode]
        row["clock_s"] = t_clock
        if truth is not None:
            b, _q = truth
            row.update(true_x_m=b.x_m, true_y_m=b.y_m, true_heading_rad=b.heading_rad,
                       true_z_m=b.z_m)
        e = res.errors
        row.update(mobile_err_m=math.hypot(*e.mobile_m), task_err_m=math.hypot(*e.task_m),
                   pen_err_m=math.hypot(*e.mobile_task_m),
                   pen_path_dist_m=e.pen_path_distance_m,
                   arm_corrected=int(res.arm.corrected), arm_ok=int(res.arm.ok),
                   saturated=int(res.wheels.saturated))
        for k, s in enumerate(res.arm.steps, start=1):
            row[f"arm{k}_target_steps"] = s
        for k, s in enumerate(self._stepper_positions(), start=1):
            row[f"arm{k}_steps"] = s
        if truth is not None and truth[1] is not None:
            spr = self.motion.stepper.steps_per_rad
            for k, q in enumerate(truth[1], start=1):
                row[f"arm{k}_true_steps"] = round(float(q) * float(spr[k - 1]), 3)
        return row

    def run(self, max_time_s: float | None = None,
            progress: Callable[[float, float], None] | None = None) -> RunResult:
        """Start up, run the plan (to its end + ``settle_s``, or ``max_time_s`` of plan time),
        stop safely; return the :class:`RunResult` (never raises for a bus or node fault)."""
        r = self.result
        try:
            self.start_up()
        except MasterError as exc:
            r.status = "error"
            r.faults.append(f"start-up: {exc}")
            self.safe_stop()
            self._finish()
            return r
        try:
            r.status = self._loop(max_time_s, progress)
        except MasterError as exc:
            r.status = "fault"
            r.faults.append(str(exc))
        finally:
            self._fill_cn()
        self.safe_stop()
        self._finish()
        return r

    def _fill_cn(self) -> None:
        """Give the recorded rows their C.N. (the arm's joint targets in force, as
        :meth:`PeriodResult.row` computes it)."""
        if not self._cn_rows:
            return
        mc = self.motion
        qs = np.array([q for _row, q in self._cn_rows], dtype=float)
        cns = np.atleast_1d(xz_condition_number(mc.robot, qs,
                                                mc.trajectory.plan.settings.cn_measure))
        for (row, _q), cn in zip(self._cn_rows, cns.tolist(), strict=True):
            row["cn"] = cn
        self._cn_rows = []

    def _loop(self, max_time_s, progress) -> str:
        m, mc, r = self.master, self.motion, self.result
        ts = mc.settings.period_s
        end = mc.end_s + self.loop.settle_s
        if max_time_s is not None:
            end = min(end, float(max_time_s))
        t0 = self._next_sync_time()
        r.t0_s = t0
        m.sleep_until(t0)
        self._wait_period_tpdos(ts)
        v = lambda n: m.node(n).values[(0x6064, 0)]  # noqa: E731
        mc.start(v(1), v(2), v(3))
        skipped0 = m.stats.syncs_skipped
        k = 0
        while True:
            t_plan = k * ts
            if k:
                self._idle_until(t0 + t_plan)
                self._wait_period_tpdos(ts)
            self._check()
            self._check_states()
            truth = self.truth(t0 + t_plan) if self.truth is not None else None
            res = mc.step(t_plan, v(1), v(2), v(3), self._stepper_positions(),
                          true_base=truth[0] if truth else None,
                          true_arm_q_rad=truth[1] if truth else None)
            w = res.wheels
            m.send_rpdo(1, 1, [CW_ENABLED, w.left_counts_s])
            m.send_rpdo(2, 1, [CW_ENABLED, w.right_counts_s])
            m.send_rpdo(3, 1, [CW_ENABLED, w.screw_counts_s])
            arm = res.arm
            if arm.changed or self._steps_sent != arm.steps:
                self._send_arm(arm.steps, arm.step_rates_steps_s)
            if not arm.ok:
                r.correction_failures += 1
            if w.saturated:
                r.saturated_periods += 1
            if self.clock.now() > t0 + t_plan + ts:
                r.late_periods += 1
            if self.record_series or self.on_period is not None:
                row = self._record(res, t0 + t_plan, truth)
                if self.record_series:
                    self.series.append(row)
                if self.on_period is not None:
                    self.on_period(res, row)
            r.periods = k + 1
            r.plan_time_s = t_plan
            if progress is not None:
                progress(t_plan, end)
            r.syncs_skipped = m.stats.syncs_skipped - skipped0
            k += 1
            if k * ts > end + 1e-9:
                break
        return "completed" if end >= mc.end_s + self.loop.settle_s - 1e-9 else "max_time"

    # -- the stop -----------------------------------------------------------------------------

    def _try(self, what: str, fn, *args) -> bool:
        try:
            fn(*args)
            return True
        except MasterError as exc:
            self.result.stop_errors.append(f"{what}: {exc}")
            return False

    def safe_stop(self) -> None:
        """Targets 0, the arm halted, every drive and axis disabled (module notes).  The
        commands go by PDO to every node at once (a node that does not answer must not hold
        up the others: the joint boards' command timeout is 50 ms), then the statuswords are
        checked in the TPDOs; a node or axis not seen disabled is disabled by SDO.  Each step
        is tried on its own; failures go to ``stop_errors``."""
        m, r = self.master, self.result
        ts = self.motion.settings.period_s
        if self._started:
            self._try(f"node {STEPPER_NODE} halt", self._send_stepper_controlwords, 0x010F)
            for _ in range(self.loop.stop_periods):
                for node in JOINT_NODES:
                    self._try(f"node {node} target 0", m.send_rpdo, node, 1, [CW_ENABLED, 0])
                self._try("wait", self._next_period, ts)
            for node in JOINT_NODES:      # disable voltage, applied at the next SYNC
                self._try(f"node {node} disable", m.send_rpdo, node, 1, [0x0000, 0])
            self._try(f"node {STEPPER_NODE} disable", self._send_stepper_controlwords, 0x0000)
            for _ in range(3):
                self._try("wait", self._next_period, ts)
                if not self._not_disabled():
                    break
        todo = self._not_disabled() if self._started else [
            key for key in self._drives]
        for node, axis in todo:
            if (node, axis) not in self._drives and not self._started:
                continue
            what = f"node {node}" + (f" axis {axis}" if node == STEPPER_NODE else "")
            self._try(f"{what} disable", self._disable, self.drive(node, axis))
        m.stop_sync()
        r.stopped_safely = not r.stop_errors

    def _next_period(self, ts: float) -> None:
        self.master.sleep_until(self._next_sync_time() + 0.5 * ts)

    def _send_stepper_controlwords(self, cw: int) -> None:
        m = self.master
        values = m.rpdo(STEPPER_NODE, 3).values
        m.send_rpdo(STEPPER_NODE, 3, [values[0], cw, cw])
        m.send_rpdo(STEPPER_NODE, 4, [cw] * 3)

    def _not_disabled(self) -> list[tuple[int, int]]:
        """(node, axis) whose last statusword (TPDO) is neither switch on disabled nor fault."""
        m = self.master
        out = []
        for node in JOINT_NODES:
            sw = m.node(node).values.get((0x6041, 0), 0)
            if sw & 0x4F not in (0x40, 0x08):
                out.append((node, 1))
        for k, sw in enumerate(self._stepper_statuswords(), start=1):
            if sw & 0x4F not in (0x40, 0x08):
                out.append((STEPPER_NODE, k))
        return out

    @staticmethod
    def _disable(drive: Drive402) -> None:
        st = drive.disable()
        if st not in (State402.SWITCH_ON_DISABLED, State402.FAULT):
            raise ControllerFault(f"{drive!r} left {st.label}")

    def _finish(self) -> None:
        m, r = self.master, self.result
        for node in JOINT_NODES:
            try:
                r.servo_isr_worst_states[node] = int(m.read(node, 0x2010))
            except MasterError as exc:
                r.servo_isr_worst_states[node] = None
                r.stop_errors.append(f"node {node} 0x2010: {exc}")
        for f in self._faults_seen:
            if f not in r.faults and r.status in ("fault", "error"):
                r.faults.append(f)
        r.frames_tx = m.stats.frames_tx
        r.frames_rx = m.stats.frames_rx
