#!/usr/bin/env python3
"""Benchmark the 8X9XBH core on a fixed instruction mix; print instructions/s, states/s and the
real-time ratio against a 12 MHz 8097BH (states per second / 4 000 000)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from firmware_emu.mcs96 import bench  # noqa: E402
from tools.cliargs import positive_int  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=positive_int, default=8_000_000,
                    help="emulated states per loop")
    ap.add_argument("--repeat", type=positive_int, default=3,
                    help="timed runs per loop (best is kept)")
    args = ap.parse_args(argv)
    print(f"{'loop':6} {'M instr/s':>10} {'M states/s':>11} {'x real time':>12} "
          f"{'states/instr':>13}")
    for r in bench.run(args.states, args.repeat):
        print(f"{r.name:6} {r.ips / 1e6:10.3f} {r.states_per_s / 1e6:11.3f} "
              f"{r.realtime_ratio:12.2f} {r.states / r.instructions:13.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
