"""The joint firmware's serial link (python-can's serial framing on the chip's serial port):
round trips, the 10 ms SYNC cycle's cost, the handler's states, the SYNC latch's delay and the
servo tick's start latency under a frame storm.

Prints figures; asserts nothing.  One joint board with the joint firmware serving only its
serial link (``[dip] links = ["serial"]``, the default 46875 Bd), its motor on the plant, the
host's end the co-simulated python-can bus of ``firmware_emu.board.serial_host``.  Wall times
are this process's CPU time (the machine is shared; ``--timer wall`` for wall-clock time),
the best of ``--repeat`` runs.

- sdo: an expedited upload (1000H, and 6041H, found late in the object table), a segmented
  one (1008H, 28 bytes: 5 segments) and an expedited download (2001H): emulated time from the
  request's first byte to the response's end byte, and wall time per transfer;
- cycle: NMT operational, the CiA 402 enable sequence, then every 10 ms a SYNC and an RPDO1
  (controlword, target velocity), TPDO1 and TPDO2 received: wall time per cycle per board and
  emulated seconds per wall second; the same run with the CPU's idle-loop skipping off;
- handler: states in SERISR per received and per transmitted byte (entry included), stepped
  instruction by instruction over one SDO exchange;
- latch: delay from the RI of each SYNC's end byte to the counter read that latches it, over
  the cycle run (min / mean / max, states and us);
- storm: back-to-back frames (SDO requests, SYNCs, RPDOs, frames for another node, noise) in
  Operation enabled: the worst start of a servo tick after it was due (states, from the HSO
  match to the handler's first instruction) and 0x2016, the firmware's own figure.

Run:  .venv/bin/python bench/bench_serial_link.py [--cycles N] [--repeat N] [--timer wall]
"""

from __future__ import annotations

import argparse
import statistics
import struct
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import can  # noqa: E402

from bus.serial_framing import encode_frame  # noqa: E402
from firmware_emu.board import JointBoard, load_board_config  # noqa: E402
from firmware_emu.board.serial_host import serial_bus  # noqa: E402
from firmware_emu.chip import regs  # noqa: E402
from firmware_emu.firmware import build_joint_firmware  # noqa: E402
from firmware_emu.mcs96 import facts  # noqa: E402
from firmware_emu.plant import RobotPlant  # noqa: E402
from tools.cliargs import positive_int  # noqa: E402

PS_PER_S = 1_000_000_000_000
PS_PER_MS = 1_000_000_000
clock = time.process_time


class Rig:
    def __init__(self, skip_idle: bool = True):
        plant = RobotPlant(start_ps=0)
        cfg = load_board_config(overrides={"dip": {"node_id": 1, "links": ["serial"]}})
        self.board = JointBoard(cfg, drive=plant.left, name="node1")
        self.program = build_joint_firmware(cfg)
        self.board.load_firmware(self.program)
        self.board.chip.cpu.skip_idle_loops = skip_idle
        self.sched = self.board.scheduler
        self.bus = serial_bus(self.board)
        self.bus.recv(0.05)  # the boot-up

    def wait(self, cob: int, timeout: float = 0.1) -> can.Message:
        end = self.sched.now + round(timeout * PS_PER_S)
        while self.sched.now < end:
            m = self.bus.recv((end - self.sched.now) / PS_PER_S)
            if m is not None and m.arbitration_id == cob:
                return m
        raise RuntimeError(f"no frame {cob:#x} within {timeout} s")

    def send(self, cob: int, data=b"") -> None:
        self.bus.send(can.Message(arbitration_id=cob, data=data, is_extended_id=False))

    def sdo(self, req: bytes) -> bytes:
        self.send(0x601, req)
        return bytes(self.wait(0x581).data)

    def upload(self, index: int) -> bytes:
        r = self.sdo(bytes([0x40, index & 0xFF, index >> 8, 0, 0, 0, 0, 0]))
        if r[0] & 2:
            return r[4:8 - (r[0] >> 2 & 3)]
        out, toggle = b"", 0
        while True:
            s = self.sdo(bytes([0x60 | toggle, 0, 0, 0, 0, 0, 0, 0]))
            out += s[1:8 - (s[0] >> 1 & 7)]
            toggle ^= 0x10
            if s[0] & 1:
                return out

    def enable(self) -> None:
        self.send(0x000, b"\x01\x01")
        for cw in (6, 7, 15):
            self.sdo(bytes([0x2B, 0x40, 0x60, 0, cw, 0, 0, 0]))

    def cycle(self, n: int, velocity: int = 20000) -> None:
        """n SYNC cycles of 10 ms: SYNC, RPDO1, both TPDOs received, the rest slept."""
        sched = self.sched
        t = sched.now
        rpdo = struct.pack("<Hi", 0x000F, velocity)
        for _ in range(n):
            self.send(0x080)
            self.send(0x201, rpdo)
            self.wait(0x181)
            self.wait(0x281)
            t += 10 * PS_PER_MS
            sched.run_until(max(t, sched.now))


