#!/usr/bin/env python3
"""Closed loop on one joint: a velocity step and a velocity ramp in CSV mode, tracked by the
joint firmware's PD servo on the emulated board and motor; print rise time, overshoot,
settling time and steady-state velocity error (optionally write the samples as CSV)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from firmware_emu.closed_loop import run_closed_loop  # noqa: E402
from firmware_emu.errors import EmulationError  # noqa: E402


def _gains(text: str) -> tuple[int, ...]:
    try:
        gains = tuple(int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give three integers KP,KD,SHIFT") from None
    if len(gains) != 3:
        raise argparse.ArgumentTypeError(f"{text!r}: give three integers KP,KD,SHIFT")
    return gains


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", type=int, default=20_000, help="counts/s (default 20000)")
    ap.add_argument("--ramp-ms", type=float, default=200.0, help="the ramp's rise time")
    ap.add_argument("--duration", type=float, default=0.6, help="emulated s after the command")
    ap.add_argument("--link", default="isa", choices=("isa", "can", "serial"))
    ap.add_argument("--node", type=int, default=1, choices=(1, 2, 3))
    ap.add_argument("--gains", type=_gains, metavar="KP,KD,SHIFT",
                    help="servo gains written to 2001H-2003H first (default: the firmware's "
                         "20,480,4; the host's main controller writes 20,480,6 to the z screw)")
    ap.add_argument("--csv", metavar="PREFIX", help="write PREFIX-step.csv and PREFIX-ramp.csv")
    args = ap.parse_args(argv)
    try:
        results = [run_closed_loop(kind, args.target, ramp_s=args.ramp_ms / 1000,
                                   duration_s=args.duration, link=args.link, node=args.node,
                                   gains=args.gains)
                   for kind in ("step", "ramp")]
    except EmulationError as exc:
        print(f"closed_loop: {exc}", file=sys.stderr)
        return 2
    print(f"node {args.node} over {args.link}, target {args.target} counts/s, 10 ms SYNC cycle, "
          "speed = the plant's motor shaft, sampled every 1 ms")
    for r in results:
        f = r.figures
        line = (f"{r.kind:5}: rise (10-90 %) {f['rise_s'] * 1e3:6.1f} ms, overshoot "
                f"{f['overshoot_pct']:5.1f} %, settling (2 %) {f['settle_s'] * 1e3:6.1f} ms, "
                f"steady-state error {f['steady_error']:+8.2f} counts/s "
                f"({f['steady_error_pct']:+.4f} %), ripple {f['steady_ripple']:.0f} counts/s rms")
        if "ramp_lag_max" in f:
            line += f", largest lag behind the ramp {f['ramp_lag_max']:.0f} counts/s"
        print(line)
        if args.csv:
            path = Path(f"{args.csv}-{r.kind}.csv")
            path.write_text(r.csv())
            print(f"       samples: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
