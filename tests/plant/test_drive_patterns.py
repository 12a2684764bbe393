"""Query-pattern independence, determinism and causality of the lazily evaluated drives."""

import dataclasses
import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_emu.plant import (
    PlantError,
    RobotPlant,
    ScrewDrive,
    WheelDrive,
    default_config,
    load_config,
)

MS = 1_000_000_000
CFG = default_config()
BACKLASH_CFG = load_config(overrides={"wheel_gearbox": {"backlash_rad": 0.02}})
# A back-drivable screw (ball-screw-like friction): falls under gravity onto its lower stop.
FALLING_CFG = load_config(overrides={"screw": {"friction_coefficient": 0.01}})


def snapshot(d, t):
    s = d.state(t)
    return (dataclasses.astuple(s), d.encoder_count(t), d.output_speed_rad_s(t))


def run(make, inputs, extra_queries, checks):
    """Apply ``inputs`` [(t, V)], answer ``extra_queries`` and return the snapshots at
    ``checks``, everything in time order (queries before an input at the same time)."""
    d = make()
    timeline = sorted([(t, 0, None) for t in extra_queries] + [(t, 0, "c") for t in checks]
                      + [(t, 1, v) for t, v in inputs], key=lambda e: (e[0], e[1]))
    out = []
    for t, kind, v in timeline:
        if kind == 1:
            d.set_voltage(t, v)
        elif v == "c":
            out.append(snapshot(d, t))
        else:
            d.state(t)
    return out


def random_inputs(seed, n, t_end, vmax=24.0):
    rng = random.Random(seed)
    times = sorted(rng.randrange(0, t_end) for _ in range(n))
    levels = [vmax, -vmax, 0.0, 0.3, -0.3, 6.0, -6.0, 0.05]
    return [(t, rng.choice(levels) if rng.random() < 0.5 else rng.uniform(-vmax, vmax))
            for t in times]


SCENARIOS = {
    "wheel": lambda: WheelDrive(CFG),
    "wheel-backlash": lambda: WheelDrive(BACKLASH_CFG),
    "screw": lambda: ScrewDrive(CFG),
    "screw-falling": lambda: ScrewDrive(FALLING_CFG),
}


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_dense_and_sparse_queries_give_identical_results(name):
    t_end = 3_000 * MS
    inputs = random_inputs(7, 120, t_end)
    checks = list(range(0, t_end, 50 * MS))
    rng = random.Random(3)
    dense = sorted(rng.randrange(0, t_end) for _ in range(20_000))
    a = run(SCENARIOS[name], inputs, dense, checks)
    b = run(SCENARIOS[name], inputs, [], checks)
    c = run(SCENARIOS[name], inputs, list(range(0, t_end, 250_000_001)), checks)
    assert a == b == c  # identical, not merely close
    modes = {s[0][5] for s in a}
    assert 0 in modes and len(modes) > 1  # the scenario really switches


