"""The joint firmware's CAN link (can_link.inc) measured: three joint boards with the joint
firmware on one emulated CAN segment (their Intel 82527s), the host as a python-can bus on it
(``firmware_emu.firmware.can_link.host_can_bus``), the robot plant's motors.

Prints figures; asserts nothing.  Wall figures are this process's CPU time (the machine is
shared; ``--timer wall`` for wall-clock time), the best of ``--repeat`` runs.

- sdo: SDO round trips over CAN in emulated time, request handed to the host adapter to the
  response's end of frame (the frames' own time on the bus, the firmware's handling);
- cycle: the paper's 10 ms cycle: SYNC and an RPDO1 to each node (all three drives in
  Operation enabled, wheels turning), the 6 TPDOs back, the host sleeping the rest: wall time
  per cycle and the real-time factor, with busy-wait skipping on and off (same final state),
  and with the drives not enabled (bench_isa.py's product cycle does that);
  the bus load; SYNC end of frame to each node's first TPDO request;
- latch: the SYNC latch jitter, SYNC end of frame to the firmware's software latch of the
  counter (SYNCCAP's read), over SYNCs at every phase of the servo tick, three boards;
- servo: the servo ISR's worst case (0x2010, states from due to end) and the worst tick start
  latency (0x2016), each node, after the cycles; and under a frame storm (the bus full of
  SYNC, RPDO, SDO, NMT and foreign frames), also measured at the chip (HSO due state to the
  software timer's interrupt entry);
- handler: states of the HSI.0 handler for a received frame, a SYNC;
- share: one board stepped through a cycle: the states executed outside the idle loop and
  the CAN link driver's share of them.

Run:  .venv/bin/python bench/bench_can_link.py [--cycles N] [--repeat N] [--timer wall]
"""

from __future__ import annotations

import argparse
import struct
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import can  # noqa: E402

from bus.can_segment import CanSegment  # noqa: E402
from firmware_emu.board import JointBoard, load_board_config  # noqa: E402
from firmware_emu.chip import regs  # noqa: E402
from firmware_emu.firmware import build_joint_firmware  # noqa: E402
from firmware_emu.firmware.can_link import host_can_bus  # noqa: E402
from firmware_emu.plant import RobotPlant  # noqa: E402
from firmware_emu.scheduler import PS_PER_MS, PS_PER_S, PS_PER_US, Scheduler  # noqa: E402
from tools.cliargs import positive_int  # noqa: E402

clock = time.process_time
ROOT = Path(__file__).resolve().parents[1]
STATE_PS = 250_000  # one state of the 12 MHz 8097BH


def msg(can_id, data=b"", remote=False):
    return can.Message(arbitration_id=can_id, data=bytes(data), is_extended_id=False,
                       is_remote_frame=remote)


class Rig:
    def __init__(self, kbit=500):
        self.sched = sched = Scheduler()
        self.plant = plant = RobotPlant(start_ps=0)
        self.seg = seg = CanSegment(sched, bitrate=kbit * 1000, name="can0")
        self.boards = []
        for node, drive in zip((1, 2, 3), (plant.left, plant.right, plant.z), strict=True):
            cfg = load_board_config(overrides={"dip": {"node_id": node, "links": ["can"],
                                                       "bitrate_kbit": kbit}})
            b = JointBoard(cfg, sched, drive, f"node{node}", can_segment=seg)
            b.load_firmware(build_joint_firmware(cfg))
            self.boards.append(b)
        self.sym = build_joint_firmware(self.boards[0].config).symbols
        self.bus = host_can_bus(self.boards)
        self.log = []
        seg.add_listener(lambda t, f: self.log.append((t, f)))
        self.quiet(0.02)

    def run(self, s):
        self.sched.run_until(self.sched.now + round(s * PS_PER_S))

    def quiet(self, timeout=0.005, limit=0.5):
        end = self.sched.now + round(limit * PS_PER_S)
        out = []
        while self.sched.now < end and (m := self.bus.recv(timeout)) is not None:
            out.append(m)
        return out

    def sdo(self, node, req):
        while self.bus.recv(0) is not None:
            pass
        t0 = self.sched.now
        self.bus.send(msg(0x600 + node, req))
        while True:
            m = self.bus.recv(0.1)
            if m is None or m.arbitration_id == 0x580 + node:
                return m, round(m.timestamp * PS_PER_S) - t0

    def write(self, node, index, sub, value, size):
        data = value.to_bytes(size, "little").ljust(4, b"\0")
        self.sdo(node, bytes([0x23 | (4 - size) << 2, index & 0xFF, index >> 8, sub]) + data)

    def read(self, node, index, sub=0):
        m, _ = self.sdo(node, bytes([0x40, index & 0xFF, index >> 8, sub, 0, 0, 0, 0]))
        return struct.unpack_from("<I", m.data, 4)[0]

    def enable_all(self):
        self.bus.send(msg(0x000, b"\x01\x00"))
        self.quiet()
        for node in (1, 2, 3):
            for cw in (0x06, 0x07, 0x0F):
                self.write(node, 0x6040, 0, cw, 2)

    def cycle(self, k):
        self.bus.send(msg(0x080))
        for node in (1, 2, 3):
            self.bus.send(msg(0x200 + node, struct.pack("<Hi", 0x0F, 3000 + 10 * k)))
        self.run(0.01)