def best(fn, repeat: int):
    out = None
    for _ in range(repeat):
        r = fn()
        if out is None or r[0] < out[0]:
            out = r
    return out


def bench_sdo(repeat: int) -> None:
    print("SDO round trips (request's first byte to response's end byte):")
    for label, action, transfers in (
            ("upload 1000H (expedited)", lambda r: r.upload(0x1000), 1),
            ("upload 6041H (expedited, late in the table)", lambda r: r.upload(0x6041), 1),
            ("upload 1008H (segmented, 5 segments)", lambda r: r.upload(0x1008), 6),
            ("download 2001H (expedited)",
             lambda r: r.sdo(bytes([0x2B, 0x01, 0x20, 0, 20, 0, 0, 0])), 1)):
        def run(action=action):
            r = Rig()
            n = 20
            t0, e0 = clock(), r.sched.now
            for _ in range(n):
                action(r)
            return (clock() - t0) / n, (r.sched.now - e0) / n
        wall, emu = best(run, repeat)
        print(f"  {label:46s} {emu / PS_PER_MS:7.2f} ms emulated, {wall * 1e3:6.2f} ms wall"
              f"  ({emu / PS_PER_MS / transfers:.2f} ms per request/response)")


def bench_cycle(cycles: int, repeat: int) -> None:
    print(f"10 ms SYNC cycle, one board in Operation enabled, {cycles} cycles:")
    for skip in (True, False):
        def run(skip=skip):
            r = Rig(skip)
            r.enable()
            r.cycle(5)
            t0, e0 = clock(), r.sched.now
            r.cycle(cycles)
            return clock() - t0, (r.sched.now - e0) / PS_PER_S
        wall, emu = best(run, repeat)
        print(f"  idle skipping {'on ' if skip else 'off'}: {wall / cycles * 1e3:6.3f} ms wall "
              f"per cycle per board, {emu / wall:5.1f} emulated s per wall s")


def bench_handler() -> None:
    r = Rig()
    sym = r.program.symbols
    lo, hi = sym["SERISR"], sym["SERWORK"]
    chip, cpu = r.board.chip, r.board.chip.cpu
    entries: list[int] = []
    cpu.set_irq_hook(lambda level, st: entries.append(st) if level == regs.INT_SERIAL else None)
    r.send(0x601, bytes([0x40, 0x00, 0x10, 0, 0, 0, 0, 0]))
    end = chip.clock.ps_to_states_ceil(r.sched.now + 12 * PS_PER_MS)
    spans: list[tuple[int, int, bool, bool]] = []  # entry state, states, rx, tx
    cur = None
    while cpu.states < end:
        pc, s0 = cpu.pc, cpu.states
        chip.step()
        if lo <= pc < hi and (cur is not None or pc == lo):
            if pc == lo:
                cur = [s0 - facts.IRQ_ENTRY_STATES, 0, False, False]
                spans.append(cur)
            cur[1] += cpu.states - s0
            if pc == sym["SIR1"]:  # (both receive paths pass here)
                cur[2] = True
            if pc == sym["SITX1"]:  # the next byte into SBUF
                cur[3] = True
    rx = [n + facts.IRQ_ENTRY_STATES for _, n, is_rx, is_tx in spans if is_rx and not is_tx]
    tx = [n + facts.IRQ_ENTRY_STATES for _, n, is_rx, is_tx in spans if is_tx and not is_rx]
    print("SERISR (entry included), one SDO request and its response:")
    if rx:
        print(f"  per received byte: {min(rx)}-{max(rx)} states "
              f"({len(rx)} bytes; {min(rx) * 0.25:.1f}-{max(rx) * 0.25:.1f} us)")
    if tx:
        print(f"  per transmitted byte: {min(tx)}-{max(tx)} states ({len(tx)} bytes)")
    cfg = r.board.config
    byte_states = 10 * 64 * 4 / 3  # 46875 Bd, B = 3
    print(f"  a byte on the line lasts {byte_states:.0f} states at {cfg.serial.baud} Bd")


