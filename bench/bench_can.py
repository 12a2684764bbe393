"""Cost of the emulated CAN link in wall time per frame, and the CAN bus load of the paper's
10 ms cycle with three boards at 500 kbit/s.

Prints figures; asserts nothing.  Scenarios:

- segment: two bare nodes (no python-can), N frames of 8 bytes back to back;
- adapter: host EmulatedCanBus -> EmulatedCanBus, send + co-simulated recv per frame;
- 82527: host adapter -> an Intel 82527 model (receive object, the register path), and the
  82527 transmitting through its registers -> host adapter;
- load: per 10 ms cycle the host sends SYNC and one RPDO1 (6 bytes) per board, each of three
  boards answers SYNC with TPDO1 and TPDO2 (6 bytes each) after a 50 us reaction time; the
  data change every cycle (positions, velocities), so stuffing varies.  Bus load = busy time
  (SOF to end of intermission) / cycle, against the no-stuffing and worst-case formulas;
- lookahead: the cost of ``[can] lookahead = true`` for three PD boards on an idle segment.

Run:  .venv/bin/python bench/bench_can.py [--frames N] [--cycles N]
"""

from __future__ import annotations

import argparse
import struct
import sys
import time
from collections import deque
from pathlib import Path

import can

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bus.can_frame import CanFrame, worst_case_bits  # noqa: E402
from bus.can_segment import CanNodeBase, CanSegment  # noqa: E402
from bus.emulated_can import EmulatedCanBus  # noqa: E402
from firmware_emu.board.i82527 import I82527  # noqa: E402
from firmware_emu.scheduler import Scheduler  # noqa: E402
from tools.cliargs import nonnegative_float, positive_int  # noqa: E402

US = 1_000_000
MS = 1_000_000_000
BIT = 2_000_000


class Queue(CanNodeBase):
    def __init__(self, seg, name):
        self.name = name
        self.tx = deque()
        self.n_rx = 0
        self.port = seg.attach(self, name)
        self.port.set_online(seg.scheduler.now, BIT)

    def send(self, f):
        self.tx.append(f)
        self.port.request(self.port.segment.scheduler.now)

    def can_offer(self, sof):
        return self.tx[0] if self.tx else None

    def can_transmitted(self, t, f):
        self.tx.popleft()
        if self.tx:
            self.port.request(t)

    def can_received(self, t, f):
        self.n_rx += 1


def bench_segment(n: int) -> float:
    s = Scheduler()
    seg = CanSegment(s)
    a, b = Queue(seg, "a"), Queue(seg, "b")
    s.run_until(100 * US)
    frames = [CanFrame(0x181, struct.pack("<Q", k * 2654435761 & (2**64 - 1))) for k in range(n)]
    t0 = time.perf_counter()
    for f in frames:
        a.tx.append(f)
    a.port.request(s.now)
    s.run_until(s.now + n * 200 * BIT)
    wall = time.perf_counter() - t0
    assert b.n_rx == n
    return wall / n


def bench_adapter(n: int) -> float:
    s = Scheduler()
    seg = CanSegment(s)
    a, b = EmulatedCanBus(seg, name="a"), EmulatedCanBus(seg, name="b")
    s.run_until(100 * US)
    msgs = [can.Message(arbitration_id=0x181, is_extended_id=False,
                        data=struct.pack("<Q", k * 2654435761 & (2**64 - 1))) for k in range(n)]
    t0 = time.perf_counter()
    for m in msgs:
        a.send(m)
        b.recv(0.01)
    return (time.perf_counter() - t0) / n


def _init_82527(dev):
    w = dev.write8
    base = dev.base
    w(base, 0x41)
    w(base + 0x02, 0x40)
    w(base + 0x3F, 0x01)
    w(base + 0x4F, 0x14)
    w(base + 0x06, 0xFF)
    w(base + 0x07, 0xE0)
    for n in range(1, 16):
        w(base + (n << 4), 0x55)
        w(base + (n << 4) + 1, 0x55)
    w(base, 0x02)


