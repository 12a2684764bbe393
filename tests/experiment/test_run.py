"""The experiment end to end on short runs (issue 10, sections 3-4): the run folder and its
summary, determinism, safe stops on injected faults, the CLI's errors.

Runs are short (well under a second of the task) and home the arm fast (a test override of
main_loop.arm_max_velocity_steps_s), so each costs seconds of wall time."""

import json
import math
import subprocess
import sys
from pathlib import Path

import can
import pytest

from experiment import RunOptions, prepare, run_experiment
from experiment.report import WALL_TIME_KEYS
from hostpc.controller import JOINT_NODES

ROOT = Path(__file__).resolve().parents[2]
FAST = {"main_loop.arm_max_velocity_steps_s": 3000}
ISSUE_KEYS = ("max_cn", "cn_star", "cooperation_points", "pen_error_rms_m", "pen_error_max_m",
              "mobile_tracking_error_max_m", "emulated_s", "wall_s", "realtime_factor", "link",
              "boards", "frames")


def _opts(tmp, **kw):
    kw.setdefault("max_time_s", 0.3)
    kw.setdefault("overrides", dict(FAST))
    return RunOptions(out=tmp, **kw)


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    outs = []
    for name in ("a", "b"):
        out = tmp_path_factory.mktemp(name)
        outs.append(run_experiment(_opts(out)))
    return outs


def _num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def test_a_short_run_writes_the_folder_with_every_summary_key(two_runs):
    out = two_runs[0].out_dir
    for name in ("summary.json", "timeseries.csv", "fig5_cn_along_path.png",
                 "fig6_cooperation_xz.png", "fig7_x_errors.png", "fig8_error_norms.png",
                 "pen_path.png", "error_vs_cn.png"):
        assert (out / name).stat().st_size > 0, name
    s = json.loads((out / "summary.json").read_text())
    for key in ISSUE_KEYS:
        assert key in s, key
    assert s["status"] == "max_time" and s["faults"] == [] and s["stopped_safely"]
    assert s["link"] == "isa" and s["cn_star"] == 1.37
    for key in ("emulated_s", "wall_s", "realtime_factor", "mobile_tracking_error_max_m"):
        assert _num(s[key]) and s[key] >= 0, key
    # 0.3 s of the task is inside the pre-positioning: no task point, no drawing yet
    assert s["max_cn"] is None and s["pen_error_rms_m"] is None
    assert s["points_reached"] == 0
    assert s["emulated_s"] > 0.3 + s["startup_s"] - 1e-6
    assert isinstance(s["cooperation_points"], list) and s["cooperation_points"]
    for c in s["cooperation_points"]:
        assert len(c["position_m"]) == 3 and all(_num(v) for v in c["position_m"])
        assert c["cause"] in ("out_of_reach", "joint_limit", "cn")
        assert c["mode"] == "base_positions_arm" and c["mode_number"] == 2
        assert c["errors_m"] is None     # not reached
    assert set(s["boards"]) == {"1", "2", "3"}
    for b in s["boards"].values():
        assert isinstance(b["servo_isr_worst_states"], int)
        assert 0 < b["servo_isr_worst_states"] <= 574   # the proven worst case
        assert isinstance(b["states"], int) and b["states"] > 0
        # MCS-96 instructions take 4 to 40-odd states; most of the time the main loop waits
        assert b["states"] // 45 < b["instructions"] < b["states"] // 4
        assert 0 < b["idle_skipped_instructions"] < b["instructions"]
        assert 0 < b["idle_skipped_states"] < b["states"]
    assert s["frames"]["isa"]["tx"] > 30 * 10 and s["frames"]["isa"]["rx"] > 30 * 7
    assert s["periods"] == 31 and s["late_periods"] == 0
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert len(rows) == 1 + 31
    assert rows[0].startswith("t_s,phase,point,base_cmd_x_m")


def test_the_robot_follows_the_plan_in_the_first_periods(two_runs):
    ctl = two_runs[0].controller
    last = ctl.series[-1]
    # the pre-positioning turns the base on the spot: it turned as planned, within 1 mrad
    assert abs(last["base_cmd_heading_rad"]) > 0.01
    assert abs(last["true_heading_rad"] - last["base_cmd_heading_rad"]) < 1e-3
    left, right = last["left_counts_s"], last["right_counts_s"]     # turning on the spot
    assert left * right < 0 and abs(left + right) <= 0.01 * abs(left)


