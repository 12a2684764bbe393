#!/usr/bin/env python3
"""Benchmark the robot: three joint boards with the joint firmware in Operation enabled, a
SYNC + RPDO + TPDO exchange every 10 ms over a link, motors running, the servo gains the host
writes (hostpc [main_loop] wheel_gains, screw_gains); print emulated seconds
per wall second and per CPU second, with idle skipping on and off (the final state must be
identical)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from firmware_emu import robot_bench  # noqa: E402
from hostpc.controller import LoopSettings  # noqa: E402
from tools.cliargs import positive_float  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=positive_float, default=3.0, help="emulated seconds per run")
    ap.add_argument("--link", default="isa", choices=("isa", "can", "serial"),
                    help="the host's link")
    ap.add_argument("--period-ms", type=positive_float, default=10.0, help="the host's cycle")
    ap.add_argument("--no-off", action="store_true", help="skip the run with skipping off")
    ap.add_argument("--exits", action="store_true",
                    help="one more run (untimed) counting each core's accesses to the SFR "
                         "window and to external devices: the calls out of the core")
    args = ap.parse_args(argv)
    loop = LoopSettings()  # the servo gains the host's main controller writes
    gains = {1: loop.wheel_gains, 2: loop.wheel_gains, 3: loop.screw_gains}
    runs = [robot_bench.run(args.seconds, True, args.link, args.period_ms / 1000, gains=gains)]
    if not args.no_off:
        runs.append(robot_bench.run(args.seconds, False, args.link, args.period_ms / 1000,
                                    gains=gains))
    print(f"link {args.link}, cycle {args.period_ms} ms, {runs[0].cycles} cycles, "
          f"{runs[0].tpdos} TPDOs received")
    print(f"{'skipping':9} {'x real time (wall)':>19} {'x real time (CPU)':>18} {'skipped':>8}")
    for r in runs:
        print(f"{'on' if r.skip else 'off':9} {r.realtime_factor:19.2f} "
              f"{r.cpu_realtime_factor:18.2f} {r.skipped_fraction:8.1%}")
    r = runs[0]
    ran = sum(i - k for i, k in r.instructions.values())
    per_s = 1e3 * r.emulated_s
    print("instructions per emulated second, per board (of which the emulator ran, the rest "
          "skipped exactly): " + ", ".join(f"node {n} {i / per_s:.0f} k ({(i - k) / per_s:.0f} k)"
                                           for n, (i, k) in r.instructions.items()))
    print(f"instructions the emulator ran: {ran / r.cpu_s / 1e6:.2f} M per CPU second "
          "(peripherals, plant and host included)")
    print("entries into the core per emulated second, per board (run slices and interrupt "
          "entries; of which interrupts): " + ", ".join(
              f"node {n} {s / r.emulated_s / 1e3:.1f} k ({i / r.emulated_s / 1e3:.1f} k)"
              for n, (i, s) in r.entries.items()))
    if args.exits:
        counted = robot_bench.run(args.seconds, True, args.link, args.period_ms / 1000,
                                  gains=gains, count_exits=True)
        per_k = 1e3 * counted.emulated_s
        parts = []
        for (n, (sfr, ext)), (i, k) in zip(counted.exits.items(), counted.instructions.values(),
                                           strict=True):
            calls = sfr + ext + counted.entries[n][1]
            parts.append(f"node {n} {(sfr + ext) / per_k:.1f} k ({sfr / per_k:.1f} + "
                         f"{ext / per_k:.1f} k), {(i - k) / calls:.1f}")
        print("calls out of the core per emulated second, per board (SFR window + external "
              "devices), and instructions run per such call or entry: " + ", ".join(parts))
        if counted.digest != r.digest:
            print("the counted run's final state differs from the timed run's")
            return 1
    print(f"final state digest: {runs[0].digest[:16]}")
    if len(runs) == 2:
        same = runs[0].digest == runs[1].digest
        print(f"final state identical with skipping on and off: {same}")
        return 0 if same else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