def bench_82527_rx(n: int) -> float:
    s = Scheduler()
    seg = CanSegment(s)
    dev = I82527(s, seg)
    host = EmulatedCanBus(seg, name="host")
    _init_82527(dev)
    w, base = dev.write8, dev.base
    w(base + 0x12, 0x201 >> 3)
    w(base + 0x13, (0x201 << 5) & 0xE0)
    w(base + 0x10, 0x99)  # object 1 receives 201H
    s.run_until(s.now + 100 * US)
    t0 = time.perf_counter()
    for k in range(n):
        host.send(can.Message(arbitration_id=0x201, is_extended_id=False,
                              data=struct.pack("<HiH", 0x0F, k, 0)))
        s.run_until(s.now + 200 * BIT)
        w(base + 0x11, 0xFD)  # the driver's read: clear NewDat, read, clear IntPnd
        dev.read8(base + 0x17)
        w(base + 0x10, 0xFD)
    return (time.perf_counter() - t0) / n


def bench_82527_tx(n: int) -> float:
    s = Scheduler()
    seg = CanSegment(s)
    dev = I82527(s, seg)
    host = EmulatedCanBus(seg, name="host")
    _init_82527(dev)
    w, base = dev.write8, dev.base
    w(base + 0x11, 0x59)
    w(base + 0x16, 0x68)  # DLC 6, transmit
    w(base + 0x12, 0x181 >> 3)
    w(base + 0x13, (0x181 << 5) & 0xE0)
    w(base + 0x10, 0xA5)
    s.run_until(s.now + 100 * US)
    t0 = time.perf_counter()
    for k in range(n):
        for i, byte in enumerate(struct.pack("<Hi", 0x637, k * 1001)):
            w(base + 0x17 + i, byte)
        w(base + 0x11, 0xE7)  # TxRqst
        host.recv(0.01)
    return (time.perf_counter() - t0) / n


class Board(CanNodeBase):
    """Answers SYNC with TPDO1 and TPDO2 after a reaction time; takes its RPDO1."""

    def __init__(self, seg, node_id, reaction_ps):
        self.name = f"board{node_id}"
        self.node_id = node_id
        self.seg = seg
        self.reaction = reaction_ps
        self.tx = deque()
        self.cycle = 0
        self.port = seg.attach(self, self.name)
        self.port.set_online(seg.scheduler.now, BIT)

    def can_received(self, t, f):
        if f.can_id == 0x080:
            self.seg.scheduler.at(t + self.reaction, self._tpdos)

    def _tpdos(self):
        k = self.cycle = self.cycle + 1
        n = self.node_id
        pos = (k * 5000 * n) - 2**20
        vel = 500_000 + 97 * k * n
        self.tx.append(CanFrame(0x180 + n, struct.pack("<Hi", 0x0637, pos)))
        self.tx.append(CanFrame(0x280 + n, struct.pack("<ih", vel, (k * 37) % 2000 - 1000)))
        self.port.request(self.seg.scheduler.now)

    def can_offer(self, sof):
        return self.tx[0] if self.tx else None

    def can_transmitted(self, t, f):
        self.tx.popleft()
        if self.tx:
            self.port.request(t)


def bench_load(cycles: int) -> dict:
    s = Scheduler()
    seg = CanSegment(s, bitrate=500_000)
    host = EmulatedCanBus(seg, name="host")
    boards = [Board(seg, n, 50 * US) for n in (1, 2, 3)]
    s.run_until(MS)
    loads = []
    t0 = time.perf_counter()
    for k in range(cycles):
        start = s.now
        busy0 = seg.busy_ps
        host.send(can.Message(arbitration_id=0x080, is_extended_id=False))
        for n in (1, 2, 3):
            host.send(can.Message(arbitration_id=0x200 + n, is_extended_id=False,
                                  data=struct.pack("<Hi", 0x0F, 20_000 * n - 7 * k)))
        s.run_until(start + 10 * MS)
        while host.recv(0) is not None:
            pass
        loads.append((seg.busy_ps - busy0) / (10 * MS))
    wall = time.perf_counter() - t0
    frames = 1 + 9
    no_stuff = (44 + 3) + 9 * (44 + 8 * 6 + 3)
    worst = worst_case_bits(0) + 9 * worst_case_bits(6)
    return {"mean": sum(loads) / len(loads), "max": max(loads), "min": min(loads),
            "no_stuff": no_stuff * BIT / (10 * MS), "worst": worst * BIT / (10 * MS),
            "frames_per_cycle": frames, "wall_per_cycle_us": wall / cycles * 1e6,
            "boards_done": [b.cycle for b in boards]}


