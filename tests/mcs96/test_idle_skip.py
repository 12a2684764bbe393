"""Busy-wait loop skipping: exact (identical results on/off) and effective."""

import pytest

from firmware_emu.mcs96 import Cpu, Device

SP_INIT = [0xA1, 0xC0, 0x00, 0x18]  # LD SP,#00C0H


def _sjmp(frm: int, to: int) -> list[int]:
    d = (to - (frm + 2)) & 0x7FF
    return [0x20 | (d >> 8), d & 0xFF]


def _flag_loop_program() -> tuple[bytes, int]:
    """Main loop waits on a flag the timer ISR sets, then counts: the firmware's pattern."""
    prog = SP_INIT + [0xB1, 0x01, 0x08, 0xFB, 0x11, 0x30]  # LDB INT_MASK,#1; EI; CLRB 30H
    wait = 0x2080 + len(prog)
    prog += [0x30, 0x30, 0xFD]  # wait: JBC 30H,0,wait
    prog += [0x07, 0x32, 0x11, 0x30]  # INC 32H; CLRB 30H
    prog += _sjmp(0x2080 + len(prog), wait)
    return bytes(prog), wait


def _run(skip: bool, program: bytes, slices: int = 30, step: int = 10007):
    cpu = Cpu(register_fill=0)
    cpu.skip_idle_loops = skip
    cpu.load(0x2080, program)
    cpu.load(0x3000, bytes([0xB1, 0x01, 0x30, 0xF0]))  # ISR: LDB 30H,#1; RET
    cpu.load(0x2000, bytes([0x00, 0x30]))
    trace = []
    t = 0
    for _ in range(slices):
        t += step
        cpu.run_until(t)
        cpu.request_interrupt(0)
        trace.append((cpu.states, cpu.pc, cpu.psw, bytes(cpu.regs)))
    return cpu, trace


def test_flag_wait_loop_identical_with_skipping_on_and_off():
    prog, _ = _flag_loop_program()
    on, trace_on = _run(True, prog)
    off, trace_off = _run(False, prog)
    assert trace_on == trace_off
    assert on.read16(0x32) >= 25  # the ISR really ran and the main loop really counted
    assert off.skipped_states == 0
    assert on.skipped_states > 0.9 * on.states


@pytest.mark.parametrize("step", [1, 3, 8, 9, 17, 1000, 4093])
def test_skipping_is_exact_for_any_slice_length(step):
    prog, _ = _flag_loop_program()
    _, a = _run(True, prog, slices=40, step=step)
    _, b = _run(False, prog, slices=40, step=step)
    assert a == b


def test_self_jump_is_skipped_to_the_slice_end_in_whole_iterations():
    cpu = Cpu()
    cpu.load(0x2080, bytes(_sjmp(0x2080, 0x2080)))  # SJMP $ : 8 states per iteration
    cpu.run_until(1001)
    assert cpu.states == 1008  # the first boundary at or after 1001
    assert cpu.skipped_states > 900


def test_loop_that_changes_a_register_is_not_skipped():
    cpu = Cpu()
    # loop: INC 30H ; SJMP loop  -- never a fixed point
    cpu.load(0x2080, bytes([0x07, 0x30, *_sjmp(0x2082, 0x2080)]))
    cpu.write16(0x30, 0)
    cpu.run_until(1200)
    assert cpu.skipped_states == 0
    assert cpu.read16(0x30) == 100  # 12 states per iteration


def test_loop_polling_an_unstable_device_is_not_skipped():
    cpu = Cpu()
    reads = []
    cpu.memory.add_device(Device("counter", 0x1C00, 0x1C01, lambda a: reads.append(a) or 0,
                                 lambda a, v: None))
    # wait: LDB 30H,1C00H[0] ; JBC 30H,0,wait
    cpu.load(0x2080, bytes([0xB3, 0x01, 0x00, 0x1C, 0x30, 0x30, 0x30, 0xF8]))
    cpu.run_until(2000)
    assert cpu.skipped_states == 0
    assert len(reads) == 96  # every 21-state iteration (12 + 9) really read the device


def test_loop_polling_a_stable_device_is_skipped_and_still_sees_its_change():
    cpu = Cpu()
    status = [0]
    dev = Device("mailbox", 0x1C00, 0x1C01, lambda a: status[0], lambda a, v: None, stable=True)
    cpu.memory.add_device(dev)
    # wait: LDB 30H,1C00H[0] ; JBC 30H,0,wait ; SJMP $
    prog = [0xB3, 0x01, 0x00, 0x1C, 0x30, 0x30, 0x30, 0xF8]
    prog += _sjmp(0x2080 + len(prog), 0x2080 + len(prog))
    cpu.load(0x2080, bytes(prog))
    cpu.run_until(100_000)
    assert cpu.pc == 0x2080 or cpu.pc == 0x2085  # still waiting
    assert cpu.skipped_states > 90_000
    status[0] = 1  # an event changes the device between slices
    cpu.run_until(100_100)
    assert cpu.pc == 0x2088  # left the loop


