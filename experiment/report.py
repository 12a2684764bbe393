"""The run folder's content: ``summary.json``, ``timeseries.csv`` and the plots.

``summary.json`` top-level keys (issue 10, section 4, then more):

* ``max_cn`` (C.N. of the arm's commanded joints at each executed task point, the largest),
  ``cn_star``, ``cn_ok`` (max_cn <= cn_star);
* ``cooperation_points``: per point ``number``, ``index``, ``position_m`` [x, y, z], ``cause``,
  ``mode`` (the coordination mode of the move, "base_positions_arm") and ``mode_number`` (2),
  ``t_s``, ``errors_m`` {``mobile``, ``task``, ``mobile_task``: [x, y, z]} at the first period
  after the move, ``error_norms_m``, ``max_error_norms_m`` during the move, ``cn``,
  ``cn_planned`` (:meth:`hostpc.motion.RunMeasures.cooperation_points`);
* ``pen_error_rms_m``, ``pen_error_max_m``: distance of the drawn pen point from the commanded
  path over the drawing phases; ``mobile_tracking_error_max_m`` over the whole task;
* ``emulated_s`` (the robot's clock at the end, start-up included), ``wall_s``,
  ``realtime_factor`` (emulated / wall), ``cpu_s``, ``cpu_realtime_factor``;
* ``link``; ``boards`` {node: {``instructions`` (executed by the chip since power-on, those of
  skipped idle-loop iterations included), ``states``, ``idle_skipped_instructions``,
  ``idle_skipped_states`` (the part of each the emulator skipped exactly),
  ``servo_isr_worst_states`` (0x2010 read by SDO at the end)}}; ``frames`` {link: {``tx``,
  ``rx``[, ``segment``]}};
* ``status``, ``faults``, ``stop_errors``, ``stopped_safely``, ``emcy``; the options; the
  loop's counters; ``error_vs_cn`` (the paper's observation: the task robot's error against
  the C.N., at the cooperation points and over every drawing period in C.N. bins).

Floats are rounded to 9 decimals (nm, ns) so that equal runs give equal bytes.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from hostpc.motion import MODE_NUMBERS

#: Fields that depend on the wall clock (everything else is a function of the options).
WALL_TIME_KEYS = ("wall_s", "realtime_factor", "cpu_s", "cpu_realtime_factor")

DECIMALS = 9
CN_BINS = 8


def _clean(v):
    """JSON-ready: floats rounded, no NaN / -0.0, tuples as lists."""
    if isinstance(v, bool) or v is None or isinstance(v, (int, str)):
        return v
    if isinstance(v, float):
        if not math.isfinite(v):
            return None
        r = round(v, DECIMALS)
        return 0.0 if r == 0.0 else r
    if isinstance(v, (np.floating, np.integer)):
        return _clean(v.item())
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    raise TypeError(f"cannot write {type(v).__name__} to the summary")


def _corr(a, b) -> float | None:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 3 or np.std(a) == 0 or np.std(b) == 0:
        return None
    return float(np.corrcoef(a, b)[0, 1])


def _rank(a):
    a = np.asarray(a, float)
    order = np.argsort(a, kind="stable")
    r = np.empty(len(a))
    r[order] = np.arange(len(a))
    return r


def error_vs_cn(coops: list[dict], series: list[dict]) -> dict:
    """The task robot's (and the others') error against the C.N.: a table at the cooperation
    points with Pearson and Spearman correlations, and the drawing periods in C.N. bins."""
    table = [{"number": c["number"], "cn": c["cn"],
              "task_m": c["error_norms_m"]["task"],
              "mobile_m": c["error_norms_m"]["mobile"],
              "mobile_task_m": c["error_norms_m"]["mobile_task"]}
             for c in coops if c["error_norms_m"] is not None and c["cn"] is not None]
    out: dict = {"cooperation_points": table}
    if table:
        cn = [t["cn"] for t in table]
        task = [t["task_m"] for t in table]
        out["pearson_task_vs_cn"] = _corr(cn, task)
        out["spearman_task_vs_cn"] = _corr(_rank(cn), _rank(task))
    rows = [r for r in series if r.get("pen_path_dist_m") is not None and r.get("cn")]
    if rows:
        cn = np.array([r["cn"] for r in rows])
        task = np.array([r["task_err_m"] for r in rows])
        pen = np.array([r["pen_err_m"] for r in rows])
        out["drawing_periods"] = len(rows)
        out["pearson_task_vs_cn_all_periods"] = _corr(cn, task)
        lo, hi = float(cn.min()), float(cn.max())
        edges = np.linspace(lo, hi, CN_BINS + 1) if hi > lo else np.array([lo, lo + 1e-9])
        bins = []
        for i in range(len(edges) - 1):
            sel = (cn >= edges[i]) & ((cn < edges[i + 1]) | (i == len(edges) - 2))
            if not sel.any():
                continue
            bins.append({"cn_from": float(edges[i]), "cn_to": float(edges[i + 1]),
                         "periods": int(sel.sum()),
                         "task_mean_m": float(task[sel].mean()),
                         "task_median_m": float(np.median(task[sel])),
                         "task_max_m": float(task[sel].max()),
                         "mobile_task_mean_m": float(pen[sel].mean())})
        out["bins"] = bins
    return out


def build_summary(opts, cfg, plan, timeline, motion, ctl, result, *, emulated_s: float,
                  wall_s: float, cpu_s: float, boards: dict, frames: dict) -> dict:
    ms = motion.measures.summary()
    coops = []
    for c in ms["cooperation_points"]:
        c = dict(c)
        c["mode_number"] = MODE_NUMBERS[c["mode"]]
        coops.append(c)
    max_cn = ms["max_cn"]
    cn_star = float(plan.settings.cn_star)
    s = {
        "max_cn": max_cn,
        "cn_star": cn_star,
        "cooperation_points": coops,
        "pen_error_rms_m": ms["pen_error_rms_m"],
        "pen_error_max_m": ms["pen_error_max_m"],
        "mobile_tracking_error_max_m": ms["mobile_tracking_error_max_m"],
        "emulated_s": emulated_s,
        "wall_s": wall_s,
        "realtime_factor": emulated_s / wall_s if wall_s > 0 else None,
        "link": opts.link,
        "boards": boards,
        "frames": frames,
        # more
        "cpu_s": cpu_s,
        "cpu_realtime_factor": emulated_s / cpu_s if cpu_s > 0 else None,
        "status": result.status,
        "faults": list(result.faults),
        "stop_errors": list(result.stop_errors),
        "stopped_safely": result.stopped_safely,
        "emcy": list(result.emcy),
        "cn_ok": (max_cn <= cn_star + 1e-9) if max_cn is not None else None,
        "max_cn_planned": float(max(p.cn for p in plan.points)),
        "points_reached": ms["points_reached"],
        "points_total": len(plan.points),
        "pen_tracking_error_rms_m": ms["pen_tracking_error_rms_m"],
        "pen_tracking_error_max_m": ms["pen_tracking_error_max_m"],
        "mobile_tracking_error_rms_m": ms["mobile_tracking_error_rms_m"],
        "heading_error_max_rad": ms["heading_error_max_rad"],
        "error_vs_cn": error_vs_cn(coops, ctl.series),
        "options": {
            "correction": motion.settings.correction,
            "period_s": motion.settings.period_s,
            "gains": [motion.settings.gain_along_per_s, motion.settings.gain_lateral_per_m2,
                      motion.settings.gain_heading_per_s, motion.settings.gain_z_per_s],
            "arm_target": motion.settings.arm_target,
            "mode": plan.mode,
            "seed": opts.seed,
            "wheel_friction": opts.wheel_friction,
            "slip": opts.slip,
            "max_time_s": opts.max_time_s,
        },
        "task_s": float(timeline.total_s),
        "plan_time_s": result.plan_time_s,
        "startup_s": result.startup_s,
        "periods": result.periods,
        "late_periods": result.late_periods,
        "syncs_skipped": result.syncs_skipped,
        "arm_setpoints": result.arm_setpoints,
        "arm_velocity_sdo_writes": result.sdo_velocity_writes,
        "correction_failures": result.correction_failures,
        "saturated_periods": result.saturated_periods,
    }
    return _clean(s)


def write_summary(path: Path, summary: dict) -> None:
    path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.9g}"
    return str(v)


def write_series(path: Path, series: list[dict]) -> None:
    if not series:
        path.write_text("", encoding="utf-8")
        return
    fields = list(series[0])
    for row in series[1:]:
        for k in row:
            if k not in fields:
                fields.append(k)
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(fields)
        for row in series:
            w.writerow([_cell(row.get(k)) for k in fields])


def write_outputs(out_dir: Path, summary: dict, ctl, plan, motion, *, plots: bool = True
                  ) -> None:
    write_summary(out_dir / "summary.json", summary)
    write_series(out_dir / "timeseries.csv", ctl.series)
    if plots:
        from . import plots as p

        p.write_all(out_dir, summary, ctl.series, plan, motion)
