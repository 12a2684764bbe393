"""The three links side by side on the whole robot (``EmulatedRobot``: three joint boards with
the joint firmware, the plant; no stepper unit), as the host sees each one through
``robot.bus(link)``.  Prints a table; asserts nothing.

- SDO round trip: an expedited upload of 1000H from node 1, request handed to the link's
  python-can bus to the response returned by its ``recv``: emulated ms (deterministic) and the
  wall ms the co-simulation takes to compute it (mean of ``--sdo`` transfers); and, with
  ``--live``, the wall ms a plain ``can.Bus(interface="virtual")`` client sees with the robot
  served live (firmware_emu.live; median);
- frames per second sustained: SDO uploads kept going on all three nodes at once (one
  outstanding per node: each answer sends the next request), both directions counted, over
  ``--seconds`` emulated seconds: per emulated second and per wall second;
- real-time factor: ``firmware_emu.robot_bench.run(link=...)``: the paper's 10 ms cycle
  (SYNC, an RPDO1 to each node, the six TPDOs back) with the three drives in Operation
  enabled, emulated seconds per wall second (and per CPU second of this process);
- CAN bus load at the configured bit rate (500 kbit/s) for that cycle: the bits on the wire
  (each frame's exact stuffed length and the intermission, from the segment) times the bit
  time over the cycles' emulated time.

Run:  .venv/bin/python bench/bench_links.py [--links isa,can,serial] [--seconds S]
          [--cycle-seconds S] [--sdo N] [--live]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import can  # noqa: E402

from firmware_emu import robot_bench  # noqa: E402
from firmware_emu.robot import EmulatedRobot  # noqa: E402
from tools.cliargs import positive_float, positive_int  # noqa: E402

UPLOAD_1000 = bytes([0x40, 0x00, 0x10, 0, 0, 0, 0, 0])


def sdo_request(node: int) -> can.Message:
    return can.Message(arbitration_id=0x600 + node, data=UPLOAD_1000, is_extended_id=False)


def await_sdo_answer(bus: can.BusABC, timeout_s: float, what: str) -> None:
    """Receive until node 1's SDO response; a wait of ``timeout_s`` with nothing is an error."""
    while True:
        m = bus.recv(timeout_s)
        if m is None:
            raise RuntimeError(f"{what}: no SDO answer")
        if m.arbitration_id == 0x581:
            return


def booted(link: str) -> tuple[EmulatedRobot, can.BusABC]:
    robot = EmulatedRobot(links=[link], stepper_unit=False)
    bus = robot.bus(link)
    end = robot.clock.now() + 0.02
    while robot.clock.now() < end:  # the boot-up messages
        bus.recv(end - robot.clock.now())
    return robot, bus


def sdo_round_trip(link: str, n: int) -> tuple[float, float]:
    """(emulated ms, wall ms) per expedited upload, the mean of ``n``."""
    robot, bus = booted(link)
    clock = robot.clock
    emulated, wall = [], []
    for _ in range(n):
        t0, w0 = clock.now(), time.perf_counter()
        bus.send(sdo_request(1))
        await_sdo_answer(bus, 0.1, link)
        emulated.append(clock.now() - t0)
        wall.append(time.perf_counter() - w0)
        bus.recv(0.002)  # a gap between transfers
    robot.shutdown()
    return statistics.mean(emulated) * 1e3, statistics.mean(wall) * 1e3


def sustained(link: str, seconds: float) -> tuple[int, float, float]:
    """(frames, frames per emulated second, frames per wall second)."""
    robot, bus = booted(link)
    clock = robot.clock
    t0, w0 = clock.now(), time.perf_counter()
    frames = 0
    for node in (1, 2, 3):
        bus.send(sdo_request(node))
        frames += 1
    while clock.now() - t0 < seconds:
        m = bus.recv(0.1)
        if m is None:
            raise RuntimeError(f"{link}: the SDO stream stopped")
        if 0x581 <= m.arbitration_id <= 0x583:
            frames += 1
            bus.send(sdo_request(m.arbitration_id - 0x580))
            frames += 1
    emulated, wall = clock.now() - t0, time.perf_counter() - w0
    robot.shutdown()
    return frames, frames / emulated, frames / wall