def test_rewriting_an_idle_loop_body_is_seen():
    """Self-modifying code: the loop body in RAM changes; the latch must be re-checked."""
    cpu = Cpu(register_fill=0)
    # 2080: wait: LDB 30H,31H ; JBC 30H,0,wait   (31H stays 0: idle forever)
    cpu.load(0x2080, bytes([0xB0, 0x31, 0x30, 0x30, 0x30, 0xFA, 0x27, 0xFE]))
    cpu.run_until(50_000)
    assert cpu.skipped_states > 40_000 and cpu.pc in (0x2080, 0x2083)
    cpu.write8(0x2081, 0x32)  # now LDB 30H,32H, and 32H holds 1: the loop must exit
    assert cpu._code[0x2083] is cpu._miss  # the latch was dropped with the body (re-analysed)
    cpu.write8(0x32, 1)
    cpu.run_until(50_100)
    assert cpu.pc == 0x2086


def _ran(cpu: Cpu) -> int:
    return cpu.instructions - cpu.skipped_instructions


def _interrupted_wait(skip: bool) -> tuple[Cpu, list[int], list]:
    """``wait: JBC 30H,0,wait`` with an ISR that changes a register the loop never looks at
    (``INC 40H; RET``): per interrupt, the instructions the emulator ran, and the trace."""
    cpu = Cpu(register_fill=0)
    cpu.skip_idle_loops = skip
    prog = SP_INIT + [0xB1, 0x01, 0x08, 0xFB]  # LDB INT_MASK,#1; EI
    wait = 0x2080 + len(prog)
    cpu.load(0x2080, bytes(prog + [0x30, 0x30, 0xFD]))  # wait: JBC 30H,0,wait
    cpu.load(0x3000, bytes([0x07, 0x40, 0xF0]))  # ISR: INC 40H; RET
    cpu.load(0x2000, bytes([0x00, 0x30]))
    cpu.run_until(2000)
    ran, trace = [], []
    for n in range(12):
        before = _ran(cpu)
        cpu.request_interrupt(0)
        cpu.run_until(2000 + 997 * (n + 1))
        ran.append(_ran(cpu) - before)
        trace.append((cpu.states, cpu.pc, cpu.psw, bytes(cpu.regs)))
        assert cpu.pc in (wait, wait + 3)
    return cpu, ran, trace


def test_a_proven_fixed_point_is_skipped_again_at_the_first_latch_after_an_interrupt():
    on, ran_on, trace_on = _interrupted_wait(True)
    _, ran_off, trace_off = _interrupted_wait(False)
    assert trace_on == trace_off  # exact
    assert on.read16(0x40) == 12
    # the ISR's two instructions, the JBC the interrupt returned to (the latch: it skips at
    # once, the loop's register and the PSW being those of the proven fixed point) and the
    # one that ends the slice; without the proven state it took a second round to re-prove
    assert ran_on == [4] * 12
    assert ran_off[0] > 100


def _left_and_entered_again() -> bytes:
    """A loop whose iteration leaves it every second round for code that puts its register
    back as it was: at two latches in a row the state is the same, but they are not two
    iterations in a row (the loop is no fixed point)."""
    prog = [0x17, 0x30]  # 2080 head: INCB 30H
    prog += [0x39, 0x30, 0x02]  # 2082 JBS 30H,1,out (2087)
    prog += _sjmp(0x2085, 0x2080)  # 2085 SJMP head (the latch)
    prog += [0xB1, 0x00, 0x30]  # 2087 out: LDB 30H,#0
    prog += _sjmp(0x208A, 0x2080)  # 208A SJMP head
    return bytes(prog)


def _final(skip: bool, program: bytes, poke=None) -> tuple:
    cpu = Cpu(register_fill=0)
    cpu.skip_idle_loops = skip
    cpu.load(0x2080, program)
    if poke is not None:
        cpu.run_until(poke[0])
        cpu.write8(0x30, cpu.read8(0x30) ^ poke[1])
    cpu.run_until(10_000)
    return cpu.states, cpu.pc, cpu.psw, bytes(cpu.regs), cpu.instructions


def test_a_loop_left_and_entered_again_is_no_fixed_point():
    program = _left_and_entered_again()
    assert _final(True, program) == _final(False, program)


@pytest.mark.parametrize("when", [29, 33, 41, 53, 58])
def test_a_register_written_from_outside_between_two_latches_proves_nothing(when):
    # XORB 30H,#1 ; SJMP loop -- 30H toggles: no fixed point; a write that toggles it back
    # between two latches must not make the second look like the iteration after the first
    program = bytes([0x95, 0x01, 0x30, *_sjmp(0x2083, 0x2080)])
    assert _final(True, program, (when, 1)) == _final(False, program, (when, 1))
