"""The servo law: the firmware on the emulated chip agrees with the reference model bit for
bit, and the law itself has the properties a servo must have."""

from hypothesis import Phase, given
from hypothesis import strategies as st

from firmware_emu.firmware.reference import (
    CSV,
    PV,
    SERVO_RATES_HZ,
    ServoParams,
    ServoState,
    clamp16,
    enter_run,
    pd_output,
    ramp_step,
    servo_tick,
    trunc_div,
)

from ..deep import fuzz_settings
from .servo_capture import ScriptedShaft, command, registers, replay, start

params = st.builds(
    ServoParams,
    kp=st.integers(0, 32767), kd=st.integers(0, 32767), shift=st.integers(0, 15),
    u_max=st.integers(0, 255), rate_hz=st.sampled_from(SERVO_RATES_HZ),
    max_velocity=st.integers(0, 8_000_000), accel=st.integers(0, 8_000_000),
    decel=st.integers(0, 8_000_000))
motion = st.lists(st.tuples(st.floats(0.005, 0.1), st.integers(-150_000, 150_000)),
                  min_size=1, max_size=5)
targets = st.lists(st.integers(-9_000_000, 9_000_000) | st.integers(-200_000, 200_000),
                   min_size=1, max_size=4)


# (no shrinking: an emulated example takes a tenth of a second, shrinking would take minutes)
@fuzz_settings(24, deadline=None,
          phases=(Phase.explicit, Phase.reuse, Phase.generate))
@given(prm=params, mode=st.sampled_from((CSV, PV)), segs=motion, tgts=targets,
       start_count=st.integers(-40_000, 40_000))
def test_firmware_agrees_with_the_reference_bit_for_bit(prm, mode, segs, tgts, start_count):
    shaft = ScriptedShaft(segs, start=start_count)
    # the scripted shaft ignores the drive, so the following error may grow without bound: the
    # window at its maximum switches that fault off (|r - p| never exceeds it), as CiA 402 says
    run = start(shaft, prm, mode, **{"6065": (0xFFFFFFFF, 4)})
    for target in tgts:
        command(run, target, 40)
    got, want, ref = replay(run, prm, mode)
    assert len(got) >= 40 * len(tgts)
    assert got == want
    regs = registers(run)
    assert regs == {"p": ref.p, "r": ref.r, "v": ref.v, "rem": ref.rem,
                    "ramp_rem": ref.ramp_rem, "e_prev": ref.e_prev, "u": ref.u}
    assert run.host.u(1, 0x603F) == 0  # no fault stopped the servo (this read runs on)


def test_firmware_agrees_across_a_16_bit_counter_wrap_and_saturation():
    # 150 000 counts/s through the 16-bit wrap while the demand stays put: e saturates at
    # -32768 and u at -u_max, and the 32-bit position keeps counting
    prm = ServoParams(kp=32767, kd=32767, shift=0, u_max=255, rate_hz=250)
    run = start(ScriptedShaft([(0.02, 0), (1.0, 150_000)], start=65_000), prm, CSV)
    command(run, 0, 120)
    got, want, ref = replay(run, prm, CSV)
    assert got == want and min(got) == -255
    assert ref.p > 65_536  # crossed the wrap (and more) without a jump
    assert registers(run)["p"] == ref.p


# --- properties of the law (reference model) ------------------------------------------------

gains = st.builds(ServoParams, kp=st.integers(0, 32767), kd=st.integers(0, 32767),
                  shift=st.integers(0, 15), u_max=st.integers(0, 255))
i16 = st.integers(-32768, 32767)


@given(prm=gains, e=i16, d=i16)
def test_output_is_bounded_by_the_limit(prm, e, d):
    assert abs(pd_output(e, d, prm)) <= prm.u_max


@given(prm=gains, e=st.integers(0, 32767), d=st.integers(0, 32767))
def test_a_positive_error_never_drives_backwards(prm, e, d):
    # the 32-bit sum cannot wrap: the largest positive error gives the largest positive drive
    assert pd_output(e, d, prm) >= 0
    assert pd_output(32767, 32767, prm) == min(prm.u_max, (prm.kp + prm.kd) * 32767 >>
                                              prm.shift)


@given(prm=gains)
def test_zero_error_and_zero_change_give_zero(prm):
    assert pd_output(0, 0, prm) == 0


@given(prm=gains, e=st.integers(-32767, 32767), d=st.integers(-32767, 32767))
def test_negating_the_error_negates_the_output_up_to_the_floor(prm, e, d):
    u, v = pd_output(e, d, prm), pd_output(-e, -d, prm)
    assert -u - 1 <= v <= -u


@given(prm=gains, e1=i16, e2=i16, d=i16)
def test_output_is_monotone_in_the_error(prm, e1, e2, d):
    lo, hi = sorted((e1, e2))
    assert pd_output(lo, d, prm) <= pd_output(hi, d, prm)


@given(v=st.integers(-8_000_000, 8_000_000), fs=st.sampled_from(SERVO_RATES_HZ),
       n=st.integers(1, 5000))
def test_the_position_dda_is_exact(v, fs, n):
    st_ = ServoState()
    enter_run(st_)
    prm = ServoParams(rate_hz=fs, max_velocity=8_000_000, kp=0, kd=0)
    for _ in range(n):
        servo_tick(st_, prm, st_.count_prev, v)  # the shaft does not move
    assert abs(st_.rem) < fs
    assert st_.r * fs + st_.rem == v * n  # r moved by exactly sum(q); no drift
    assert abs(st_.r - v * n / fs) < 1


@given(a=st.integers(-2**31, 2**31 - 1), b=st.sampled_from(SERVO_RATES_HZ))
def test_trunc_div_is_the_chips_division(a, b):
    q, r = trunc_div(a, b)
    assert q * b + r == a and abs(r) < b and (r == 0 or (r < 0) == (a < 0))


@given(x=st.integers(-2**40, 2**40))
def test_clamp16(x):
    y = clamp16(x)
    assert -32768 <= y <= 32767 and (y == x or abs(y) >= 32767)


@given(v=st.integers(-200_000, 200_000), goal=st.integers(-200_000, 200_000),
       rate=st.integers(0, 8_000_000), fs=st.sampled_from(SERVO_RATES_HZ))
def test_a_ramp_never_passes_its_goal_and_reaches_it(v, goal, rate, fs):
    rem = 0
    for _ in range(2000):
        nv, rem = ramp_step(v, goal, rate, rem, fs)
        assert min(v, goal) <= nv <= max(v, goal) and 0 <= rem < fs
        v = nv
        if v == goal:
            break
    if rate * 2000 // fs >= 400_000:
        assert v == goal


def test_pv_mode_ramps_at_the_profile_acceleration():
    prm = ServoParams(rate_hz=1000, accel=100_000, decel=50_000, max_velocity=1_000_000)
    s = ServoState()
    enter_run(s)
    for _ in range(100):
        servo_tick(s, prm, 0, 20_000, PV)
    assert s.v == 10_000  # 100 ticks at 100 counts/s per tick
    for _ in range(100):
        servo_tick(s, prm, 0, 0, PV)
    assert s.v == 5_000  # slowing down on the deceleration