def bench_sdo(args):
    r = Rig()
    print("SDO round trip over CAN at 500 kbit/s (emulated time, request queued to response "
          "EOF):")
    for name, req in (("0x1000 expedited upload", bytes([0x40, 0, 0x10, 0, 0, 0, 0, 0])),
                      ("0x6041 expedited upload", bytes([0x40, 0x41, 0x60, 0, 0, 0, 0, 0])),
                      ("0x2001 expedited download", bytes([0x2B, 0x01, 0x20, 0, 20, 0, 0, 0]))):
        times = [r.sdo(node, req)[1] for node in (1, 2, 3)]
        print(f"  {name:28s} {min(times) / PS_PER_US:7.0f} .. {max(times) / PS_PER_US:7.0f} us")
    t0 = r.sched.now
    _, t_init = r.sdo(1, bytes([0x40, 0x08, 0x10, 0, 0, 0, 0, 0]))
    toggle = 0
    segs = 0
    while True:
        m, _ = r.sdo(1, bytes([0x60 | toggle, 0, 0, 0, 0, 0, 0, 0]))
        segs += 1
        toggle ^= 0x10
        if m.data[0] & 1:
            break
    print(f"  0x1008 segmented upload (28 bytes, initiate + {segs} segments): "
          f"{(r.sched.now - t0) / PS_PER_US:.0f} us")
    r.bus.shutdown()


def cycle_run(args, skip, enable=True, observe=False):
    r = Rig()
    for b in r.boards:
        b.chip.cpu.skip_idle_loops = skip
    if enable:
        r.enable_all()
    else:
        r.bus.send(msg(0x000, b"\x01\x00"))  # operational, drives switch on disabled
    for node in (1, 2, 3):
        r.write(node, 0x2010, 0, 0, 2)
        r.write(node, 0x2016, 0, 0, 2)
    r.quiet()
    # the latch: every SYNCCAP read of the counter, by board
    latch = {b.name: [] for b in r.boards}
    req = {b.name: [] for b in r.boards}
    lo, hi = r.sym["SYNCCAP"], r.sym["SYNCCAP"] + 8
    for b in r.boards if observe else ():  # (observing costs wall time: not when timed)
        b.observe.bus_access("encoder", lambda a, n=b.name: latch[n].append(a.time_ps)
                             if lo <= a.pc < hi else None)
        b.observe.bus_access("can", lambda a, n=b.name: req[n].append(a.time_ps)
                             if a.write and a.value == 0xA7 and a.address & 0x0F == 0 else None)
    r.log.clear()
    t_emu0 = r.sched.now
    busy0 = r.seg.busy_ps
    w0 = clock()
    for k in range(args.cycles):
        r.cycle(k)
    wall = clock() - w0
    emu = (r.sched.now - t_emu0) / PS_PER_S
    load = (r.seg.busy_ps - busy0) / (r.sched.now - t_emu0)
    syncs = [t for t, f in r.log if f.can_id == 0x080]
    jitter = []
    for b in r.boards:
        for t_sync in syncs:
            after = [t for t in latch[b.name] if t >= t_sync]
            if after:
                jitter.append(after[0] - t_sync)
    first_tpdo = []
    for b in r.boards:
        for t_sync in syncs:
            after = [t for t in req[b.name] if t >= t_sync]
            if after:
                first_tpdo.append(after[0] - t_sync)
    state = [(bytes(b.chip.peek8(a) for a in range(0x1A, 0x100)), b.chip.cpu.states)
             for b in r.boards]
    servo = [(r.read(n, 0x2010), r.read(n, 0x2016)) for n in (1, 2, 3)]
    moved = [b.drive.encoder_count(r.sched.now) for b in r.boards]
    r.bus.shutdown()
    return dict(wall=wall, emu=emu, load=load, jitter=jitter, first=first_tpdo, state=state,
                servo=servo, moved=moved, frames=len(r.log))