def bench_latch(cycles: int) -> None:
    r = Rig()
    r.enable()
    sym = r.program.symbols
    lo, hi = sym["SERISR"], sym["SERWORK"]
    chip = r.board.chip
    ri: list[int] = []
    latches: list[int] = []
    chip.cpu.set_irq_hook(lambda level, st: ri.append(st) if level == regs.INT_SERIAL else None)
    r.board.observe.bus_access(
        "encoder", lambda a: latches.append(a.state)
        if lo <= a.pc < hi and not a.write else None)
    rx_end: list[int] = []
    orig = r.bus.send_bytes

    def send_bytes(data, orig=orig):
        end = orig(data)
        if data[6:10] == bytes([0x80, 0, 0, 0]) and data[5] == 0:  # a SYNC
            rx_end.append(end)
        return end

    r.bus.send_bytes = send_bytes
    r.cycle(cycles)
    # the RI of a SYNC's end byte is at the middle of its stop bit: half a bit before the end
    half_bit = PS_PER_S // 46875 // 2
    delays = []
    for end in rx_end:
        t_ri = end - half_bit
        later = [s for s in latches if chip.clock.states_to_ps(s) >= t_ri]
        if later:
            delays.append(later[0] - chip.clock.ps_to_states_ceil(t_ri))
    print(f"SYNC latch: RI of the end byte to the counter read, over {len(delays)} SYNCs:")
    print(f"  min {min(delays)}, mean {statistics.mean(delays):.0f}, max {max(delays)} states "
          f"({min(delays) * 0.25:.1f} / {statistics.mean(delays) * 0.25:.1f} / "
          f"{max(delays) * 0.25:.1f} us)")


def bench_storm() -> None:
    r = Rig()
    r.enable()
    chip = r.board.chip
    hso = chip.hso
    hso.keep_log = True
    hso.fired.clear()
    entries: list[int] = []
    chip.cpu.set_irq_hook(lambda level, st: entries.append(st)
                          if level == regs.INT_SOFT_TIMER else None)
    storm = b""
    for k in range(40):
        storm += encode_frame(0x601, bytes([0x40, 0x41, 0x60, 0, 0, 0, 0, 0]))
        storm += encode_frame(0x080)
        storm += encode_frame(0x201, struct.pack("<Hi", 0xF, 100 * k))
        storm += encode_frame(0x605, bytes(8)) + bytes([0xAA, 0xBB, 0x00, 0xBB])
    start = r.sched.now
    end = r.bus.send_bytes(storm)
    r.sched.run_until(end + 20 * PS_PER_MS)
    due = [st for st, cmd, _ in hso.fired if cmd & 0x0F == 0x08]
    starts = sorted(entries)
    lat = []
    for d in due:
        nxt = next((s for s in starts if s >= d), None)
        if nxt is not None:
            lat.append(nxt + facts.IRQ_ENTRY_STATES - d)
    while r.bus.recv(0.02) is not None:
        pass
    w = int.from_bytes(r.upload(0x2016), "little")
    print(f"storm: {len(storm)} bytes back to back ({(end - start) / PS_PER_MS:.0f} ms), "
          f"{len(lat)} ticks: worst start {max(lat)} states after due "
          f"(mean {statistics.mean(lat):.0f}); 0x2016 = {w} states")


def main() -> None:
    global clock
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=positive_int, default=200)
    ap.add_argument("--repeat", type=positive_int, default=3)
    ap.add_argument("--timer", choices=("cpu", "wall"), default="cpu")
    args = ap.parse_args()
    if args.timer == "wall":
        clock = time.perf_counter
    bench_sdo(args.repeat)
    bench_cycle(args.cycles, args.repeat)
    bench_handler()
    bench_latch(min(args.cycles, 100))
    bench_storm()


if __name__ == "__main__":
    main()
