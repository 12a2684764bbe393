"""Paths, base motions (nonholonomic), time laws and the feedback correction."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hostpc.kinematics import BasePose, MobileBase, TaskRobot, pen_position, wrap_angle
from hostpc.trajectory import (
    PAPER_RECTANGLE_M,
    Leg,
    MotionLimits,
    Trapezoid,
    corrected_arm_target,
    leg_twist,
    path_time_law,
    plan_base_motion,
    polyline_path,
    time_leg,
)

ROBOT = TaskRobot()
BASE = MobileBase()
LIMITS = MotionLimits()


@given(st.floats(0.003, 0.05))
def test_rectangle_path_has_the_corners_and_no_step_longer_than_the_spacing(h):
    path = polyline_path(PAPER_RECTANGLE_M, h)
    steps = np.linalg.norm(np.diff(path.points_m, axis=0), axis=1)
    assert np.all(steps <= h + 1e-12)
    corners = path.points_m[path.vertex]
    np.testing.assert_allclose(corners, PAPER_RECTANGLE_M, atol=1e-12)
    assert path.arc_m[-1] == pytest.approx(0.30 + 0.43 + 0.60 + 0.43 + 0.30)
    np.testing.assert_allclose(np.diff(path.arc_m), steps, atol=1e-12)
    # steps are equal within each edge
    for e in range(5):
        s = steps[path.edge[1:] == e]
        assert np.ptp(s) < 1e-12


def test_paper_spacing_gives_167_points():
    path = polyline_path(PAPER_RECTANGLE_M, 0.0125)
    assert len(path) == 1 + 24 + 35 + 48 + 35 + 24


coords = st.floats(-2, 2)
poses = st.builds(BasePose, coords, coords, st.floats(-4, 4), st.floats(-0.3, 0.3))


def sample_motion_in_time(motion, dt=0.01):
    """(t, pose) along the timed legs of a motion."""
    out, t0 = [], 0.0
    for leg in motion.legs:
        tl = time_leg(leg, LIMITS, t0)
        ts = np.arange(t0, t0 + tl.duration_s, dt)
        # (arange may end on the leg's end by rounding: that instant is the next leg's start)
        ts = ts[ts < t0 + tl.duration_s - 1e-12]
        for t in ts:
            out.append((t, leg.pose_at(float(tl.fraction_at(t)))))
        t0 += tl.duration_s
    return out


@settings(max_examples=60)
@given(poses, poses)
def test_base_motion_reaches_the_goal_without_moving_sideways(start, goal):
    motion = plan_base_motion(start, goal)
    end = motion.end
    assert end.x_m == pytest.approx(goal.x_m, abs=1e-9)
    assert end.y_m == pytest.approx(goal.y_m, abs=1e-9)
    assert end.z_m == pytest.approx(goal.z_m, abs=1e-9)
    assert wrap_angle(end.heading_rad - goal.heading_rad) == pytest.approx(0.0, abs=1e-9)
    assert len(motion.legs) <= 3
    # constraint (1) along the motion, from finite differences of the timed poses
    samples = sample_motion_in_time(motion, dt=0.02)
    for (t_a, a), (t_b, b) in zip(samples[:-1], samples[1:], strict=True):
        if t_b - t_a > 0.021:
            continue
        xd, yd = (b.x_m - a.x_m) / (t_b - t_a), (b.y_m - a.y_m) / (t_b - t_a)
        phi = 0.5 * (a.heading_rad + b.heading_rad)
        assert abs(BASE.nonholonomic_residual(phi, xd, yd)) < 1e-9


@given(poses, poses)
def test_base_legs_respect_the_base_limits(start, goal):
    for leg in plan_base_motion(start, goal).legs:
        tl = time_leg(leg, LIMITS)
        ts = np.linspace(0, tl.duration_s, 101)
        v, w, zd = leg_twist(tl, ts)
        assert np.all(np.abs(v) <= LIMITS.base_speed_m_s + 1e-9)
        assert np.all(np.abs(w) <= LIMITS.base_turn_rate_rad_s + 1e-9)
        assert np.all(np.abs(zd) <= LIMITS.screw_speed_m_s + 1e-9)
        # wheel rates from (2)-(3) are consistent with the twist
        right, left = BASE.wheel_rates_from_twist(v, w)
        v2, w2 = BASE.twist_from_wheel_rates(right, left)
        np.testing.assert_allclose(v2, v, atol=1e-12)


def test_sideways_goal_needs_turns():
    motion = plan_base_motion(BasePose(), BasePose(0.0, 0.2, 0.0, 0.0))
    kinds = ["turn" if leg.turn_rad else "drive" for leg in motion.legs]
    assert kinds == ["turn", "drive", "turn"]
    assert abs(motion.legs[0].turn_rad) == pytest.approx(math.pi / 2)
    straight = plan_base_motion(BasePose(), BasePose(-0.3, 0.0, 0.0, 0.1))
    assert len(straight.legs) == 1 and straight.legs[0].drive_m == pytest.approx(-0.3)
    assert straight.legs[0].lift_m == pytest.approx(0.1)


def test_a_leg_cannot_drive_and_turn_at_once():
    with pytest.raises(ValueError):
        Leg(BasePose(), drive_m=0.1, turn_rad=0.1)


@given(st.floats(0.0, 5.0), st.floats(0.01, 2.0), st.floats(0.01, 3.0))
def test_trapezoid_profile(distance, v_max, a_max):
    tr = Trapezoid.plan(distance, v_max, a_max)
    T = tr.duration
    assert float(tr.position(T)) == pytest.approx(distance, abs=1e-9)
    assert float(tr.position(0.0)) == 0.0
    ts = np.linspace(0, T, 401)
    v = tr.velocity(ts)
    assert np.all(v <= v_max + 1e-9) and np.all(v >= -1e-12)
    if T > 0:
        acc = np.diff(v) / np.diff(ts)
        assert np.all(np.abs(acc) <= a_max * (1 + 1e-6) + 1e-9)
        # position is the integral of velocity (trapezoidal rule: exact but at the kinks)
        s = tr.position(ts)
        dt = ts[1] - ts[0]
        np.testing.assert_allclose(np.diff(s), 0.5 * (v[1:] + v[:-1]) * dt,
                                   atol=a_max * dt * dt / 4 + 1e-12)
        # time_at inverts position
        np.testing.assert_allclose(tr.position(tr.time_at(s)), s, atol=1e-9)
        # minimum time: no faster rest-to-rest profile within the limits exists
        t_min = max(2 * math.sqrt(distance / a_max), distance / v_max + v_max / a_max)
        t_tri = 2 * math.sqrt(distance / a_max)
        assert T == pytest.approx(t_tri if distance <= v_max**2 / a_max else t_min)


def test_path_time_law_keeps_every_axis_within_its_limits():
    s = np.linspace(0, 0.3, 25)
    X = np.column_stack([np.sin(10 * s), 2 * s, np.zeros_like(s)])
    v_ax, a_ax = np.array([0.5, 0.1, 1.0]), np.array([1.0, 0.1, 1.0])
    law = path_time_law(s, X, v_ax, a_ax, v_s_max=0.2, a_s_max=0.5)
    slope = np.max(np.abs(np.diff(X, axis=0)) / np.diff(s)[:, None], axis=0)
    assert law.v_peak <= 0.2 + 1e-12
    assert np.all(slope * law.v_peak <= v_ax + 1e-12)
    assert np.all(slope * law.accel <= a_ax + 1e-12)
    assert law.v_peak == pytest.approx(0.05)       # the 2 s axis at 0.1 per s binds


def test_corrected_arm_target_compensates_a_measured_base_error():
    planned = BasePose(0.0, 0.11, 0.0, 0.2)
    pen = np.array([0.05, 0.44, 0.40])
    nominal = corrected_arm_target(ROBOT, pen, planned)
    assert nominal.ok
    measured = BasePose(0.004, 0.108, 0.01, 0.198)   # a few mm and 0.6 deg off
    corrected = corrected_arm_target(ROBOT, pen, measured)
    assert corrected.ok
    assert not np.allclose(corrected.q, nominal.q)
    np.testing.assert_allclose(pen_position(ROBOT, measured, corrected.q), pen, atol=1e-12)
    # with the uncorrected joints the pen would miss by about the base error
    miss = np.linalg.norm(pen_position(ROBOT, measured, nominal.q) - pen)
    assert miss > 0.002


def test_corrected_arm_target_reports_when_the_error_cannot_be_absorbed():
    res = corrected_arm_target(ROBOT, [0.0, 0.44, 0.4], BasePose(0.0, -0.2, 0.0, 0.2))
    assert not res.ok and res.cause == "out_of_reach"


def test_a_vanishing_lift_is_timed_as_no_move():
    # hypothesis found it: a denormal z change made every speed limit infinite
    legs = plan_base_motion(BasePose(0.0, 0.0, 0.0, 0.0),
                            BasePose(0.0, 0.0, 0.0, 2.2250738585e-313)).legs
    for leg in legs:
        assert time_leg(leg, LIMITS).law.duration == 0.0
