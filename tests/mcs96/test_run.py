"""``cpu.run(n)``: runs at least n states and stops at an instruction boundary; stepping and
running agree; two identical runs give identical results (determinism).
"""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ..deep import fuzz_settings
from .helpers import CODE, make_cpu, psw, snapshot

# 2080: LD 30H,#0001H (5) ; 2084: SHL 30H,#3 (10) ; 2087: ADD 32H,30H (4) ; 208A: NOP (4) ;
# 208B: SJMP 2080H (8)  -- 31 states per pass
PROGRAM = bytes([0xA1, 0x01, 0x00, 0x30, 0x09, 0x03, 0x30, 0x64, 0x30, 0x32, 0xFD, 0x27, 0xF3])
STARTS = {0x2080: 5, 0x2084: 10, 0x2087: 4, 0x208A: 4, 0x208B: 8}


def program_cpu():
    cpu = make_cpu()
    cpu.write16(0x32, 0)
    cpu.load(CODE, PROGRAM)
    cpu.pc = CODE
    return cpu


def test_program_step_states():
    cpu = program_cpu()
    got = []
    for _ in range(5):
        pc = cpu.pc
        got.append((pc, cpu.step()))
    assert got == list(STARTS.items())
    assert cpu.pc == CODE


@pytest.mark.parametrize("n", [1, 4, 5, 6, 14, 15, 16, 30, 31, 32, 100, 1000])
def test_run_at_least_n_states_and_stops_at_a_boundary(n):
    cpu = program_cpu()
    ran = cpu.run(n)
    assert ran >= n
    assert ran - n < max(STARTS.values())
    assert cpu.states == ran
    assert cpu.pc in STARTS
    # the last instruction started before n states had passed
    ref = program_cpu()
    total = 0
    while total < n:
        total += ref.step()
    assert (ran, cpu.pc) == (total, ref.pc)
    assert snapshot(cpu) == snapshot(ref)


def test_run_zero_does_nothing():
    cpu = program_cpu()
    assert cpu.run(0) == 0
    assert cpu.pc == CODE
    assert cpu.states == 0


def test_run_one_executes_exactly_one_instruction():
    cpu = program_cpu()
    assert cpu.run(1) == 5
    assert cpu.pc == 0x2084


def test_consecutive_runs_accumulate():
    cpu = program_cpu()
    total = 0
    for n in (7, 3, 40, 1, 100):
        total += cpu.run(n)
    assert cpu.states == total
    assert cpu.pc in STARTS


def test_run_until_absolute_state():
    cpu = program_cpu()
    cpu.run(10)
    end = cpu.run_until(62)
    assert end == cpu.states >= 62
    assert cpu.pc in STARTS


def test_states_survive_rst():
    # RST resets the chip, not the emulator's state counter
    cpu = make_cpu()
    cpu.load(0x3000, bytes([0xFD, 0xFF]))
    cpu.pc = 0x3000
    cpu.step()
    cpu.step()
    assert cpu.states == 8
    assert cpu.pc == 0x2080


def run_scenario():
    """A program with arithmetic, memory, a device and interrupts requested at fixed states."""
    from firmware_emu.mcs96 import Device

    cpu = make_cpu()
    log = []
    cpu.memory.add_device(Device("log", 0x8000, 0x80FF, read8=lambda a: a & 0xFF,
                                 write8=lambda a, v: log.append((a, v, cpu.states))))
    cpu.sp = 0x00C0
    cpu.write16(0x2002, 0x3000)
    # handler 1: PUSHF ; INCB 40H ; STB 40H,LONG 8000H[0] ; POPF ; RET
    cpu.load(0x3000, bytes([0xF2, 0x17, 0x40, 0xC7, 0x01, 0x00, 0x80, 0x40, 0xF3, 0xF0]))
    cpu.write8(0x40, 0)
    cpu.load(CODE, PROGRAM)
    cpu.pc = CODE
    cpu.psw = psw("I", 0x02)
    for _ in range(20):
        cpu.run(101)  # longer than one handler pass (66 states)
        cpu.request_interrupt(1)
    cpu.run(500)
    return cpu, log


def test_two_identical_runs_are_identical():
    a, log_a = run_scenario()
    b, log_b = run_scenario()
    assert snapshot(a) == snapshot(b)
    assert (a.pc, a.psw, a.states, a.sp) == (b.pc, b.psw, b.states, b.sp)
    assert log_a == log_b
    assert a.read8(0x40) == 20  # every request was served
    assert len(log_a) == 20


def test_run_stops_at_an_illegal_instruction_with_consistent_state():
    # NOP ; NOP ; XCH (04, 80C196 only) -- run() raises with PC at the bad opcode
    from firmware_emu.mcs96 import IllegalInstruction

    cpu = make_cpu()
    cpu.load(CODE, bytes([0xFD, 0xFD, 0x04, 0x30, 0x32]))
    cpu.pc = CODE
    with pytest.raises(IllegalInstruction) as info:
        cpu.run(100)
    assert info.value.pc == CODE + 2
    assert cpu.pc == CODE + 2
    assert cpu.states == 8
    # after fixing the code the run continues from there
    cpu.load(CODE + 2, bytes([0xFD]))
    cpu.run(4)
    assert cpu.pc == CODE + 3
    assert cpu.states == 12


# --- differential: the per-address code cache against a CPU that never keeps compiled code ---


def _pointer_soup_cpu(code: bytes, words: list[int], fill: int):
    from firmware_emu.mcs96 import Cpu, MemoryBus

    cpu = Cpu(memory=MemoryBus(fill=fill), register_fill=fill)
    for i, w in enumerate(words):  # registers 1AH.. hold pointers into the code itself
        cpu.write16(0x1A + 2 * i, w)
    cpu.sp = words[0]
    cpu.load(CODE, code)
    return cpu


@fuzz_settings(8, deadline=None)
@given(code=st.binary(min_size=64, max_size=128),
       words=st.lists(st.integers(CODE, CODE + 0x7F), min_size=115, max_size=115),
       fill=st.sampled_from([0xFD, 0x00, 0x5A]))
def test_code_cache_matches_uncached_execution(code, words, fill):
    """Random code whose registers point into that code (so stores and pushes rewrite it),
    run on a normal CPU and on one whose code cache is flushed before every instruction:
    the two must stay identical, instruction by instruction."""
    from firmware_emu.mcs96 import IllegalInstruction

    fast = _pointer_soup_cpu(code, words, fill)
    slow = _pointer_soup_cpu(code, words, fill)
    for _ in range(120):
        slow.flush_code_cache()
        outcome = []
        for cpu in (fast, slow):
            try:
                outcome.append(cpu.step())
            except IllegalInstruction as exc:
                outcome.append(("illegal", exc.pc, exc.data))
                cpu.reset()
        assert outcome[0] == outcome[1]
        assert (fast.pc, fast.psw, fast.states) == (slow.pc, slow.psw, slow.states)
    assert snapshot(fast) == snapshot(slow)
