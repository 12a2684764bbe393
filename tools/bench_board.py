#!/usr/bin/env python3
"""Benchmark one joint board (N8097BH + H-bridge + motor plant) running a 1 kHz PD firmware;
print the wall time per emulated second and the real-time factor, with busy-wait skipping on
and off (both runs must end in the same state); with --observe also a run with listeners
attached (board.observe), which must end in the same state too."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from firmware_emu.board import bench  # noqa: E402
from tools.cliargs import positive_float  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=positive_float, default=5.0, help="emulated seconds per run")
    ap.add_argument("--observe", action="store_true",
                    help="also run with listeners on the counter, the PWM and the bridge pins")
    args = ap.parse_args(argv)
    results = [bench.run(args.seconds, skip) for skip in (True, False)]
    if args.observe:
        results.append(bench.run(args.seconds, True, observe=True))
    print(f"{'skipping':16} {'wall s / emulated s':>20} {'x real time':>12} {'skipped':>8}")
    for r in results:
        label = ("on" if r.skip else "off") + (", observed" if r.observed else "")
        print(f"{label:16} {r.wall_s / r.emulated_s:20.4f} "
              f"{r.realtime_factor:12.1f} {r.skipped_states / r.states:8.1%}")
    on = results[0]
    same = all((r.states, r.final_count, r.final_speed_rad_s) == (
        on.states, on.final_count, on.final_speed_rad_s) for r in results)
    print(f"final state identical in every run: {same} (encoder {on.final_count}, "
          f"reference {on.final_reference}, motor {on.final_speed_rad_s:.3f} rad/s)")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
