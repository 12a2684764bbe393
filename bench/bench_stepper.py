"""Cost of the stepper control unit and of the host's CANopen master, in wall time.

Prints figures; asserts nothing.  Scenarios:

- unit-cycle: the unit alone (frames handed to it directly), operational, all five axes
  streaming set-points: every 10 ms a SYNC, the four RPDOs, the four TPDOs back; a new
  change-immediately set-point per axis every 20 ms (bit 4 toggling), the axes moving all the
  time.  Reports emulated seconds per wall second and wall microseconds per 10 ms cycle.
- master-cycle: the same traffic produced by ``hostpc.master.Master`` over the test suite's
  co-simulated bus (``tests/cosim.py``): the master's SYNC producer, TPDO reception and
  RPDO transmission included.
- ramp: planning one 2000-step move from rest (cold and warm interval cache).
- sdo: SDO round trips (expedited upload) through the master, wall microseconds each.

Run:  .venv/bin/python bench/bench_stepper.py [--seconds S]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import can

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from bus import canopen as co  # noqa: E402
from firmware_emu.plant import RobotPlant  # noqa: E402
from firmware_emu.scheduler import Scheduler  # noqa: E402
from firmware_emu.stepper_ramp import RampParams, interval_ps, move_from_rest  # noqa: E402
from firmware_emu.stepper_unit import DEFAULT_EDS, StepperUnit  # noqa: E402
from tools.cliargs import positive_float  # noqa: E402

MS = 1_000_000_000
NODE = 4


def _msg(cob, data=b""):
    return can.Message(arbitration_id=cob, data=bytes(data), is_extended_id=False)


def _targets(cycle: int) -> list[int]:
    # a slow sweep on every axis (within reach at 1000 steps/s), home-offset coordinates
    base = [0, 3000, -2000, 0, 0]
    return [b + (cycle * 7 + 150 * k) % 600 - 300 for k, b in enumerate(base)]


def unit_cycle(seconds: float) -> tuple[float, float, int]:
    sched = Scheduler()
    unit = StepperUnit(sched, RobotPlant().arm)
    out = []
    unit.transmit = lambda m, t: out.append(m)
    sched.run_until(10 * MS)

    def feed(cob, data=b""):
        unit.receive(_msg(cob, data), sched.now)

    feed(0, b"\x01\x04")
    for k in range(5):
        for w in (6, 7, 15):
            req = co.encode_sdo_request(co.download_request(0x6040 + 0x800 * k, 0,
                                                            w.to_bytes(2, "little")), NODE)
            unit.receive(req, sched.now)
    sched.run_until(20 * MS)
    cycles = int(seconds * 100)
    t0 = time.perf_counter()
    for c in range(cycles):
        tg = _targets(c // 2)
        bit4 = 0x10 if c % 2 == 0 else 0
        cw = 0x2F | bit4
        feed(0x204, b"".join(v.to_bytes(4, "little", signed=True) for v in tg[:2]))
        feed(0x304, b"".join(v.to_bytes(4, "little", signed=True) for v in tg[2:4]))
        feed(0x404, tg[4].to_bytes(4, "little", signed=True) + bytes((cw, 0, cw, 0)))
        feed(0x504, bytes((cw, 0, cw, 0, cw, 0)))
        feed(0x80)
        sched.run_until(sched.now + 10 * MS)
    wall = time.perf_counter() - t0
    return cycles / 100 / wall, wall / cycles * 1e6, len(out)


def master_cycle(seconds: float) -> tuple[float, float]:
    from hostpc.master import Master
    from tests.cosim import CoSimBus, SchedClock

    sched = Scheduler()
    bus = CoSimBus(sched)
    unit = StepperUnit(sched, RobotPlant().arm)
    bus.attach(unit)
    master = Master(bus, SchedClock(sched))
    master.add_node(NODE, DEFAULT_EDS)
    master.wait_for_bootup(NODE, 0.1)
    master.start(NODE)
    master.start_sync(0.01)
    for k in range(1, 6):
        master.drive(NODE, axis=k).enable()
    cycles = int(seconds * 100)
    t0 = time.perf_counter()
    t_next = master.clock.now()
    for c in range(cycles):
        t_next += 0.01
        master.sleep_until(t_next - 0.005)  # SYNC at t_next - 0.01 went out; TPDOs are in
        tg = _targets(c // 2)
        cw = 0x2F | (0x10 if c % 2 == 0 else 0)
        master.send_rpdo(NODE, 1, tg[:2])
        master.send_rpdo(NODE, 2, tg[2:4])
        master.send_rpdo(NODE, 3, [tg[4], cw, cw])
        master.send_rpdo(NODE, 4, [cw, cw, cw])
        master.sleep_until(t_next)
    wall = time.perf_counter() - t0
    bus.shutdown()
    return cycles / 100 / wall, wall / cycles * 1e6


def ramp() -> tuple[float, float]:
    p = RampParams(10_000, 10_000, 1000)
    interval_ps.cache_clear()
    t0 = time.perf_counter()
    move_from_rest(0, 0, 2000, p)
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    n = 200
    for _ in range(n):
        move_from_rest(0, 0, 2000, p)
    warm = (time.perf_counter() - t0) / n
    return cold * 1e6, warm * 1e6


def sdo_round_trips(n: int = 2000) -> float:
    from hostpc.master import Master
    from tests.cosim import CoSimBus, SchedClock

    sched = Scheduler()
    bus = CoSimBus(sched)
    unit = StepperUnit(sched, RobotPlant().arm)
    bus.attach(unit)
    master = Master(bus, SchedClock(sched))
    master.wait_for_bootup(NODE, 0.1)
    t0 = time.perf_counter()
    for _ in range(n):
        master.sdo_upload(NODE, 0x6064)
    wall = time.perf_counter() - t0
    bus.shutdown()
    return wall / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=positive_float, default=20.0,
                    help="emulated seconds per scenario")
    a = ap.parse_args()
    rt, us, frames = unit_cycle(a.seconds)
    print(f"unit-cycle   : {rt:7.1f} x real time, {us:6.0f} us wall per 10 ms cycle "
          f"({frames} frames out)")
    rt, us = master_cycle(a.seconds)
    print(f"master-cycle : {rt:7.1f} x real time, {us:6.0f} us wall per 10 ms cycle "
          "(master + co-simulated bus + unit)")
    cold, warm = ramp()
    print(f"ramp         : 2000-step move planned in {cold:6.0f} us cold, {warm:6.0f} us warm")
    print(f"sdo          : {sdo_round_trips():6.1f} us wall per expedited upload round trip")


if __name__ == "__main__":
    main()
