"""The robot benchmark: three joint boards in Operation enabled, a SYNC + RPDO + TPDO exchange
every cycle (the paper's 10 ms), motors running; emulated seconds per wall second, with idle
skipping on and off (the final state must be identical).  ``tools/bench_robot.py`` prints it.

The host side is the simplest CANopen master that keeps the boards busy: NMT start, the CiA 402
enable sequence by SDO, then per cycle SYNC, one RPDO1 per node (a velocity ramp), and every
TPDO read back.
"""

from __future__ import annotations

import hashlib
import struct
import time
from dataclasses import dataclass

import can

from bus import canopen as co

from .robot import JOINT_NODES, EmulatedRobot


@dataclass
class RobotBenchResult:
    link: str
    skip: bool
    emulated_s: float
    wall_s: float
    cpu_s: float  # this process's CPU time (what a loaded machine does not inflate)
    cycles: int
    tpdos: int
    #: per node, over the cycles: (instructions the chip executed, of which in skipped
    #: idle-loop iterations)
    instructions: dict
    skipped_fraction: float
    final: tuple
    #: SHA-256 of the whole emulated state at the end (see :func:`state_digest`) and of
    #: every frame the host received (time, COB-ID, data): equal runs are identical runs.
    digest: str = ""
    #: the CAN segment over the cycles (link "can"): frames, bits on the wire (stuffing and
    #: intermission included), busy time (SOF to end of intermission) in ps; else zeros
    can_frames: int = 0
    can_bits: int = 0
    can_busy_ps: int = 0
    can_bit_time_ps: int = 0
    #: per node, over the cycles: (interrupt entries, entries into the core: run slices and
    #: interrupt entries); see ``Cpu.interrupts``, ``Cpu.run_slices``
    entries: dict | None = None
    #: per node, over the cycles (with ``count_exits``): (SFR accesses, external device
    #: accesses) -- the calls out of the core into Python (``Cpu.count_exits``); else None
    exits: dict | None = None

    @property
    def can_bus_load(self) -> float:
        """Bits on the wire times the bit time over the emulated time of the cycles."""
        return self.can_bits * self.can_bit_time_ps / (self.emulated_s * 1e12)

    @property
    def realtime_factor(self) -> float:
        return self.emulated_s / self.wall_s

    @property
    def cpu_realtime_factor(self) -> float:
        return self.emulated_s / self.cpu_s


def _sdo_write(bus, clock, node: int, index: int, sub: int, value: int, size: int) -> None:
    data = value.to_bytes(size, "little", signed=value < 0).ljust(4, b"\0")
    req = bytes([0x23 | (4 - size) << 2, index & 0xFF, index >> 8, sub]) + data
    bus.send(can.Message(arbitration_id=0x600 + node, data=req, is_extended_id=False))
    deadline = clock.now() + 0.1
    while clock.now() < deadline:
        m = bus.recv(deadline - clock.now())
        if m is not None and m.arbitration_id == 0x580 + node:
            if m.data[0] != 0x60:
                raise RuntimeError(f"node {node}: SDO write {index:04X}h failed: "
                                   f"{bytes(m.data).hex()}")
            return
    raise RuntimeError(f"node {node}: no SDO answer to {index:04X}h")


def _write_gains(bus, clock, node: int, gains: tuple[int, int, int]) -> None:
    """The servo's Kp, Kd, shift to 2001H-2003H of ``node``, by SDO."""
    for index, value, size in zip((0x2001, 0x2002, 0x2003), gains, (2, 2, 1), strict=True):
        _sdo_write(bus, clock, node, index, 0, value, size)


def state_digest(robot: EmulatedRobot, received: list | None = None) -> str:
    """SHA-256 over every board's register file, external memory, PC, PSW, INT_PENDING,
    state count and encoder count, its drive's state, the pending events, and ``received``."""
    h = hashlib.sha256()
    now = robot.scheduler.now
    for node, board in robot.boards.items():
        cpu = board.chip.cpu
        h.update(bytes(cpu.regs))
        h.update(bytes(cpu.memory.data))
        h.update(repr((node, cpu.pc, cpu.psw, cpu.int_pending, cpu.states,
                       board.encoder.count(now), board.drive.state(now))).encode())
    h.update(repr((now, len(robot.scheduler), received or [])).encode())
    return h.hexdigest()


