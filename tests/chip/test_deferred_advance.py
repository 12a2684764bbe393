"""A chip parked in a register-only idle loop defers its advances (it runs there only when
settled): the chip's whole history -- every interrupt entry's state, the final registers, PC,
state and instruction counts -- is the same as with every advance run at once (idle skipping
off: nothing is parked), whether interrupts come from events, from outside between runs, or
runs end settled or not."""

from __future__ import annotations

import random

import pytest
from hypothesis import HealthCheck, given
from hypothesis import strategies as st

from firmware_emu.asm import assemble
from firmware_emu.chip import N8097BH

from ..deep import fuzz_settings
from ..mcs96.test_idle_fuzz import BODY_OPS
from ..mcs96.test_idle_fuzz import _source as idle_source
from ..mcs96.test_idle_fuzz import programs as idle_programs

# LD SP,#00C0H; LDB INT_MASK,#80H (EXTINT); EI; CLRB 30H;
# wait: JBC 30H,0,wait; INC 32H; CLRB 30H; SJMP wait
MAIN = bytes([0xA1, 0xC0, 0x00, 0x18, 0xB1, 0x80, 0x08, 0xFB, 0x11, 0x30,
              0x30, 0x30, 0xFD, 0x07, 0x32, 0x11, 0x30, 0x27, 0xF7])
ISR = bytes([0xB1, 0x01, 0x30, 0xF0])  # LDB 30H,#1; RET


def _history(skip: bool, seed: int):
    chip = N8097BH()
    cpu = chip.cpu
    cpu.skip_idle_loops = skip
    chip.load(0x2080, MAIN)
    chip.load(0x3000, ISR)
    chip.load(0x200E, bytes([0x00, 0x30]))  # EXTINT vector -> 3000H
    chip.pc = 0x2080
    entries = []
    cpu.set_irq_hook(lambda level, states: entries.append((level, states)))
    s = chip.scheduler
    rng = random.Random(seed)
    t = 0
    for _ in range(300):
        t += rng.randrange(1, 30_000_000)  # up to 30 us
        if rng.random() < 0.3:
            s.at(t + rng.randrange(0, 9_000_000), chip.interrupt, 7)  # an event without owner
        (s.run_until_unsettled if rng.random() < 0.7 else s.run_until)(t)
        if rng.random() < 0.2:
            chip.interrupt(7)  # from outside, between runs (as a host's mailbox write does)
    s.run_until(t + 1)
    return (entries, cpu.states, bytes(cpu.regs), cpu.pc, cpu.psw, cpu.instructions,
            chip.read16(0x32)), chip.deferred_advances


@pytest.mark.parametrize("seed", range(5))
def test_deferred_advances_change_nothing(seed):
    fast, deferred = _history(True, seed)
    plain, none = _history(False, seed)
    assert fast == plain
    assert none == 0 and deferred > 50  # the parked chip really deferred
    assert len(fast[0]) > 50 and fast[-1] > 50  # interrupts were taken, the loop counted


def test_a_deferred_chip_is_settled_before_it_is_looked_at():
    chip = N8097BH()
    chip.load(0x2080, MAIN)
    chip.pc = 0x2080
    chip.scheduler.run_until(200_000_000)  # parks in the wait loop
    assert chip.cpu.parked
    chip.scheduler.run_until_unsettled(900_000_000)
    assert chip.cpu.states < chip.clock.ps_to_states_ceil(900_000_000)  # still deferred
    # the chip's own API settles: its state count is where the clock is
    assert chip.states >= chip.clock.ps_to_states_ceil(900_000_000)


def _advances(cold: bool, seed: int):
    """A busy chip (idle skipping off: never parked) advanced to random times, some of them
    before where its last run ended, and sometimes run by its CPU directly (as a bench does),
    so the time the chip last reached is sometimes behind its CPU."""
    chip = N8097BH()
    cpu = chip.cpu
    cpu.skip_idle_loops = False
    chip.load(0x2080, MAIN)
    chip.load(0x3000, ISR)
    chip.load(0x200E, bytes([0x00, 0x30]))
    chip.pc = 0x2080
    rng = random.Random(seed)
    seen = []
    t = 0
    for _ in range(400):
        r = rng.random()
        if r < 0.15:
            cpu.run(rng.randrange(1, 40))  # behind the chip's back
        elif r < 0.3:
            chip.interrupt(7)
        back = rng.randrange(0, 2_000_000) if r > 0.8 else 0
        t += rng.randrange(0, 3_000_000)
        if cold:
            chip._ready_ps = -1  # forget where the last run ended: the full check each time
        chip.advance_to(max(0, t - back))
        seen.append((cpu.states, cpu.pc, cpu.instructions))
    return seen, bytes(cpu.regs)


@pytest.mark.parametrize("seed", range(4))
def test_where_the_last_run_ended_is_only_a_shortcut(seed):
    """advance_to returns at once when its time is no later than where the chip's last run
    ended; the result is exactly that of the full check (state count against the time)."""
    warm = _advances(False, seed)
    assert warm == _advances(True, seed)
    states = [s for s, _, _ in warm[0]]
    assert states == sorted(states) and states[-1] > 1500  # it ran, and never went back


def _chip_history(skip: bool, program, plan) -> tuple:
    chip = N8097BH()
    cpu = chip.cpu
    cpu.skip_idle_loops = skip
    program.load_into(cpu)
    chip.pc = 0x2080
    entries = []
    cpu.set_irq_hook(lambda level, states: entries.append((level, states)))
    s = chip.scheduler
    t = 0
    for step_ps, action, settled in plan:
        t += step_ps
        if action == "event":
            s.at(t + step_ps // 3, chip.interrupt, 0)  # an interrupt at a scheduler event
        (s.run_until if settled else s.run_until_unsettled)(t)
        if action == "outside":
            chip.interrupt(0)  # between runs, as a host's mailbox write does
        elif action == "poke":
            chip.write8(0x32, chip.read8(0x32) ^ 1)
    s.run_until(t + 1)
    return entries, cpu.states, bytes(cpu.regs), cpu.pc, cpu.psw, cpu.instructions


# besides registers, the chip's loops read SFRs: stable ones (IOS0, IOS1, AD_RESULT, SP_STAT,
# HSI_STATUS: they change only at the chip's events; IOS1 and SP_STAT clear flags when read)
# and TIMER1, which is not (a loop that reads it is never skipped)
CHIP_OPS = BODY_OPS + ("LDB {r}, 15H", "LDB {r}, 16H", "LDB {r}, 03H", "LDB {r}, 11H",
                       "LDB {r}, 06H", "LDB {r}, 0AH", "JBS 16H, {b}, OUT")
AD_START = "      LDB 02H, #08H          ; AD_COMMAND: convert channel 0 (ends at an event)\n"


@fuzz_settings(60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(prog=idle_programs(CHIP_OPS), preset=st.tuples(*(st.integers(0, 7),) * 3),
       plan=st.lists(st.tuples(st.sampled_from((300_000, 2_000_000, 11_000_000, 50_000_000)),
                               st.sampled_from(("run", "event", "outside", "poke")),
                               st.booleans()), min_size=1, max_size=30))
def test_random_idle_loops_on_the_chip_defer_exactly(prog, preset, plan):
    # the random loops of tests/mcs96/test_idle_fuzz.py on the chip, advanced by its scheduler
    # (deferring while parked) and touched between runs: skipping on and off agree
    loop, isr = prog
    program = assemble(idle_source(loop, isr, preset, AD_START), filename="idle_fuzz.a96")
    assert _chip_history(True, program, plan) == _chip_history(False, program, plan)