def live_sdo_round_trip(link: str, n: int) -> tuple[float, float]:
    """(median wall ms, the server's max lag in ms) for a virtual-bus client, robot served."""
    robot = EmulatedRobot(links=[link], stepper_unit=False)
    channel = f"bench-links-{link}"
    client = can.Bus(interface="virtual", channel=channel)
    wall = []
    with robot.serve(link, channel=channel, gil_switch_interval_s=0.0005) as server:
        time.sleep(0.1)
        for _ in range(n):
            while client.recv(0) is not None:
                pass
            w0 = time.perf_counter()
            client.send(sdo_request(1))
            await_sdo_answer(client, 1.0, f"live {link}")
            wall.append(time.perf_counter() - w0)
            time.sleep(0.005)
    client.shutdown()
    robot.shutdown()
    return statistics.median(wall) * 1e3, server.stats.max_lag_s * 1e3


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--links", default="isa,can,serial", help="comma-separated links")
    ap.add_argument("--seconds", type=positive_float, default=0.5,
                    help="emulated seconds of the sustained SDO stream")
    ap.add_argument("--cycle-seconds", type=positive_float, default=2.0,
                    help="emulated seconds of the 10 ms cycle (real-time factor, bus load)")
    ap.add_argument("--sdo", type=positive_int, default=20, help="SDO round trips to average")
    ap.add_argument("--live", action="store_true",
                    help="also the SDO round trip seen by a client of the robot served live")
    args = ap.parse_args(argv)
    links = [x.strip() for x in args.links.split(",") if x.strip()]
    bad = [x for x in links if x not in ("isa", "can", "serial")]
    if bad:
        ap.error(f"--links: unknown link {bad[0]!r} (known: isa, can, serial)")
    rows = []
    for link in links:
        rtt_emu, rtt_wall = sdo_round_trip(link, args.sdo)
        frames, fps_emu, fps_wall = sustained(link, args.seconds)
        cyc = robot_bench.run(args.cycle_seconds, True, link)
        live = live_sdo_round_trip(link, args.sdo) if args.live else None
        rows.append((link, rtt_emu, rtt_wall, live, frames, fps_emu, fps_wall, cyc))
        print(f"({link} done)", file=sys.stderr, flush=True)
    print(f"three joint boards, joint firmware; SDO: expedited upload of 1000H from node 1 "
          f"(mean of {args.sdo}); sustained: SDO uploads on nodes 1-3 for {args.seconds} "
          f"emulated s; cycle: 10 ms, {args.cycle_seconds} emulated s")
    head = (f"{'link':7} {'SDO emu ms':>10} {'SDO wall ms':>11} "
            + (f"{'live wall ms':>12} " if args.live else "")
            + f"{'frames/s emu':>12} {'frames/s wall':>13} {'RTF wall':>8} {'RTF CPU':>8} "
            f"{'TPDOs':>11}")
    print(head)
    for link, rtt_emu, rtt_wall, live, _frames, fps_emu, fps_wall, cyc in rows:
        print(f"{link:7} {rtt_emu:10.3f} {rtt_wall:11.2f} "
              + (f"{live[0]:12.2f} " if live else "")
              + f"{fps_emu:12.0f} {fps_wall:13.0f} {cyc.realtime_factor:8.2f} "
              f"{cyc.cpu_realtime_factor:8.2f} {cyc.tpdos:5}/{6 * cyc.cycles:<5}")
    for link, _rtt_emu, _rtt_wall, live, _frames, _fps_emu, _fps_wall, cyc in rows:
        if live:
            print(f"live {link}: the server's largest lag behind the wall clock {live[1]:.0f} ms")
        if cyc.can_bits:
            per_cycle = cyc.can_bits / cyc.cycles
            print(f"CAN bus load at {1e12 / cyc.can_bit_time_ps / 1e3:.0f} kbit/s, 10 ms cycle, "
                  f"three boards: {cyc.can_bus_load:.1%} ({cyc.can_frames} frames, "
                  f"{cyc.can_bits} bits on the wire in {cyc.emulated_s:.3f} emulated s: "
                  f"{per_cycle:.0f} bits = {per_cycle * cyc.can_bit_time_ps / 1e9:.3f} ms per "
                  f"cycle; busy time SOF to end of intermission "
                  f"{cyc.can_busy_ps / (cyc.emulated_s * 1e12):.1%})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