def servo_like_inputs(seed, t_end):
    """A servo loop's pattern: one voltage change per 1 ms tick, on a PWM period boundary
    (64 us) a few periods into the tick, so that step lengths repeat."""
    rng = random.Random(seed)
    levels = [24.0, -24.0, 0.0, 3.5, -3.5, 7.0, 0.05]
    return [(k * MS + rng.randrange(1, 15) * 64_000_000,
             rng.choice(levels) if rng.random() < 0.3 else rng.uniform(-24.0, 24.0))
            for k in range(t_end // MS)]


def general_solver_only(make):
    def make_general():
        d = make()
        d._evolve = d._evolve_general  # no shortcut: every interval through the solver
        return d
    return make_general


@pytest.mark.parametrize("name", sorted(SCENARIOS))
@pytest.mark.parametrize("pattern", ["random", "servo-like"])
def test_shortcuts_give_exactly_the_general_solvers_results(name, pattern):
    """The common-case shortcut of DcDrive._evolve and its tables of Phi entries and steady
    states change no bit of any result."""
    t_end = 1_500 * MS
    if pattern == "random":
        inputs = random_inputs(5, 150, t_end)
        rng = random.Random(8)
        queries = sorted(rng.randrange(0, t_end) for _ in range(4_000))
    else:
        inputs = servo_like_inputs(6, t_end)
        queries = [k * MS + off for k in range(t_end // MS) for off in (312_250, 900_500)]
    checks = list(range(0, t_end, 10 * MS))
    shortcut = run(SCENARIOS[name], inputs, queries, checks)
    general = run(general_solver_only(SCENARIOS[name]), inputs, queries, checks)
    assert repr(shortcut) == repr(general)  # bit for bit (repr tells -0.0 from 0.0)
    modes = {s[0][5] for s in shortcut}
    assert len(modes) > 1  # the scenario switches, so both paths are taken


def test_screw_scenario_reaches_both_end_stops():
    t_end = 30_000 * MS
    inputs = [(0, 24.0), (8_000 * MS, -24.0), (20_000 * MS, 24.0), (22_000 * MS, 0.0)]
    snaps = run(SCENARIOS["screw"], inputs, [], list(range(0, t_end, 100 * MS)))
    stops = [s[0][6] for s in snaps]
    assert 1 in stops and -1 in stops


def test_identical_inputs_give_identical_results():
    inputs = random_inputs(11, 80, 2_000 * MS)
    checks = list(range(0, 2_000 * MS, 10 * MS))
    assert run(SCENARIOS["screw"], inputs, [], checks) == run(SCENARIOS["screw"], inputs, [],
                                                              checks)


def test_past_query_within_history_equals_forward_query():
    d1 = WheelDrive(CFG)
    d2 = WheelDrive(CFG)
    for d in (d1, d2):
        d.set_voltage(0, 12.0)
        d.set_voltage(30 * MS + 3, -5.0)
    t1, t2 = 31 * MS + 123_456, 40 * MS + 999
    forward = (snapshot(d1, t1), snapshot(d1, t2))
    backward_t2 = snapshot(d2, t2)
    backward_t1 = snapshot(d2, t1)  # 9 ms in the past: answered from the history
    assert forward == (backward_t1, backward_t2)


def test_query_older_than_history_is_a_clear_error():
    d = WheelDrive(CFG)
    d.set_voltage(0, 12.0)
    d.state(1_000 * MS)
    with pytest.raises(PlantError, match="older than the kept history"):
        d.state(1_000 * MS - CFG.solver.history_ps - CFG.solver.grid_step_ps)


def test_input_behind_an_answered_query_is_refused():
    d = WheelDrive(CFG)
    d.motor_angle_rad(10 * MS)
    with pytest.raises(PlantError, match="after the plant was already evaluated"):
        d.set_voltage(9 * MS, 5.0)
    d.set_voltage(10 * MS, 5.0)  # at the same time is fine


def test_non_finite_voltage_is_refused():
    with pytest.raises(PlantError, match="voltage"):
        WheelDrive(CFG).set_voltage(0, float("nan"))


def test_repeated_same_voltage_changes_nothing():
    a, b = WheelDrive(CFG), WheelDrive(CFG)
    a.set_voltage(0, 10.0)
    b.set_voltage(0, 10.0)
    for k in range(1, 50):
        b.set_voltage(k * 1_234_567_891, 10.0)
    assert snapshot(a, 100 * MS) == snapshot(b, 100 * MS)


def test_pose_is_query_pattern_independent():
    def go(query_every_ps):
        p = RobotPlant()
        rng = random.Random(5)
        out = []
        t = 0
        for k in range(400):
            t_next = (k + 1) * 5 * MS
            p.left.set_voltage(t + rng.randrange(2 * MS), rng.uniform(-24, 24))
            p.right.set_voltage(t + rng.randrange(2 * MS), rng.uniform(-24, 24))
            if query_every_ps:
                for q in range(t + 2 * MS, t_next, query_every_ps):
                    p.base.pose(q)
            t = t_next
            if k % 10 == 9:
                out.append(p.base.pose(t))
        return out

    sparse = go(0)
    assert sparse == go(137_000_001) == go(1_900_000_000)
    assert abs(sparse[-1].x_m) + abs(sparse[-1].y_m) > 0.01  # it did move


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(sorted(SCENARIOS)),
       st.lists(st.tuples(st.integers(0, 400 * MS), st.floats(-24, 24)), min_size=1,
                max_size=25),
       st.lists(st.integers(0, 400 * MS), max_size=60))
def test_property_invariants_and_pattern_independence(name, inputs, queries):
    inputs = sorted(inputs)
    checks = list(range(0, 400 * MS, 20 * MS))
    a = run(SCENARIOS[name], inputs, queries, checks)
    assert a == run(SCENARIOS[name], inputs, [], checks)
    sc = CFG.screw
    for (_t, _i, w, _th, _y, mode, stop, _v), _count, _wout in a:
        if mode == 0:
            assert w == 0.0
        else:
            assert w * mode >= 0.0
        assert stop == 0 or mode == 0
    if name.startswith("screw"):
        d = SCENARIOS[name]()
        for t, v in inputs:
            d.set_voltage(t, v)
            z = d.position_m(t)
            assert sc.travel_min_m - 1e-12 <= z <= sc.travel_max_m + 1e-12
