"""Closed loop on one wheel: a velocity step and a velocity ramp commanded in cyclic
synchronous velocity mode (CSV, the joint firmware's default mode 9), tracked by the joint
firmware's fixed-point PD servo driving the motor plant, and the figures that describe it.

What it is for: the issue-8 closed-loop check and its numbers (``tools/closed_loop.py``
prints them; ``tests/firmware/test_closed_loop.py`` holds the firmware to bounds).  The host
side is plain CANopen over a link of an :class:`~firmware_emu.robot.EmulatedRobot`: NMT start,
the CiA 402 enable sequence by SDO, then per cycle (the paper's Ts = 10 ms) SYNC and one
RPDO1 (controlword 000FH, target velocity).  In CSV mode the target is the demand with no ramp
of the drive's own; a new target takes effect at the first servo tick after the next SYNC.

The measured velocity is the plant's true motor-shaft speed in encoder counts/s, sampled
every ``sample_s`` of emulated time (not the firmware's own velocity estimate: this is what
the motor did).  Figures, each in counts/s or seconds:

* ``rise_s``: 10 % to 90 % of the step (the first crossing of each);
* ``overshoot_pct``: the peak above the final target, in % of the step;
* ``settle_s``: from the instant the new target takes effect (the first SYNC after its RPDO)
  until the speed stays within +-2 % of the target;
* ``steady_error``: the mean speed minus the target over the last ``steady_window_s``
  (a position loop: the DDA makes the mean exact, what is left is the servo's ripple);
* ``steady_ripple``: the standard deviation of the speed over that window;
* for the ramp, ``ramp_lag_max``: the largest shortfall of the speed behind the commanded
  ramp while it rises (the ramp shifted by the one-period command delay).
"""

from __future__ import annotations

import csv
import io
import math
import struct
from dataclasses import dataclass, field

import can

from bus import canopen as co

from .errors import EmulationError
from .robot import EmulatedRobot
from .robot_bench import _sdo_write, _write_gains
from .scheduler import PS_PER_S

__all__ = ["ClosedLoopResult", "run_closed_loop"]

KINDS = ("step", "ramp")


@dataclass
class ClosedLoopResult:
    kind: str
    link: str
    target: int  # counts/s
    effective_s: float  # the instant the first non-zero target took effect (a SYNC)
    samples: list[tuple[float, float, int]] = field(repr=False)  # (t s, speed, command)
    figures: dict = field(default_factory=dict)

    def csv(self) -> str:
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\n")
        w.writerow(["t_s", "speed_counts_s", "command_counts_s"])
        for t, v, c in self.samples:
            w.writerow([f"{t:.6f}", f"{v:.3f}", c])
        return out.getvalue()


def _figures(kind: str, samples, target: int, t_eff: float, ramp_s: float,
             steady_window_s: float) -> dict:
    ts = [s[0] for s in samples]
    vs = [s[1] for s in samples]
    after = [(t, v) for t, v in zip(ts, vs, strict=True) if t >= t_eff]
    sign = 1 if target >= 0 else -1
    a = abs(target)

    def first_cross(level):
        for t, v in after:
            if sign * v >= level:
                return t
        return None

    t10, t90 = first_cross(0.1 * a), first_cross(0.9 * a)
    peak = max(sign * v for _, v in after)
    t_end = ts[-1]
    window = [v for t, v in after if t >= t_end - steady_window_s]
    mean = sum(window) / len(window)
    ripple = math.sqrt(sum((v - mean) ** 2 for v in window) / len(window))
    settle = None
    for t, v in reversed(after):
        if abs(v - target) > 0.02 * a:
            settle = t - t_eff
            break
    figures = {
        "rise_s": None if t10 is None or t90 is None else t90 - t10,
        "overshoot_pct": max(0.0, (peak - a) / a * 100.0),
        "settle_s": 0.0 if settle is None else settle,
        "steady_error": mean - target,
        "steady_error_pct": (mean - target) / a * 100.0,
        "steady_ripple": ripple,
    }
    if kind == "ramp":
        lag = 0.0
        for t, v in after:
            tau = t - t_eff
            if tau > ramp_s:
                break
            lag = max(lag, sign * (target * min(1.0, tau / ramp_s)) - sign * v)
        figures["ramp_lag_max"] = lag
    return figures