def test_two_runs_with_the_same_options_give_the_same_summary(two_runs):
    a, b = (json.loads((r.out_dir / "summary.json").read_text()) for r in two_runs)
    for s in (a, b):
        for key in WALL_TIME_KEYS:
            s.pop(key)
    assert json.dumps(a) == json.dumps(b)
    ta, tb = ((r.out_dir / "timeseries.csv").read_bytes() for r in two_runs)
    assert ta == tb


def test_the_stepper_units_emcy_stops_the_robot_safely(tmp_path):
    setup = prepare(_opts(tmp_path, max_time_s=0.5))
    ctl, robot = setup.controller, setup.robot
    fired = []

    def inject(res, row):
        if res.t_s >= 0.2 and not fired:
            robot.stepper.inject_fault(2, 0x2310)
            fired.append(res.t_s)

    ctl.on_period = inject
    out = run_experiment(setup.opts, setup)
    s = out.summary
    assert fired and s["status"] == "fault"
    assert any("node 4" in f and "EMCY" in f for f in s["faults"])
    assert s["plan_time_s"] < 0.3
    assert any(e["node"] == 4 and e["code"] == "0x2310" for e in s["emcy"])
    assert s["stopped_safely"], s["stop_errors"]
    t = robot.scheduler.now
    for node in JOINT_NODES:      # every drive switched off, the wheels and screw at rest
        assert ctl.master.node(node).values[(0x6041, 0)] & 0x4F == 0x40
    assert abs(robot.plant.left.output_speed_rad_s(t)) < 1e-3
    assert abs(robot.plant.right.output_speed_rad_s(t)) < 1e-3


class _SilentNode(can.BusABC):
    """The host's bus with every frame from ``node`` lost after ``after_s`` (a board that
    stops answering)."""

    def __init__(self, inner, clock, node, after_s):
        super().__init__(channel="silent")
        self.inner, self.clock, self.node, self.after_s = inner, clock, node, after_s

    def send(self, msg, timeout=None):
        self.inner.send(msg, timeout)

    def recv(self, timeout=None):
        deadline = None if timeout is None else self.clock.now() + timeout
        while True:
            left = None if deadline is None else max(0.0, deadline - self.clock.now())
            msg = self.inner.recv(left)
            if msg is None:
                return None
            if (msg.arbitration_id & 0x7F) != self.node or self.clock.now() < self.after_s:
                return msg
            if left == 0.0:
                return None

    def _recv_internal(self, timeout):
        return self.recv(timeout), True

    def shutdown(self):
        self.inner.shutdown()
        super().shutdown()


def test_a_board_that_stops_answering_stops_the_robot(tmp_path):
    holder = {}

    def wrap(bus):
        holder["bus"] = _SilentNode(bus, None, 2, math.inf)
        return holder["bus"]

    setup = prepare(_opts(tmp_path, max_time_s=0.6), wrap_bus=wrap)
    silent = holder["bus"]
    silent.clock = setup.robot.clock
    ctl = setup.controller

    def arm(res, row):
        if res.t_s >= 0.2 and silent.after_s == math.inf:
            silent.after_s = setup.robot.clock.now()

    ctl.on_period = arm
    s = run_experiment(setup.opts, setup).summary
    assert s["status"] == "fault"
    assert any("node 2 TPDO1" in f for f in s["faults"]), s["faults"]
    assert s["plan_time_s"] < 0.25
    assert not s["stopped_safely"]
    assert any(e.startswith("node 2 disable") for e in s["stop_errors"])
    for node in (1, 3):
        assert ctl.master.node(node).values[(0x6041, 0)] & 0x4F == 0x40
    t = setup.robot.scheduler.now
    setup.robot.run_for(0.1)       # node 2 stops itself: no RPDO within its 50 ms
    assert setup.robot.boards[2] is not None
    assert abs(setup.robot.plant.right.output_speed_rad_s(t + 10**11)) < 0.05


