"""Closed loop with the motor plant (issue 8, section 5): a velocity step and a ramp on one
wheel in CSV mode, tracked by the joint firmware's PD servo.  The bounds are loose physical
ones (the figures themselves are printed by tools/closed_loop.py); what they catch is a servo
that does not track, rings, drifts or runs the wrong way."""

import pytest

from firmware_emu.closed_loop import run_closed_loop
from firmware_emu.errors import EmulationError


@pytest.fixture(scope="module")
def step():
    return run_closed_loop("step", 20_000, duration_s=0.4)


def test_step_is_tracked_without_steady_error(step):
    f = step.figures
    assert f["rise_s"] is not None and f["rise_s"] < 0.05
    assert f["overshoot_pct"] < 40
    assert f["settle_s"] < 0.2
    # a position loop on an exact DDA: the mean speed is the commanded one
    assert abs(f["steady_error_pct"]) < 0.5
    assert f["steady_ripple"] < 0.02 * 20_000


def test_step_does_not_move_before_the_command_takes_effect(step):
    before = [v for t, v, _ in step.samples if t < step.effective_s - 0.0005]
    assert before and max(abs(v) for v in before) < 50


def test_negative_ramp_follows_the_ramp():
    r = run_closed_loop("ramp", -15_000, ramp_s=0.15, duration_s=0.4, node=2)
    f = r.figures
    assert f["ramp_lag_max"] < 0.1 * 15_000
    assert f["overshoot_pct"] < 10
    assert abs(f["steady_error_pct"]) < 0.5
    mid = [v for t, v, _ in r.samples if abs(t - (r.effective_s + 0.075)) < 0.002]
    assert mid and all(-9_500 < v < -5_500 for v in mid)  # halfway up the ramp


def test_the_z_screw_tracks_smoothly_with_the_hosts_gains():
    """The z screw's reflected inertia is a tenth of a wheel's: with the wheels' gains its
    loop limit-cycles at full voltage; the gains the host writes at start-up hold it."""
    from hostpc.controller import LoopSettings

    gains = LoopSettings().screw_gains
    f = run_closed_loop("step", 5_000, duration_s=0.4, node=3, gains=gains).figures
    assert f["overshoot_pct"] < 25
    assert abs(f["steady_error_pct"]) < 0.5
    assert f["steady_ripple"] < 0.1 * 5_000
    wheels = run_closed_loop("step", 5_000, duration_s=0.4, node=3,
                             gains=LoopSettings().wheel_gains).figures
    assert wheels["steady_ripple"] > 10 * f["steady_ripple"]  # what the lower gains are for


@pytest.mark.parametrize("kw", [{"kind": "jump"}, {"target": 0}, {"target": 10**6},
                                {"duration_s": 0.1, "steady_window_s": 0.2},
                                {"gains": (20, 480)}, {"gains": (20, 480, 16)}])
def test_bad_arguments_are_named(kw):
    args = {"kind": "step", "target": 1000, **kw}
    with pytest.raises(EmulationError, match="closed loop"):
        run_closed_loop(args.pop("kind"), args.pop("target"), **args)