def run(seconds: float = 2.0, skip: bool = True, link: str = "isa", period_s: float = 0.01,
        robot: EmulatedRobot | None = None,
        gains: dict[int, tuple[int, int, int]] | None = None,
        count_exits: bool = False) -> RobotBenchResult:
    """``gains``: per node, the servo's (Kp, Kd, shift) written to 2001H-2003H before the
    drives are enabled (as the host's main controller does; default: the firmware's).
    ``count_exits``: count each core's accesses to the SFR window and to external devices over
    the cycles (slower: time such a run for its counts, not for its speed)."""
    robot = robot or EmulatedRobot(links=[link], stepper_unit=False)
    for board in robot.boards.values():
        board.chip.cpu.skip_idle_loops = skip
    bus = robot.bus(link)
    clock = robot.clock
    robot.run_for(0.01)  # boot-up
    bus.send(co.encode_nmt(co.NmtCommand.START, 0))
    for node in JOINT_NODES:
        _sdo_write(bus, clock, node, 0x2007, 0, 0, 2)  # no command time-out while enabling
        if gains and node in gains:
            _write_gains(bus, clock, node, gains[node])
        for cw in (0x06, 0x07, 0x0F):
            _sdo_write(bus, clock, node, 0x6040, 0, cw, 2)
    seg = robot.segment if link == "can" else None
    seg0 = (seg.frames, seg.bits, seg.busy_ps) if seg is not None else (0, 0, 0)
    i0 = {n: b.chip.cpu.instructions for n, b in robot.boards.items()}
    k0 = {n: b.chip.cpu.skipped_instructions for n, b in robot.boards.items()}
    e0 = {n: (b.chip.cpu.interrupts, b.chip.cpu.run_slices) for n, b in robot.boards.items()}
    counters = ({n: b.chip.cpu.count_exits() for n, b in robot.boards.items()}
                if count_exits else None)
    wall0 = time.perf_counter()
    cpu0 = time.process_time()
    t0 = clock.now()
    cycles = tpdos = 0
    received = []
    next_t = t0
    while clock.now() - t0 < seconds:
        k = cycles
        bus.send(co.encode_sync())
        for node in JOINT_NODES:
            v = (20_000 if node != 3 else 5_000) * (1 if (k // 100) % 2 == 0 else -1)
            bus.send(can.Message(arbitration_id=0x200 + node, is_extended_id=False,
                                 data=struct.pack("<Hi", 0x0F, v * min(20, k % 100) // 20)))
        next_t += period_s
        while True:
            remaining = next_t - clock.now()
            if remaining <= 0:
                break
            m = bus.recv(min(remaining, 0.002))
            if m is not None:
                received.append((m.timestamp, m.arbitration_id, bytes(m.data)))
                if 0x181 <= m.arbitration_id <= 0x283:
                    tpdos += 1
            if tpdos >= 6 * (cycles + 1):
                clock.sleep_until(next_t)
                break
        cycles += 1
    wall = time.perf_counter() - wall0
    cpu = time.process_time() - cpu0
    exits = None
    if counters is not None:
        for c in counters.values():
            c.stop()
        exits = {n: (c.sfr, c.external) for n, c in counters.items()}
    entries = {n: (b.chip.cpu.interrupts - e0[n][0], b.chip.cpu.run_slices - e0[n][1])
               for n, b in robot.boards.items()}
    emulated = clock.now() - t0
    final = tuple((b.chip.states, b.encoder.count(robot.scheduler.now))
                  for b in robot.boards.values())
    instr = {n: (b.chip.cpu.instructions - i0[n], b.chip.cpu.skipped_instructions - k0[n])
             for n, b in robot.boards.items()}
    skipped = sum(b.chip.cpu.skipped_states for b in robot.boards.values()) / max(
        1, sum(b.chip.states for b in robot.boards.values()))
    digest = state_digest(robot, received)
    bus.shutdown()
    can_stats = ((seg.frames - seg0[0], seg.bits - seg0[1], seg.busy_ps - seg0[2],
                  seg.bit_time_ps) if seg is not None else (0, 0, 0, 0))
    return RobotBenchResult(link, skip, emulated, wall, cpu, cycles, tpdos, instr, skipped,
                            final, digest, *can_stats, entries=entries, exits=exits)
