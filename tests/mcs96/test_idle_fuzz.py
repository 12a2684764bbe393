"""Idle-loop skipping is exact for any loop, not only the firmware's (hypothesis): random
loops over a few registers, with exits, code outside that goes back to the head or into the
middle of the body, interrupts whose handlers change the loop's registers or others, and
registers written from outside between run slices -- every state and count is the same with
skipping on and off.  (This is the test that found two ways to prove a fixed point that was
none: a loop left and entered again, and a write between two latches.)"""

from __future__ import annotations

from hypothesis import HealthCheck, given
from hypothesis import strategies as st

from firmware_emu.asm import assemble
from firmware_emu.mcs96 import Cpu

from ..deep import fuzz_settings

REGS = ("30H", "32H", "34H")
# operations that come to a fixed point (each three times, so that many loops do) and some
# that never do
_SETTLING = ("LDB {r}, #{k}", "ANDB {r}, #{k}", "ORB {r}, {r2}", "CMPB {r}, #{k}",
             "CLRB {r}", "NOP")
BODY_OPS = _SETTLING * 3 + ("INCB {r}", "DECB {r}", "XORB {r}, #{k}", "ADDB {r}, {r2}")
EXITS = ("JBS {r}, {b}, OUT", "JBC {r}, {b}, OUT", "JE OUT", "JNE OUT", "JC OUT")
LATCHES = ("SJMP HEAD", "JNE HEAD", "JE HEAD", "JBC {r}, {b}, HEAD")
ISRS = ("INCB 40H", "LDB {r}, #{k}", "XORB {r}, #{k}", "NOP", "CLRB {r}")


@st.composite
def _line(draw, menu):
    return draw(st.sampled_from(menu)).format(
        r=draw(st.sampled_from(REGS)), r2=draw(st.sampled_from(REGS)),
        k=draw(st.integers(0, 3)), b=draw(st.integers(0, 2)))


@st.composite
def programs(draw, body_ops=BODY_OPS):
    body = draw(st.lists(st.one_of(_line(body_ops), _line(EXITS)), min_size=0, max_size=4))
    mid = draw(st.integers(0, len(body)))  # where the outside code may come back in
    lines = ["HEAD:"]
    for n, line in enumerate(body):
        lines.append(("MID:  " if n == mid else "      ") + line)
    lines.append(("MID:  " if mid == len(body) else "      ") + draw(_line(LATCHES)))
    out = draw(st.lists(_line(body_ops), min_size=0, max_size=3))
    back = draw(st.sampled_from(("HEAD", "MID")))
    lines += ["OUT:"] + ["      " + x for x in out] + [f"      SJMP {back}"]
    isr = draw(st.lists(_line(ISRS), min_size=1, max_size=2))
    return "\n".join(lines), "\n".join("      " + x for x in isr)


def _source(loop: str, isr: str, preset: tuple[int, int, int], init: str = "") -> str:
    init += "\n".join(f"      LDB {r}, #{v}" for r, v in zip(REGS, preset, strict=True))
    return f"""
      CSEG AT 2000H
      DCW ISR
      CSEG AT 2080H
      LD 18H, #0C0H
      LDB 08H, #1            ; INT_MASK: level 0 only
      EI
{init}
{loop}
ISR:
{isr}
      RET
"""


def _trace(skip: bool, program, events) -> list:
    cpu = Cpu(register_fill=0)
    cpu.skip_idle_loops = skip
    program.load_into(cpu)
    out = []
    for until, action, value in events:
        cpu.run_until(cpu.states + until)
        if action == "irq":
            cpu.request_interrupt(0)
        elif action == "poke":
            cpu.write8(0x30 + 2 * (value % 3), value & 0xFF)
        out.append((cpu.states, cpu.pc, cpu.psw, cpu.int_pending, bytes(cpu.regs),
                    cpu.instructions))
    return out


events = st.lists(st.tuples(st.sampled_from((1, 5, 13, 40, 97, 400, 2000)),
                            st.sampled_from(("run", "irq", "poke")), st.integers(0, 255)),
                  min_size=1, max_size=25)


@fuzz_settings(400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(prog=programs(), preset=st.tuples(*(st.integers(0, 7),) * 3), evs=events)
def test_idle_skipping_never_changes_what_the_cpu_does(prog, preset, evs):
    loop, isr = prog
    program = assemble(_source(loop, isr, preset), filename="idle_fuzz.a96")
    assert _trace(True, program, evs) == _trace(False, program, evs)


def test_the_fuzzed_loops_are_really_skipped():
    # the generator's loops qualify: a plain wait on a register is skipped almost entirely
    program = assemble(_source("HEAD: JBS 30H, 0, OUT\n      SJMP HEAD\nOUT:  SJMP HEAD",
                               "      INCB 40H", (0, 0, 0)), filename="idle_fuzz.a96")
    cpu = Cpu(register_fill=0)
    program.load_into(cpu)
    cpu.run_until(100_000)
    assert cpu.skipped_states > 0.9 * cpu.states
