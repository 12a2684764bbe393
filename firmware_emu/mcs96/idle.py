"""Recognise busy-wait loops whose iterations can be skipped exactly.

A loop qualifies when it is a short straight run of instructions from a head address to a
backward jump (the *latch*) targeting that head, and every instruction in it

* reads only *stable* sources: immediates, register RAM, ZERO_REG, SFRs and external memory that
  the owner declares stable (their value changes only at scheduler events and a repeated read
  has no further side effect) — through direct or absolute (base 0) addressing only;
* writes only plain register RAM (never an SFR, external memory or the stack);
* is a pure register operation or a jump that either leaves the loop or is the latch.

Such a loop's iteration is a deterministic function of the registers it reads, the PSW and
the stable inputs, and changes nothing but the registers it writes (together its
:func:`footprint`).  At each latch the CPU (``skip_idle`` in ``mcs96.cpu``) compares that
state with the one at the loop's previous latch; two latches are two consecutive iterations
when no jump left the loop's body in between (the exits count, ``Cpu._exits``), nothing wrote
the CPU's state from outside (``Cpu._touch``), no interrupt was entered, and, for a loop that
reads stable devices, the run slice is the same.  Equal states there are a fixed point: every
further iteration is identical until the next event, so it adds the states of the whole number
of iterations that end before the slice ends.  A loop that reads only registers
(:func:`register_only`) keeps its fixed point from one slice to the next: only an interrupt or
a register write can change what it reads.  A fixed point once proven is a fact about the
code: a register-only loop whose latch finds the same state again, after an interrupt or a
visit elsewhere, skips at once with the period it was proven with.  The instructions that
follow run normally, so results are identical with skipping on or off
(``tests/mcs96/test_idle_fuzz.py`` holds it to that over random loops).
"""

from __future__ import annotations

from collections.abc import Callable

from ..errors import IllegalInstruction
from .decode import Aa, Count, Instr
from .opcodes import DIRECT, IMMEDIATE, INDEXED

#: Semantic keys of instructions allowed inside an idle loop.
PURE_SEMS = frozenset({
    "ld", "ldbze", "ldbse", "cmp", "and", "or", "xor", "add", "sub", "addc", "subc", "mulu",
    "mul", "divu", "div", "clr", "not", "neg", "inc", "dec", "ext", "shl", "shr", "shra",
    "norml", "nop", "clrc", "setc", "clrvt", "jcc", "jbc", "jbs", "sjmp", "ljmp",
})
#: Jumps allowed in an idle loop (the latch, and exits from the body).
JUMPS = frozenset({"jcc", "jbc", "jbs", "sjmp", "ljmp"})
_NO_DEST = frozenset({"cmp", "jcc", "jbc", "jbs", "sjmp", "ljmp", "nop", "clrc", "setc",
                      "clrvt"})
MAX_BODY = 8
_SIZE = {"B": 1, "W": 2, "L": 4, "aB": 1, "aW": 2}


def is_latch_candidate(ins: Instr) -> bool:
    """A jump to itself or backwards."""
    if ins.op.sem not in JUMPS:
        return False
    target = ins.values[-1]
    return target <= ins.pc and ins.pc - target < 64


def qualifies(latch: Instr, decode_at: Callable[[int], Instr],
              stable: Callable[[int], bool]) -> bool:
    """Whether the loop from ``latch``'s target to ``latch`` can be skipped.

    ``decode_at(pc)`` decodes the instruction there; ``stable(addr)`` tells whether a data
    read at ``addr`` (below 100H: register file/SFR; above: external memory) is stable.
    """
    head = latch.values[-1]
    end = latch.next_pc
    pc = head
    for _ in range(MAX_BODY):
        try:
            ins = latch if pc == latch.pc else decode_at(pc)
        except IllegalInstruction:
            return False
        if not _pure(ins, head, end, stable):
            return False
        if pc == latch.pc:
            return True
        pc = ins.next_pc
        if not head <= pc <= latch.pc:
            return False
    return False


