"""The instruction counter (``Cpu.instructions``): every executed instruction counts once,
whether it ran in a multi-instruction block, in its own closure, or in a skipped idle-loop
iteration; interrupt entries do not count."""

from __future__ import annotations

import random

import pytest

from firmware_emu.errors import EmulationError
from firmware_emu.mcs96 import Cpu

from .test_blocks import _cpu, _random_program
from .test_idle_skip import _flag_loop_program, _run

ISR = 0x7000  # where every vector of test_blocks._cpu leads; nothing else jumps there


def _sliced(cpu: Cpu, rng: random.Random, slices: int, stepping: bool) -> tuple[int, list]:
    """Run ``slices`` random slices with random interrupt requests between them, either with
    ``run`` or one ``step`` at a time; return (non-interrupt steps, trace).  Stepping, a step
    that lands on the ISR is an interrupt entry (no instruction of these programs leads
    there), every other step is one instruction."""
    executed = 0
    trace = []
    for _ in range(slices):
        n = rng.choice((1, 2, 5, 13, 40, 200, 1500))
        try:
            if stepping:
                end = cpu.states + n
                while cpu.states < end:
                    cpu.step()
                    executed += cpu.pc != ISR
            else:
                cpu.run(n)
        except EmulationError:
            if stepping:
                executed += 1  # the faulting instruction's closure counted itself
            cpu.pc = 0x2080
            cpu.sp = 0x00C0
        if rng.random() < 0.3:
            cpu.request_interrupt(rng.randrange(8))
        if rng.random() < 0.1:
            cpu.psw = cpu.psw | 0x02FF
        trace.append((cpu.states, cpu.pc, bytes(cpu.regs)))
    return executed, trace


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("blocks", [True, False])
def test_counter_equals_the_instructions_stepped(seed, blocks):
    program = _random_program(seed)
    counted = _cpu(program, blocks, True)
    _, run_trace = _sliced(counted, random.Random(seed), 120, stepping=False)
    stepped = _cpu(program, False, True)
    executed, step_trace = _sliced(stepped, random.Random(seed), 120, stepping=True)
    assert run_trace == step_trace  # the same execution ...
    assert counted.instructions == executed == stepped.instructions  # ... the same count
    assert executed > 1000


def test_skipped_idle_iterations_count_as_executed():
    prog, _ = _flag_loop_program()
    on, trace_on = _run(True, prog)
    off, trace_off = _run(False, prog)
    assert trace_on == trace_off
    assert on.instructions == off.instructions > 0
    assert off.skipped_instructions == 0
    # the skipped part is most of the run: the loop is one 5-state JBC per iteration
    assert on.skipped_instructions > 0.8 * on.instructions
    assert on.skipped_states >= 5 * on.skipped_instructions


def test_a_self_jump_counts_one_instruction_per_iteration():
    cpu = Cpu()
    cpu.load(0x2080, bytes([0x27, 0xFE]))  # SJMP $ : 8 states per iteration
    cpu.run_until(8000)
    assert cpu.instructions == cpu.states // 8 == 1000
    assert cpu.skipped_instructions > 900