def bench_lookahead(seconds: float) -> dict:
    """Three joint boards running bench/board_pd.a96 (1 kHz PD interrupt, idle main loop)
    with their plant, 82527s on one segment (idle bus), with [can] lookahead off and on:
    process time per emulated second."""
    from firmware_emu.board import load_board_config
    from firmware_emu.board.bench import FIRMWARE
    from firmware_emu.board.board import paper_robot_boards

    out = {}
    for lookahead in (False, True):
        cfg = load_board_config(overrides={"can": {"lookahead": lookahead}})
        boards, _ = paper_robot_boards(config=cfg)
        for b in boards:
            b.load_firmware(FIRMWARE)
        s = boards[0].scheduler
        s.run_until(s.now + 10 * MS)
        t0 = time.process_time()
        s.run_until(s.now + round(seconds * 1e12))
        out[lookahead] = ((time.process_time() - t0) / seconds, s.max_slice_ps)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=positive_int, default=5000)
    ap.add_argument("--cycles", type=positive_int, default=500)
    ap.add_argument("--board-seconds", type=nonnegative_float, default=2.0,
                    help="emulated seconds of the three-board lookahead run (0: skip it)")
    args = ap.parse_args()
    n = args.frames
    print(f"wall cost per frame (8-byte / 6-byte frames, {n} frames, 500 kbit/s):")
    print(f"  segment, bare nodes            {bench_segment(n) * 1e6:7.1f} us")
    print(f"  host adapter -> host adapter   {bench_adapter(n) * 1e6:7.1f} us  (send + recv)")
    print(f"  host adapter -> 82527 object   {bench_82527_rx(n) * 1e6:7.1f} us  "
          "(incl. 3 driver register accesses)")
    print(f"  82527 object -> host adapter   {bench_82527_tx(n) * 1e6:7.1f} us  "
          "(incl. 7 driver register writes)")
    r = bench_load(args.cycles)
    print(f"CAN bus load, 10 ms cycle, 3 boards, 500 kbit/s ({args.cycles} cycles, "
          f"{r['frames_per_cycle']} frames per cycle: SYNC + 3 x RPDO1/TPDO1/TPDO2 of 6 bytes):")
    print(f"  measured (stuffing from the data): mean {r['mean'] * 100:.2f} %, "
          f"min {r['min'] * 100:.2f} %, max {r['max'] * 100:.2f} %")
    print(f"  formula without stuffing {r['no_stuff'] * 100:.2f} %, worst-case stuffing "
          f"{r['worst'] * 100:.2f} %  (intermission included)")
    print(f"  wall cost per emulated cycle {r['wall_per_cycle_us']:.0f} us "
          f"({r['wall_per_cycle_us'] / r['frames_per_cycle']:.1f} us per frame)")
    if args.board_seconds > 0:
        la = bench_lookahead(args.board_seconds)
        print("three PD boards (bench/board_pd.a96) with 82527s on one idle segment, process "
              "time per emulated second:")
        for on in (False, True):
            cost, q = la[on]
            print(f"  [can] lookahead = {'true ' if on else 'false'} {cost:6.3f} s "
                  f"({1 / cost:4.1f}x real time; max_slice_ps = {q})")


if __name__ == "__main__":
    main()