def bench_cycle(args):
    best = {}
    for skip in (True, False):
        runs = [cycle_run(args, skip) for _ in range(args.repeat)]
        best[skip] = min(runs, key=lambda x: x["wall"])
    on, off = best[True], best[False]
    idle = min((cycle_run(args, True, enable=False) for _ in range(args.repeat)),
               key=lambda x: x["wall"])
    seen = cycle_run(args, True, observe=True)
    print(f"10 ms cycle, 3 boards in Operation enabled, SYNC + 3 RPDO1 + 6 TPDO ({args.cycles} "
          "cycles):")
    for skip, x in ((True, on), (False, off)):
        print(f"  skipping {'on ' if skip else 'off'}: {x['wall'] / args.cycles * 1e3:6.2f} ms "
              f"wall per cycle, {x['emu'] / x['wall']:5.1f}x real time "
              f"({x['frames'] / args.cycles:.0f} frames per cycle)")
    print(f"  drives not enabled (as bench_isa.py's product cycle), skipping on: "
          f"{idle['wall'] / args.cycles * 1e3:6.2f} ms wall per cycle, "
          f"{idle['emu'] / idle['wall']:5.1f}x real time")
    print(f"  same final state with skipping on and off: {on['state'] == off['state']}")
    print(f"  bus load at 500 kbit/s: {on['load']:.1%}")
    f = seen["first"]
    print(f"  SYNC EOF to a node's first TPDO request: {min(f) / PS_PER_US:.0f} .. "
          f"{max(f) / PS_PER_US:.0f} us")
    j = seen["jitter"]
    print(f"  SYNC latch (SYNC EOF to SYNCCAP's counter read, SYNC at one tick phase), {len(j)}: "
          f"{min(j) / STATE_PS:.0f} .. {max(j) / STATE_PS:.0f} states "
          f"({min(j) / PS_PER_US:.1f} .. {max(j) / PS_PER_US:.1f} us); jitter "
          f"{(max(j) - min(j)) / PS_PER_US:.1f} us")
    for node, (worst, lat) in zip((1, 2, 3), on["servo"], strict=True):
        print(f"  node {node}: servo ISR worst case 0x2010 = {worst} states "
              f"({worst / 4000:.1%} of the 1 ms tick), worst start latency 0x2016 = {lat}")
    return on


def bench_latch(args):
    """The SYNC latch over SYNCs at every phase of the servo tick (drives enabled: the tick
    is at its longest), 3 boards."""
    r = Rig()
    r.enable_all()
    for node in (1, 2, 3):
        r.write(node, 0x2007, 0, 0, 2)
    r.quiet()
    latch = {b.name: [] for b in r.boards}
    lo, hi = r.sym["SYNCCAP"], r.sym["SYNCCAP"] + 8
    for b in r.boards:
        b.observe.bus_access("encoder", lambda a, n=b.name: latch[n].append(a.time_ps)
                             if lo <= a.pc < hi else None)
    r.log.clear()
    for k in range(args.cycles):
        r.bus.send(msg(0x080))
        r.run(0.01 + (k * 0.000037) % 0.001)  # the next SYNC at another phase of the tick
    syncs = [t for t, f in r.log if f.can_id == 0x080]
    lat = []
    spread = []
    for t_sync in syncs:
        per = [next(t for t in latch[b.name] if t >= t_sync) - t_sync for b in r.boards]
        lat += per
        spread.append(max(per) - min(per))
    print(f"SYNC latch over {len(syncs)} SYNCs at every phase of the tick (drives enabled): "
          f"SYNC EOF to the counter read {min(lat) / STATE_PS:.0f} .. {max(lat) / STATE_PS:.0f}"
          f" states ({min(lat) / PS_PER_US:.1f} .. {max(lat) / PS_PER_US:.1f} us); across the "
          f"3 boards at one SYNC at most {max(spread) / PS_PER_US:.1f} us apart")
    r.bus.shutdown()


def bench_storm(args):
    r = Rig()
    r.enable_all()
    for node in (1, 2, 3):
        r.write(node, 0x2007, 0, 0, 2)
        r.write(node, 0x2010, 0, 0, 2)
        r.write(node, 0x2016, 0, 0, 2)
    r.quiet()
    entries = {b.name: [] for b in r.boards}
    handler = {b.name: [] for b in r.boards}
    for b in r.boards:
        b.chip.hso.keep_log = True
        b.chip.hso.fired.clear()

        def hook(level, states, n=b.name):
            if level == regs.INT_SOFT_TIMER:
                entries[n].append(states)
        b.chip.cpu.set_irq_hook(hook)
    t0 = r.sched.now
    storm = []
    for k in range(args.storm):
        node = 1 + k % 3
        storm += [msg(0x080), msg(0x200 + node, struct.pack("<Hi", 0x0F, 100 * k)),
                  msg(0x600 + node, bytes([0x40, 0x41, 0x60, 0, 0, 0, 0, 0])),
                  msg(0x000, bytes([0x01, 0])), msg(0x605, bytes(8)),
                  msg(0x181, remote=True), msg(0x300 + node, bytes(8))]
    for m in storm:
        r.bus.send(m)
    r.quiet(0.01, limit=5)
    t1 = r.sched.now
    print(f"frame storm: {len(storm)} frames back to back, bus load "
          f"{r.seg.load(t1 - t0):.0%} over {(t1 - t0) / PS_PER_MS:.1f} ms:")
    for b, node in zip(r.boards, (1, 2, 3), strict=True):
        due = [s for s, cmd, _ in b.chip.hso.fired if cmd & 0x0F == 0x08 and cmd & 0x10]
        late = [next(e for e in entries[b.name] if e >= s) - s for s in due]
        print(f"  node {node}: {len(due)} ticks, start latency at the chip max {max(late)} "
              f"states (mean {sum(late) / len(late):.1f}); 0x2010 = {r.read(node, 0x2010)}, "
              f"0x2016 = {r.read(node, 0x2016)} states; overruns 0x2015.5 = "
              f"{r.read(node, 0x2015, 5)}")
    del handler
    r.bus.shutdown()


