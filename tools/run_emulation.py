#!/usr/bin/env python3
"""Run the paper's experiment end to end: the host's main controller drives the emulated robot
(three instruction-level joint boards, the arm's stepper unit, the mechanics) over a link on
the rectangle task, and writes a run folder (summary.json, timeseries.csv, plots, can.log).

    python tools/run_emulation.py                      # shipped defaults over ISA
    python tools/run_emulation.py --link can --max-time 5 --out runs/can5

Thin: parses the options and calls experiment.run_experiment.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from experiment import ExperimentError, RunOptions, run_experiment  # noqa: E402
from hostpc.config import ConfigError, parse_override  # noqa: E402
from tools.cliargs import finite_float, nonnegative_int  # noqa: E402


def _gains(text: str) -> tuple[float, ...]:
    parts = [p for p in text.replace(",", " ").split() if p]
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"{text!r}: give four gains k_x,k_y,k_phi,k_z "
                                          "(e.g. 2,100,2,2)")
    return tuple(finite_float(p) for p in parts)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit code 2
        self.exit(2, f"run_emulation: {message}\n")


def parse_args(argv):
    ap = _Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--link", default="isa", choices=("isa", "can", "serial"),
                    help="the host's link to the boards (default isa; serial: the boards' "
                         "serial lines, the stepper unit over ISA)")
    ap.add_argument("--cn-star", type=finite_float, help="C.N.* of the task distribution "
                    "(default distribution.cn_star = 1.37)")
    ap.add_argument("--ts", type=finite_float, metavar="SECONDS",
                    help="the control period Ts in seconds (default 0.01)")
    ap.add_argument("--gains", type=_gains, metavar="KX,KY,KPHI,KZ",
                    help="base tracking gains (default 2,100,2,2)")
    ap.add_argument("--seed", type=nonnegative_int, default=0,
                    help="random seed (recorded; default 0)")
    ap.add_argument("--wheel-friction", type=finite_float, default=1.0, metavar="FACTOR",
                    help="disturbance: factor on the wheels' rolling resistance (default 1)")
    ap.add_argument("--slip", type=finite_float, default=0.0, metavar="RATIO",
                    help="disturbance: longitudinal wheel slip ratio, 0 .. 0.5 (default 0)")
    ap.add_argument("--no-correction", action="store_true",
                    help="turn the trajectory correction (re-solved arm IK) off")
    ap.add_argument("--max-time", type=finite_float, metavar="SECONDS",
                    help="stop after this many emulated seconds of the task")
    ap.add_argument("--out", type=Path, help="run folder (default runs/<timestamp>/)")
    ap.add_argument("-c", "--config", type=Path, help="TOML with overrides of "
                    "hostpc/defaults.toml")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override one configuration value (TOML syntax); repeatable")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        overrides = dict(parse_override(s) for s in args.set)
        opts = RunOptions(link=args.link, cn_star=args.cn_star, ts_s=args.ts, gains=args.gains,
                          seed=args.seed, wheel_friction=args.wheel_friction, slip=args.slip,
                          correction=not args.no_correction, max_time_s=args.max_time,
                          out=args.out, config=args.config, overrides=overrides,
                          progress=not args.no_progress, plots=not args.no_plots)
        outcome = run_experiment(opts)
    except (ExperimentError, ConfigError) as exc:
        print(f"run_emulation: {exc}", file=sys.stderr)
        return 2
    s = outcome.summary

    def mm(v):
        return "n/a" if v is None else f"{v * 1e3:.3f} mm"

    print(f"status {s['status']}" + (f": {'; '.join(s['faults'])}" if s["faults"] else ""))
    print(f"link {s['link']}, {s['emulated_s']:.2f} s emulated in {s['wall_s']:.1f} s wall "
          f"({s['realtime_factor']:.2f}x real time, {s['cpu_realtime_factor']:.2f}x per CPU s)")
    print(f"max C.N. {s['max_cn']} (C.N.* {s['cn_star']}); "
          f"{len(s['cooperation_points'])} cooperation points; "
          f"{s['points_reached']}/{s['points_total']} task points reached")
    print(f"pen error RMS {mm(s['pen_error_rms_m'])}, max {mm(s['pen_error_max_m'])}; "
          f"mobile tracking max {mm(s['mobile_tracking_error_max_m'])}")
    print(f"wrote {outcome.out_dir}/")
    return 0 if s["status"] in ("completed", "max_time") else 1


if __name__ == "__main__":
    sys.exit(main())