def test_a_can_run_writes_a_candump_log(tmp_path):
    s = run_experiment(_opts(tmp_path, link="can", max_time_s=0.1, plots=False)).summary
    assert s["status"] == "max_time" and s["stopped_safely"]
    lines = (tmp_path / "can.log").read_text().splitlines()
    assert len(lines) == s["frames"]["can"]["segment"] > 100
    assert lines[0].startswith("(") and " can0 " in lines[0]
    assert any(" can0 080#" in ln for ln in lines)      # SYNC


# -- the command line ---------------------------------------------------------------------

def _cli(*args):
    return subprocess.run([sys.executable, str(ROOT / "tools" / "run_emulation.py"), *args],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)


@pytest.mark.parametrize("args, words", [
    (["--link", "usb"], "invalid choice"),
    (["--ts", "abc"], "not a number"),
    (["--ts", "5"], "controller.period_s"),
    (["--gains", "1,2"], "four gains"),
    (["--slip", "0.9"], "slip"),
    (["--max-time", "-1"], "max_time"),
    (["--set", "main_loop.settle_s=-1"], "main_loop.settle_s"),
])
def test_bad_options_give_one_clear_line_and_exit_code_2(args, words, tmp_path):
    p = _cli(*args, "--out", str(tmp_path / "x"))
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("run_emulation: ") and words in lines[0]


def test_an_out_folder_that_cannot_be_made_is_a_clear_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    p = _cli("--out", str(blocker / "run"), "--max-time", "0.1")
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "cannot create the folder" in p.stderr


def test_the_controller_imports_nothing_of_the_emulator():
    code = ("import sys, hostpc.controller; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'firmware_emu'))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                       timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


def test_a_serial_run_reaches_the_stepper_unit_over_isa(tmp_path):
    s = run_experiment(_opts(tmp_path, link="serial", max_time_s=0.2, plots=False)).summary
    assert s["status"] == "max_time" and s["stopped_safely"], (s["faults"], s["stop_errors"])
    assert s["options"]["period_s"] == 0.02 and s["periods"] == 11
    assert s["link"] == "serial" and set(s["frames"]) == {"serial", "isa"}
    assert s["frames"]["serial"]["rx"] > 0 and s["frames"]["isa"]["rx"] > 0
    assert s["late_periods"] == 0


def test_wheel_slip_is_invisible_to_the_odometry(tmp_path, two_runs):
    """With 5 % slip the base turns 5 % less than the encoders say: the true heading falls
    behind the plan while the odometry's does not (the controller cannot see it)."""
    out = run_experiment(_opts(tmp_path, slip=0.05, wheel_friction=2.0, plots=False))
    s, ctl = out.summary, out.controller
    assert s["options"]["slip"] == 0.05 and (tmp_path / "plant_disturbance.toml").exists()
    last = ctl.series[-1]
    turned = abs(last["true_heading_rad"])
    assert abs(turned / abs(last["base_heading_rad"]) - 0.95) < 0.01
    assert abs(last["base_heading_rad"] - last["base_cmd_heading_rad"]) < 1e-3
    clean = two_runs[0].summary["heading_error_max_rad"]
    assert s["heading_error_max_rad"] > 5 * clean


def test_the_cn_of_each_row_is_the_same_computed_at_once_or_at_the_end(two_runs, tmp_path):
    # no on_period: the series gets its C.N. in one vectorised call at the end of the run;
    # with one, each row has it when the callback sees it; the numbers are the same
    setup = prepare(_opts(tmp_path))
    seen = []
    setup.controller.on_period = lambda res, row: seen.append(row["cn"])
    eager = run_experiment(setup.opts, setup)
    deferred = two_runs[0]
    a, b = deferred.controller.series, eager.controller.series
    assert len(a) == len(b) > 20
    assert [list(r) for r in a] == [list(r) for r in b]  # the same columns, in order
    assert [r["cn"] for r in a] == [r["cn"] for r in b] == seen
    assert all(isinstance(r["cn"], float) and r["cn"] >= 1.0 for r in a)
    assert ((deferred.out_dir / "timeseries.csv").read_bytes()
            == (eager.out_dir / "timeseries.csv").read_bytes())
