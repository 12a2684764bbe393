"""The A/D end of conversion, the PWM reload, the HSO match and the serial TI each reuse one
event object (rearmed for every conversion, reload, CAM entry, frame): a restart moves it, a
reset cancels it, and every later use still happens at its exact state."""

from firmware_emu.chip import regs
from firmware_emu.chip.adc import CONVERSION_STATES
from firmware_emu.chip.pwm import PERIOD_STATES

from .helpers import chip_with


def test_ad_restart_while_busy_ends_once_and_later_conversions_end_on_time():
    chip, sym = chip_with("""
START:  LD      SP, #0C0H
        CLRB    40H
        LDB     INT_MASK, #(1 SHL INT_AD_DONE)
        EI
        LDB     AD_COMMAND, #(1 SHL AD_GO) OR 1
        NOP
        LDB     AD_COMMAND, #(1 SHL AD_GO) OR 2   ; restarts the busy converter
WAIT:   CMPB    40H, #1
        JNE     WAIT
        LDB     AD_COMMAND, #(1 SHL AD_GO) OR 3   ; a new conversion after the end
IDLE:   SJMP    IDLE
ISR:    INCB    40H
        RET
""", vectors={0x2002: "ISR"})
    volts = {1: 1.0, 2: 2.0, 3: 3.0}
    for channel, v in volts.items():
        chip.adc.connect(channel, lambda t, v=v: v)
    entries = []
    chip.cpu.set_irq_hook(lambda level, state: entries.append((level, state)))
    chip.run(2000)
    starts = [(s, ch) for s, ch, _code in chip.adc.conversions]
    assert [ch for _s, ch in starts] == [1, 2, 3]
    assert chip.read8(0x40) == 2  # two ends of conversion: the restarted one never ended
    assert [level for level, _s in entries] == [regs.INT_AD_DONE] * 2
    for (start, _ch), (_level, entered) in zip(starts[1:], entries, strict=True):
        assert start + CONVERSION_STATES <= entered < start + CONVERSION_STATES + 20
    assert chip.adc.result == int(3.0 / 5.0 * 1024) and not chip.adc.busy


def test_pwm_reloads_take_the_last_write_of_a_period_at_each_period_start():
    chip, sym = chip_with("""
START:  LDB     PWM_CONTROL, #64
        LDB     PWM_CONTROL, #128       ; the same period: this one takes effect
        LDB     30H, #100
DELAY:  DJNZ    30H, DELAY
        LDB     PWM_CONTROL, #32        ; periods later: a new reload
        LDB     30H, #100
DELAY2: DJNZ    30H, DELAY2
        LDB     PWM_CONTROL, #200
IDLE:   SJMP    IDLE
""")
    heard = []
    chip.pwm.connect(lambda fraction, t: heard.append((fraction, t)))
    chip.run(8000)
    changes = list(chip.pwm.changes)
    assert [duty for _s, duty in changes] == [0, 128, 32, 200]
    states = [s for s, _duty in changes[1:]]
    assert states[0] == PERIOD_STATES
    assert all(s % PERIOD_STATES == 0 for s in states) and states == sorted(set(states))
    assert heard == [(duty / PERIOD_STATES, chip.clock.states_to_ps(s))
                     for s, duty in changes[1:]]


SERVO_LIKE = """
START:  LD      SP, #0C0H
        LDB     INT_MASK, #(1 SHL INT_SOFT_TIMER)
        EI
        LD      30H, TIMER1
        ADD     30H, #50
        LDB     HSO_COMMAND, #(1 SHL HSO_INT) OR HSO_CH_SWT0
        LD      HSO_TIME, 30H
IDLE:   SJMP    IDLE
ISR:    ADD     30H, #50                ; re-arm 50 ticks after the last target
        LDB     HSO_COMMAND, #(1 SHL HSO_INT) OR HSO_CH_SWT0
        LD      HSO_TIME, 30H
        LDB     41H, IOS1
        RET
"""


def test_periodic_hso_entries_fire_at_their_exact_states_across_a_reset():
    chip, sym = chip_with(SERVO_LIKE, vectors={0x200A: "ISR"})
    chip.hso.keep_log = True
    chip.run(8 * 50 * 20 + 100)
    before = list(chip.hso.fired)
    assert len(before) == 20
    assert [t for _s, _c, t in before] == [before[0][2] + 50 * k for k in range(20)]
    assert all(s == 8 * t for s, _c, t in before)  # TIMER1 counts from state 0
    reset_state = chip.states
    chip.reset()  # the pending entry is dropped; the program starts again
    chip.hso.fired.clear()
    chip.run(8 * 50 * 10 + 100)
    after = chip.hso.fired
    assert len(after) == 10
    assert all(s == reset_state + 8 * t for s, _c, t in after)  # TIMER1 restarted
    assert [t for _s, _c, t in after] == [after[0][2] + 50 * k for k in range(10)]


def test_serial_frames_back_to_back_reuse_one_ti_event_each_on_time():
    chip, _sym = chip_with("""
START:  LD      SP, #0C0H
        LDB     BAUD_RATE, #13H         ; bit = 64 * 20 XTAL periods
        LDB     BAUD_RATE, #80H
        LDB     SP_CON, #SP_MODE1
        LD      30H, #3
NEXT:   LDB     SBUF, 30H               ; the byte's value: the frames left
WAIT:   JBC     SP_STAT, SP_STAT_TI, WAIT
        DJNZ    30H, NEXT
IDLE:   SJMP    IDLE
""")
    chip.run(200)
    first = chip.serial._ti_event
    assert first is not None
    chip.run(20_000)
    assert chip.serial._ti_event is first  # one event, re-armed for each frame
    sent = chip.serial.sent
    assert [byte for _s, byte in sent] == [3, 2, 1]
    # written at once after TI, a frame waits for the stop bit before it: the TIs are one
    # frame (10 bits of 1280 XTAL periods, 4266 2/3 states) apart, on the first state after
    gaps = [b - a for (a, _), (b, _) in zip(sent, sent[1:], strict=False)]
    assert all(g in (4266, 4267) for g in gaps)
    assert sent[2][0] - sent[0][0] in (8533, 8534)  # 2 frames = 25600 XTAL periods, rounded up
