"""Cost of the main controller's motion core (hostpc.motion) per period, in wall time.

Prints figures; asserts nothing.  The shipped plan (the paper's rectangle) is run to its end
with the shipped [controller] settings against an ideal robot written out here (wheels and
screw at the commanded counts/s one period late, integer encoder counts, the arm at its
targets), so the figure is the controller's own cost.  Then each piece of a period is timed
alone over the same references.

Run:  .venv/bin/python bench/bench_motion.py [--repeat N]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from hostpc.config import load_config  # noqa: E402
from hostpc.motion import MotionController  # noqa: E402
from hostpc.planner import plan_from_config  # noqa: E402
from tools.cliargs import positive_int  # noqa: E402


def run_once(plan, timeline, cfg):
    mc = MotionController(plan, timeline, cfg.robot(), cfg.base(), cfg.stepper(),
                          cfg.controller())
    ts = mc.settings.period_s
    counts = [0.0, 0.0, 0.0]
    in_force = (0, 0, 0)
    steps = None
    mc.start(0, 0, 0)
    n = int(math.ceil(mc.end_s / ts)) + 1
    t0 = time.perf_counter()
    for k in range(n):
        res = mc.step(k * ts, *(math.floor(c) for c in counts), steps)
        w = res.wheels
        counts = [c + v * ts for c, v in zip(counts, in_force, strict=True)]
        in_force = (w.left_counts_s, w.right_counts_s, w.screw_counts_s)
        steps = res.arm.steps
    return time.perf_counter() - t0, n, mc


def time_pieces(mc, n):
    """Each piece alone, over n periods of the plan (best of the pieces' own loops)."""
    ts = mc.settings.period_s
    traj, tracker, arm, measures = mc.trajectory, mc.tracker, mc.arm, mc.measures
    refs = [traj.at(k * ts) for k in range(n)]
    out = {}
    t0 = time.perf_counter()
    for k in range(n):
        traj.at(k * ts)
    out["reference at(t)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for k in range(n):
        traj.base_at(k * ts)
    out["reference base_at(t)"] = time.perf_counter() - t0
    odo = mc.odometry
    odo.reset(0, 0, 0)
    t0 = time.perf_counter()
    for k in range(n):
        odo.update(7 * k, 9 * k, 3 * k)
    out["odometry update"] = time.perf_counter() - t0
    tracker.reset()
    t0 = time.perf_counter()
    for k, r in enumerate(refs):
        tracker.command(k * ts, r.base)
    out["tracker command"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for r in refs:
        arm.targets(r, r.base)
    out["arm targets (correction)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for r in refs:
        measures.record(r, r.base, r.q_rad, r.q_rad)
    out["measures record"] = time.perf_counter() - t0
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=positive_int, default=3, help="timed runs (best is kept)")
    args = ap.parse_args(argv)
    cfg = load_config()
    plan, timeline = plan_from_config(cfg)
    best = None
    for _ in range(args.repeat):
        wall, n, mc = run_once(plan, timeline, cfg)
        best = wall if best is None else min(best, wall)
    ts = mc.settings.period_s
    per = best / n
    s = mc.measures.summary()
    print(f"plan: {timeline.total_s:.1f} s emulated, {n} periods of {ts * 1e3:g} ms")
    print(f"whole run: {best:.3f} s wall, {per * 1e6:.1f} us per period, "
          f"{per / ts * 100:.2f} % of real time at Ts")
    print(f"(ideal robot) pen error RMS {s['pen_error_rms_m'] * 1e3:.3f} mm, "
          f"max {s['pen_error_max_m'] * 1e3:.3f} mm; "
          f"base tracking max {s['mobile_tracking_error_max_m'] * 1e3:.4f} mm")
    print(f"{'piece':28} {'us/period':>10}")
    for name, t in time_pieces(mc, n).items():
        print(f"{name:28} {t / n * 1e6:10.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
