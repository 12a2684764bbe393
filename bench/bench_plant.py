"""Cost of the motor plant in Python time per emulated millisecond.

Prints figures; asserts nothing.  Scenarios, each for one wheel drive with the shipped
defaults, over 2 emulated seconds:

- coast: constant voltage, the drive advanced once per emulated millisecond;
- pd-1khz: a new voltage every 1 ms (a 1 kHz PD loop) and the encoder, current and speed
  read once per millisecond at off-grid times (what a board does);
- reversing: the voltage reverses every 20 ms, so the shaft keeps crossing zero speed
  (friction switching, the expensive path);
- base: both wheels and the pose (the body fed at every grid point), pose read every 1 ms.

Run:  .venv/bin/python bench/bench_plant.py [--grid-us N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from firmware_emu.plant import RobotPlant, load_config  # noqa: E402
from tools.cliargs import positive_int  # noqa: E402

MS = 1_000_000_000  # ps


def _plant(grid_us: int | None) -> RobotPlant:
    over = {"solver": {"grid_step_ps": grid_us * 1_000_000}} if grid_us else None
    return RobotPlant(load_config(overrides=over))


def coast(p: RobotPlant, n_ms: int) -> None:
    d = p.left
    d.set_voltage(0, 12.0)
    for k in range(1, n_ms + 1):
        d.advance_to(k * MS)


def pd_1khz(p: RobotPlant, n_ms: int) -> None:
    d = p.left
    for k in range(n_ms):
        t = k * MS + 123_456_789
        d.encoder_count(t)
        d.current_A(t + 5_000_000)
        d.motor_speed_rad_s(t + 5_000_000)
        d.set_voltage(t + 20_000_000, 10.0 + (k % 7) * 0.5)


def reversing(p: RobotPlant, n_ms: int) -> None:
    d = p.left
    for k in range(n_ms):
        t = k * MS + 123_456_789
        d.encoder_count(t)
        d.set_voltage(t, 6.0 if (k // 20) % 2 else -6.0)


def base(p: RobotPlant, n_ms: int) -> None:
    p.left.set_voltage(0, 10.0)
    p.right.set_voltage(0, 11.0)
    for k in range(1, n_ms + 1):
        p.base.pose(k * MS)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid-us", type=positive_int, default=None,
                    help="override solver.grid_step_ps")
    ap.add_argument("--ms", type=positive_int, default=2000,
                    help="emulated milliseconds per scenario")
    args = ap.parse_args()
    grid = _plant(args.grid_us).left.grid_step_ps
    print(f"grid step {grid / 1e6:g} us, {args.ms} emulated ms per scenario")
    for fn in (coast, pd_1khz, reversing, base):
        best = float("inf")
        for _ in range(3):
            p = _plant(args.grid_us)
            t0 = time.perf_counter()
            fn(p, args.ms)
            best = min(best, time.perf_counter() - t0)
        print(f"  {fn.__name__:10s} {best / args.ms * 1e6:7.2f} us of Python per emulated ms")


if __name__ == "__main__":
    main()