def run_closed_loop(kind: str = "step", target: int = 20_000, *, ramp_s: float = 0.2,
                    duration_s: float = 0.6, link: str = "isa", node: int = 1,
                    period_s: float = 0.01, sample_s: float = 0.001,
                    steady_window_s: float = 0.2,
                    gains: tuple[int, int, int] | None = None) -> ClosedLoopResult:
    """Command ``target`` counts/s on joint ``node`` as a step (or a ramp over ``ramp_s``)
    after 50 ms at standstill; run ``duration_s`` after the command begins; the samples and
    the figures of :class:`ClosedLoopResult`.  ``gains`` (Kp, Kd, shift): the servo's gains
    written to 2001H-2003H before the drive is enabled (default: the firmware's)."""
    if kind not in KINDS:
        raise EmulationError(f"closed loop: kind {kind!r} must be one of {', '.join(KINDS)}")
    if not isinstance(target, int) or target == 0 or abs(target) > 100_000:
        raise EmulationError(f"closed loop: target {target!r} must be a non-zero integer "
                             "count rate within +-100000 counts/s")
    if not duration_s > steady_window_s > 0 or not 0 < sample_s <= period_s:
        raise EmulationError("closed loop: need duration_s > steady_window_s > 0 and "
                             "0 < sample_s <= period_s")
    if gains is not None and (
            len(gains) != 3 or any(isinstance(g, bool) or not isinstance(g, int) for g in gains)
            or not (0 <= gains[0] <= 32767 and 0 <= gains[1] <= 32767 and 0 <= gains[2] <= 15)):
        raise EmulationError(f"closed loop: gains {gains!r} must be three integers Kp, Kd "
                             "(0 .. 32767) and shift (0 .. 15)")
    if kind == "ramp" and not 0 < ramp_s < duration_s - steady_window_s:
        raise EmulationError("closed loop: the ramp must end before the steady window")
    robot = EmulatedRobot(links=[link], stepper_unit=False)
    try:
        bus = robot.bus(link)
        clock = robot.clock
        drive = {1: robot.plant.left, 2: robot.plant.right, 3: robot.plant.z}[node]
        enc = robot.plant.config.encoder
        per_rad = enc.lines_per_rev * enc.decoding / (2 * math.pi)
        robot.run_for(0.01)  # boot-up
        bus.send(co.encode_nmt(co.NmtCommand.START, node))
        _sdo_write(bus, clock, node, 0x2007, 0, 0, 2)  # no command time-out while enabling
        if gains is not None:
            _write_gains(bus, clock, node, gains)
        for cw in (0x06, 0x07, 0x0F):
            _sdo_write(bus, clock, node, 0x6040, 0, cw, 2)
        _sdo_write(bus, clock, node, 0x2007, 0, 50, 2)
        sched = robot.scheduler
        period_ps = round(period_s * PS_PER_S)
        sample_ps = round(sample_s * PS_PER_S)
        # whole periods from here on: the SYNC instants are exact multiples
        t_sync = -(-sched.now // period_ps) * period_ps
        still = 5  # periods at standstill before the command begins
        t_cmd = t_sync + still * period_ps
        t_stop = t_cmd + round(duration_s * PS_PER_S)
        samples: list[tuple[float, float, int]] = []
        command = 0
        t_eff = None
        next_sample = t_cmd
        while t_sync < t_stop:
            if sched.now < t_sync:
                sched.run_until(t_sync)
            k = (t_sync - t_cmd) // period_ps
            if k >= 0 and t_eff is None:
                t_eff = (t_sync + period_ps) / PS_PER_S  # the next SYNC makes it effective
            bus.send(co.encode_sync())
            if k < 0:
                v = 0
            elif kind == "step":
                v = target
            else:
                v = round(target * min(1.0, (k + 1) * period_s / ramp_s))
            bus.send(can.Message(arbitration_id=0x200 + node, is_extended_id=False,
                                 data=struct.pack("<Hi", 0x0F, v)))
            t_sync += period_ps
            while next_sample < min(t_sync, t_stop + 1):
                if sched.now < next_sample:
                    sched.run_until(next_sample)
                while bus.recv(0.0) is not None:  # the TPDOs and heartbeats: not needed
                    pass
                now = sched.now  # a link's I/O cycles may have moved past the sample time
                if next_sample >= t_cmd:
                    speed = drive.motor_speed_rad_s(now) * per_rad
                    samples.append(((now - t_cmd) / PS_PER_S, speed, command))
                next_sample += sample_ps
            command = v
        bus.shutdown()
    finally:
        robot.shutdown()
    t_eff_rel = t_eff - t_cmd / PS_PER_S
    figures = _figures(kind, samples, target, t_eff_rel, ramp_s, steady_window_s)
    return ClosedLoopResult(kind, link, target, t_eff_rel, samples, figures)