def iteration_length(latch: Instr, decode_at: Callable[[int], Instr]) -> int:
    """Instructions in one iteration of the (qualifying) loop ending at ``latch``: from its
    head, falling through, to the latch inclusive."""
    pc = latch.values[-1]
    for n in range(1, MAX_BODY + 1):
        if pc == latch.pc:
            return n
        pc = decode_at(pc).next_pc
    raise AssertionError(f"loop ending at {latch.pc:04X}H is longer than {MAX_BODY}")


def register_only(latch: Instr, decode_at: Callable[[int], Instr]) -> bool:
    """Whether the (qualifying) loop ending at ``latch`` reads nothing but immediates and
    register RAM (18H-0FFH, and ZERO_REG): then only an interrupt or a write of a register
    can change what an iteration does, so its fixed point outlives the end of a run slice."""
    head = latch.values[-1]
    pc = head
    for _ in range(MAX_BODY):
        ins = latch if pc == latch.pc else decode_at(pc)
        if not _pure(ins, head, latch.next_pc, _register):
            return False
        if pc == latch.pc:
            return True
        pc = ins.next_pc
    return False  # pragma: no cover - qualifies() bounds the body the same way


def footprint(latch: Instr, decode_at: Callable[[int], Instr]) -> tuple[int, ...]:
    """The register-RAM bytes (18H-0FFH) that the (qualifying) loop ending at ``latch`` reads
    or writes, in address order: with the PSW, all an iteration of a register-only loop
    depends on and changes."""
    out: set[int] = set()
    pc = latch.values[-1]
    for _ in range(MAX_BODY):
        ins = latch if pc == latch.pc else decode_at(pc)
        for kind, value in zip(ins.op.operands, ins.values, strict=True):
            if kind in ("aB", "aW"):
                aa: Aa = value
                if aa.mode == IMMEDIATE:
                    continue
                addr = aa.reg if aa.mode == DIRECT else aa.disp & 0xFFFF
                out.update(range(addr, addr + _SIZE[kind]))
            elif kind in ("B", "W", "L"):
                out.update(range(value, value + _SIZE[kind]))
            elif kind == "cnt" and value.is_reg:
                out.add(value.value)
        if pc == latch.pc:
            break
        pc = ins.next_pc
    return tuple(sorted(a for a in out if 0x18 <= a <= 0xFF))


def _register(addr: int) -> bool:
    return addr < 2 or 0x18 <= addr <= 0xFF


def _pure(ins: Instr, head: int, end: int, stable: Callable[[int], bool]) -> bool:
    op = ins.op
    if op.sem not in PURE_SEMS:
        return False
    if op.sem in JUMPS:
        target = ins.values[-1]
        if ins.pc != end - ins.length and head <= target < end:
            return False  # a jump inside the body other than the latch
    for i, (kind, value) in enumerate(zip(op.operands, ins.values, strict=True)):
        if kind in ("aB", "aW"):
            aa: Aa = value
            if aa.mode == IMMEDIATE:
                continue
            if aa.mode == DIRECT:
                addr = aa.reg
            elif aa.mode == INDEXED and aa.reg == 0:
                addr = aa.disp & 0xFFFF
            else:
                return False  # the address would depend on a register
            if not all(stable((addr + k) & 0xFFFF) for k in range(_SIZE[kind])):
                return False
        elif kind in ("B", "W", "L"):
            size = _SIZE[kind]
            is_dest = i == 0 and op.sem not in _NO_DEST
            if is_dest and not (value >= 0x18 and value + size <= 0x100):
                return False
            if not is_dest and not all(stable(value + k) for k in range(size)):
                return False
            if is_dest and op.sem == "norml" and not 0x18 <= ins.values[1] <= 0xFF:
                return False
        elif kind == "cnt":
            count: Count = value
            if count.is_reg and not stable(count.value):
                return False
    return True