def bench_handler(args):
    """HSI.0 handler states per source, from its entry to its RET (stepping one board)."""
    r = Rig()
    r.bus.send(msg(0x000, b"\x01\x00"))
    r.quiet()
    b = r.boards[0]
    chip = b.chip
    done_pc = r.sym["CIDONE"]
    results = {}

    def measure(what, send):
        send()
        entered = []
        chip.cpu.set_irq_hook(lambda level, st: entered.append(st)
                              if level == regs.INT_HSI0 else None)
        while not entered:
            r.sched.run_until(r.sched.now + PS_PER_US)
        chip.cpu.set_irq_hook(None)
        start = entered[0]
        # step from the entry to the handler's POPF/RET (the tick may interrupt: subtract it)
        while chip.cpu.pc != done_pc:
            chip.step()
        chip.step()
        chip.step()
        results[what] = chip.cpu.states - start
        r.quiet()

    measure("SDO request received (copied into the ring)",
            lambda: r.bus.send(msg(0x601, bytes([0x40, 0, 0x10, 0, 0, 0, 0, 0]))))
    measure("SYNC", lambda: r.bus.send(msg(0x080)))
    measure("NMT received", lambda: r.bus.send(msg(0x000, b"\x01\x01")))
    print("HSI.0 handler, entry to RET (states, one source each; the tick may be inside):")
    for what, states in results.items():
        print(f"  {what:46s} {states:5d} states ({states * STATE_PS / PS_PER_US:.0f} us)")
    r.bus.shutdown()


def bench_share(args):
    """One board stepped through one 10 ms cycle (drives enabled): the states its CPU executes,
    the idle loop apart, and the CAN link's share of them (can_link.inc's code)."""
    import bisect
    import re
    r = Rig()
    r.enable_all()
    for node in (1, 2, 3):
        r.write(node, 0x2007, 0, 0, 2)
    for k in range(3):
        r.cycle(k)
    labels = sorted((v, k) for k, v in r.sym.items() if 0x2080 <= v < 0x6000)
    keys = [v for v, _ in labels]
    mine = set(re.findall(r"^([A-Z_0-9]+):", (ROOT / "firmware_emu" / "firmware" /
                                               "can_link.inc").read_text(), re.M))
    chip = r.boards[0].chip
    r.bus.send(msg(0x080))
    for node in (1, 2, 3):
        r.bus.send(msg(0x200 + node, struct.pack("<Hi", 0x0F, 3000)))
    end = chip.cpu.states + 40_000
    idle = can_states = total = 0
    idle_pc = set(range(r.sym["IDLE"], r.sym["TXWAIT"]))  # the loop the emulator skips
    while chip.cpu.states < end:
        pc = chip.cpu.pc
        st = chip.cpu.states
        chip.step()
        n = chip.cpu.states - st
        total += n
        if pc in idle_pc:
            idle += n
        elif labels[bisect.bisect_right(keys, pc) - 1][1] in mine:
            can_states += n
    busy = total - idle
    print(f"one board, one 10 ms cycle (40000 states): {busy} states executed outside the idle "
          f"loop ({busy / total:.0%}), of them {can_states} in the CAN link driver "
          f"({can_states / busy:.0%}); the rest is the servo tick, A/D, and the main loop's "
          "per-tick work and protocol engine")
    r.bus.shutdown()


def main():
    global clock
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=positive_int, default=100)
    ap.add_argument("--repeat", type=positive_int, default=2)
    ap.add_argument("--storm", type=positive_int, default=60, help="storm rounds (7 frames each)")
    ap.add_argument("--timer", choices=("cpu", "wall"), default="cpu")
    args = ap.parse_args()
    if args.timer == "wall":
        clock = time.perf_counter
    bench_sdo(args)
    bench_cycle(args)
    bench_latch(args)
    bench_storm(args)
    bench_handler(args)
    bench_share(args)


if __name__ == "__main__":
    main()
