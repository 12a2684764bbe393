"""The servo floor: the wall time the robot costs per emulated second with three joint boards
in Operation enabled and no host traffic at all (no SYNC, no RPDO, no SDO) -- what the
firmware's servo loop, the chip's peripherals and the motor plants cost on their own.

The boards are brought up and enabled by a short :func:`firmware_emu.robot_bench.run` (with
the servo gains the host's main controller writes), then the robot runs ``SECONDS``
emulated seconds untouched.  Prints the wall and CPU seconds per
emulated second and, per board, the states counted, the states executed (instruction by
instruction) and the states skipped by idle-loop skipping.  Asserts nothing.

Run:  .venv/bin/python bench/bench_servo_floor.py [SECONDS]   (default 1.0)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from firmware_emu import robot_bench  # noqa: E402
from firmware_emu.robot import EmulatedRobot  # noqa: E402
from hostpc.controller import LoopSettings  # noqa: E402
from tools.cliargs import positive_float  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seconds", nargs="?", type=positive_float, default=1.0,
                    help="emulated seconds to run untouched (default 1.0)")
    ap.add_argument("--link", default="isa", choices=("isa", "can", "serial"),
                    help="host link the boards are enabled over (default isa)")
    args = ap.parse_args()
    robot = EmulatedRobot(links=[args.link], stepper_unit=False)
    loop = LoopSettings()
    gains = {1: loop.wheel_gains, 2: loop.wheel_gains, 3: loop.screw_gains}
    robot_bench.run(0.3, link=args.link, robot=robot, gains=gains)  # enable, run a little
    before = {n: (b.chip.states, b.chip.cpu.skipped_states) for n, b in robot.boards.items()}
    wall0, cpu0 = time.perf_counter(), time.process_time()
    robot.run_for(args.seconds)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    print(f"{args.seconds:g} emulated s untouched, link {args.link}")
    print(f"wall s per emulated s: {wall / args.seconds:.3f}   "
          f"(CPU s per emulated s: {cpu / args.seconds:.3f})")
    print(f"{'board':>5} {'states':>12} {'executed':>12} {'skipped':>12}")
    for node, board in robot.boards.items():
        states = board.chip.states - before[node][0]
        skipped = board.chip.cpu.skipped_states - before[node][1]
        print(f"{node:>5} {states:>12} {states - skipped:>12} {skipped:>12}")


if __name__ == "__main__":
    main()
