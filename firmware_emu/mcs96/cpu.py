"""The 8X9XBH CPU core: registers, PSW, interrupts, memory access and exact state counting.

The core executes each instruction through a closure generated once per address
(:mod:`.codegen`); all closures and the run loop share the CPU's mutable state (PC, state
counter, flags, INT_MASK, INT_PENDING) through closure cells.  This module knows nothing of the
on-chip peripherals: the SFR window 02H-17H (apart from INT_MASK and INT_PENDING, which belong
to the CPU) is delegated to a pluggable handler, plain storage by default, and the external bus
to a :class:`~.memory.MemoryBus`.
"""

from __future__ import annotations

import builtins
import operator
import types
from collections.abc import Callable
from typing import Protocol

from ..errors import BusError, EmulationError, EmulatorFault, IllegalInstruction
from . import codegen, facts, idle
from .decode import Instr, decode
from .memory import DEVICE, ROM, UNMAPPED, MemoryBus

# Run-time helpers shared by every generated closure.  They are compiled against the same cells
# as the instruction closures (see codegen.compile_function) so they can update flags and the
# interrupt state directly.
_RUNTIME = {
    "rd8": """
def rd8(a):
    if a >= 256:
        if PG[a >> 8] < 2:
            return M[a]
        return bus_read8(a)
    if a >= 24:
        return R[a]
    if a >= 2:
        if a == 8:
            return IM
        if a == 9:
            return IP
        return sfr_read8(a, states)
    return 0
""",
    "rd16": """
def rd16(a):
    a &= 0xFFFE
    if a >= 256:
        if PG[a >> 8] < 2:
            return MW[a >> 1]
        return bus_read16(a)
    if a >= 24:
        return RW[a >> 1]
    if a >= 2:
        if a == 8:
            return IM | IP << 8
        return sfr_read16(a, states)
    return 0
""",
    "wr8": """
def wr8(a, v):
    nonlocal IM, IP
    if a >= 256:
        t = PG[a >> 8]
        if t == 0:
            M[a] = v
            if CC[a]:
                uncache(a)
        elif t == 2 and bus_write8(a, v) and CC[a]:
            uncache(a)
    elif a >= 24:
        R[a] = v
    elif a >= 2:
        if a == 8:
            IM = v
            upd_irq()
        elif a == 9:
            IP = v
            upd_irq()
        else:
            sfr_write8(a, v, states)
""",
    "wr16": """
def wr16(a, v):
    nonlocal IM, IP
    a &= 0xFFFE
    if a >= 256:
        t = PG[a >> 8]
        if t == 0:
            MW[a >> 1] = v
            if CC[a] or CC[a + 1]:
                uncache(a)
                uncache(a + 1)
        elif t == 2 and bus_write16(a, v) and (CC[a] or CC[a + 1]):
            uncache(a)
            uncache(a + 1)
    elif a >= 24:
        RW[a >> 1] = v
    elif a >= 2:
        if a == 8:
            IM = v & 0xFF
            IP = v >> 8
            upd_irq()
        else:
            sfr_write16(a, v, states)
""",
    "upd_irq": """
def upd_irq():
    nonlocal irq
    irq = 1 if (I and IM & IP) else 0
""",
    "get_psw": """
def get_psw():
    return ((1 if Z else 0) << 15 | (1 if N else 0) << 14 | V << 13 | VT << 12 | C << 11
            | I << 9 | ST << 8 | IM)
""",
    "set_psw": """
def set_psw(v):
    nonlocal Z, N, V, VT, C, I, ST, IM
    Z = v >> 15 & 1
    N = v >> 14 & 1
    V = v >> 13 & 1
    VT = v >> 12 & 1
    C = v >> 11 & 1
    I = v >> 9 & 1
    ST = v >> 8 & 1
    IM = v & 0xFF
    upd_irq()
""",
    "request_irq": """
def request_irq(bits):
    nonlocal IP
    IP |= bits & 0xFF
    upd_irq()
""",
    "take_irq": """
def take_irq():
    nonlocal IP, pc, noirq, slice, nirq
    slice += 1
    nirq += 1
    level = (IM & IP).bit_length() - 1
    IP &= ~(1 << level) & 0xFF
    s = (RW[12] - 2) & 0xFFFF
    RW[12] = s
    wr16(s, pc)
    n = IRQ_ENTRY
    if s >= 256:
        n += IRQ_EXT_STACK + WS[s >> 8]
    v = VECTOR_BASE + 2 * level
    pc = rd16(v)
    n += WS[v >> 8]
    upd_irq()
    noirq = states + n
    if irq_hook is not None:
        irq_hook(level, states)
    return n
""",
    "run_loop": """
def run_loop(limit):
    nonlocal states, stop, slice
    stop = limit
    slice += 1
    while states < stop:
        if irq and states != noirq:
            states += take_irq()
        else:
            n = code[pc]()  # (a block adds the states of all but its last instruction itself)
            states += n
    return states
""",
    "step1": """
def step1():
    nonlocal states, stop, slice
    start = stop = states
    slice += 1
    if irq and states != noirq:
        states += take_irq()
    else:
        n = code[pc]()  # a block stops after its first instruction (states >= stop)
        states += n
    return states - start
""",
    # Called by an idle loop's latch when it jumps back; returns the states to skip (see
    # mcs96.idle).  The state an iteration depends on and changes is the loop's footprint
    # registers and the PSW (``key``; the flags one by one, the PSW they make up, unpacked).
    # Two latches with the same key and the same tag -- no interrupt entry between them (for a
    # register-only loop) or the same run slice (for one that reads stable devices), and no
    # jump out of a loop's body (EXITS) -- are two consecutive iterations, so they prove a
    # fixed point: an iteration from that state ends in it, ``period`` states later.  That is
    # a fact about the code, so a register-only loop keeps it (rec[6]) and skips again at once
    # whenever its latch finds that state, after an interrupt too.  (Outside writes reset the
    # pair: Cpu._touch.)
    "skip_idle": """
def skip_idle(loop_id, end):
    nonlocal icount
    rec = LOOPS[loop_id]
    key = (rec[5](R), Z, N, V, VT, C, I, ST, IM, IP)
    proven = rec[6] if rec[3] else None
    if proven is not None and proven[0] == key:
        period = proven[1]
    else:
        proven = None
        snap = (key, nirq if rec[3] else slice, EXITS[0])
        if rec[0] != snap:
            rec[0] = snap
            rec[1] = end
            return 0
        period = end - rec[1]
    k = (stop - 1 - end) // period
    if k <= 0:  # the slice ends within the next iteration
        if proven is None:
            rec[1] = end
        else:
            rec[0] = None  # (the pair check starts afresh)
        return 0
    rec[1] = end + k * period
    SKIPPED[0] += k * period
    icount += k * rec[4]
    SKIPPED[1] += k * rec[4]
    if rec[3]:
        if proven is None:
            rec[6] = (key, period)
        PARK[0] = rec[2]
        PARK[1] = nirq
    return k * period
""",
    # Whether the CPU is parked: inside a register-only idle loop whose fixed point the last
    # skip proved, with no interrupt taken since and none pending.  Until something outside
    # changes a register or requests an interrupt, it only goes round the loop.
    "parked": """
def parked():
    p = PARK[0]
    return p is not None and nirq == PARK[1] and not irq and p[0] <= pc < p[1] and SKIP
""",
    "miss": """
def miss():
    return compile_at(pc)()
""",
}


def _no_registers(regs) -> tuple:
    """The footprint of an idle loop that names no register RAM (it reads only ZERO_REG)."""
    return ()


class SfrHandler(Protocol):
    """What the CPU needs from whoever owns the SFR window 02H-17H (except 08H/09H).

    ``states`` is the CPU state count at the start of the accessing instruction.  Word
    accesses use even addresses.  ``peek8`` must have no side effects.
    """

    def read8(self, addr: int, states: int) -> int: ...
    def read16(self, addr: int, states: int) -> int: ...
    def write8(self, addr: int, value: int, states: int) -> None: ...
    def write16(self, addr: int, value: int, states: int) -> None: ...
    def peek8(self, addr: int) -> int: ...


class PlainSfrs:
    """The bare CPU's SFR window: plain storage with no peripheral behind it."""

    def __init__(self) -> None:
        self.store = bytearray(0x18)

    def read8(self, addr: int, states: int) -> int:
        return self.store[addr]

    def read16(self, addr: int, states: int) -> int:
        return self.store[addr] | self.store[addr + 1] << 8

    def write8(self, addr: int, value: int, states: int) -> None:
        self.store[addr] = value

    def write16(self, addr: int, value: int, states: int) -> None:
        self.store[addr] = value & 0xFF
        self.store[addr + 1] = value >> 8

    def peek8(self, addr: int) -> int:
        return self.store[addr]

    def is_stable(self, addr: int) -> bool:
        return True  # only the CPU writes plain storage


class ExitCounter:
    """Counts of the accesses that leave the core (see :meth:`Cpu.count_exits`)."""

    _SFR = ("sfr_read8", "sfr_read16", "sfr_write8", "sfr_write16")
    _EXT = ("bus_read8", "bus_read16", "bus_write8", "bus_write16")

    def __init__(self, env: dict):
        self._env = env
        self._saved = {name: env[name] for name in self._SFR + self._EXT}
        #: per access function name, per address: the number of calls
        self.counts: dict[str, dict[int, int]] = {name: {} for name in self._saved}
        self._installed = {name: self._counting(fn, self.counts[name])
                           for name, fn in self._saved.items()}
        env.update(self._installed)

    @staticmethod
    def _counting(fn, per_addr: dict[int, int]):
        def counted(addr, *rest):
            per_addr[addr] = per_addr.get(addr, 0) + 1
            return fn(addr, *rest)
        return counted

    @property
    def sfr(self) -> int:
        """Reads and writes of the SFR window (INT_MASK and INT_PENDING, which the core holds,
        are not counted)."""
        return sum(sum(self.counts[n].values()) for n in self._SFR)

    @property
    def external(self) -> int:
        """Reads and writes of external memory other than plain RAM and ROM."""
        return sum(sum(self.counts[n].values()) for n in self._EXT)

    def stop(self) -> None:
        """Put the uncounted access functions back (where this counter's are still in place)."""
        for name, fn in self._saved.items():
            if self._env[name] is self._installed[name]:
                self._env[name] = fn


class Cpu:
    """An 8X9XBH CPU.

    ``memory`` is the external bus (default: 64 KB of RAM filled with FFH); ``sfr`` the handler
    of the SFR window (default :class:`PlainSfrs`).  After construction the CPU is in its reset
    state: PC = 2080H, PSW = 0, INT_PENDING = 0.
    """

    def __init__(self, memory: MemoryBus | None = None, sfr: SfrHandler | None = None,
                 register_fill: int = 0xFF):
        self.memory = memory if memory is not None else MemoryBus()
        self.sfr = sfr if sfr is not None else PlainSfrs()
        self.regs = bytearray([register_fill & 0xFF]) * 0x100
        self._rw = memoryview(self.regs).cast("H")
        self._mw = memoryview(self.memory.data).cast("H")
        self._cells = {name: types.CellType(0) for name in codegen.CELLS}
        self._code: list[Callable[[], int]] = []
        self._lengths = bytearray(0x10000)
        self._covered = bytearray(0x10000)
        self._factories: dict = {}
        #: Called as ``on_reset()`` after RST or :meth:`reset`, for the chip layer.
        self.on_reset: Callable[[], None] | None = None
        env = {
            "__builtins__": builtins,
            "R": self.regs, "RW": self._rw, "M": self.memory.data, "MW": self._mw,
            "PG": self.memory.page_type, "WS": self.memory.wait_states, "CC": self._covered,
            "code": self._code,
            "bus_read8": self.memory.read8, "bus_read16": self.memory.read16,
            "bus_write8": self.memory.write8, "bus_write16": self.memory.write16,
            "uncache": self._uncache, "compile_at": self._compile_at,
            "chip_reset": self.reset, "irq_hook": None,
            "IRQ_ENTRY": facts.IRQ_ENTRY_STATES, "IRQ_EXT_STACK": facts.EXT_ADDERS["call"],
            "VECTOR_BASE": facts.VECTOR_BASE,
            "SKIP": True,
        }
        # Per idle loop: [last snapshot, state count at its end, (head, end, latch pc),
        # reads registers only (its fixed point outlives a run slice), instructions in one
        # iteration, its footprint's getter, the proven fixed point (state, period) or None].
        self._loops: list[list] = []
        self._latches: dict[int, int] = {}  # latch pc -> its record in _loops
        #: Compiled blocks of more than one instruction: first address -> last byte.
        self._blocks: dict[int, int] = {}
        self._inside = bytearray(0x10000)  # 1 where an instruction starts inside a block
        self._targets = bytearray(0x10000)  # 1 where a block's jump or call leads
        #: Whether straight runs of ROM code compile into one closure (results are identical
        #: either way; off, every instruction has its own).
        self.blocks = True
        self._skipped = [0, 0]  # states, instructions skipped in idle loops so far
        self._env = env
        env["LOOPS"] = self._loops
        env["SKIPPED"] = self._skipped
        self._park = [None, 0]  # the parked loop's (head, end, latch pc), nirq at its skip
        env["PARK"] = self._park
        #: Jumps taken out of idle loops' bodies so far (codegen.EXIT_TAKEN / EXIT_FALL): in
        #: the snapshot, so that a loop left and entered again between two latches never
        #: passes for two consecutive iterations.
        self._exits = [0]
        env["EXITS"] = self._exits
        self._attach_sfr_env()
        for name, src in _RUNTIME.items():
            env[name] = codegen.bind(codegen.compile_function(src, name), env, self._cells)
        self._miss = env["miss"]
        self._code.extend([self._miss] * 0x10000)
        self.memory.on_change = self._memory_changed
        self.reset()

    # --- wiring ---------------------------------------------------------------------------
    def _attach_sfr_env(self) -> None:
        s = self.sfr
        self._env.update(sfr_read8=s.read8, sfr_read16=s.read16, sfr_write8=s.write8,
                         sfr_write16=s.write16)

    def attach_sfr(self, handler: SfrHandler) -> None:
        """Replace the SFR handler (the chip layer attaches its peripherals here)."""
        self.sfr = handler
        self._attach_sfr_env()

    def set_irq_hook(self, hook: Callable[[int, int], None] | None) -> None:
        """``hook(level, states)`` is called at every interrupt entry (tracing, statistics)."""
        self._env["irq_hook"] = hook

    # --- state ----------------------------------------------------------------------------
    def _get(self, name: str):
        return self._cells[name].cell_contents

    def _touch(self) -> None:
        """State changed from outside (a register, memory, PC, PSW, a reset): not parked, and no
        idle loop may take its next latch for the iteration after its last one."""
        self._park[0] = None
        for rec in self._loops:
            rec[0] = None

    def _set(self, name: str, value) -> None:
        self._cells[name].cell_contents = value

    @property
    def pc(self) -> int:
        return self._get("pc")

    @pc.setter
    def pc(self, value: int) -> None:
        self._touch()
        self._set("pc", value & 0xFFFF)

    @property
    def psw(self) -> int:
        """The 16-bit PSW as PUSHF pushes it (flags in the high byte, INT_MASK in the low)."""
        return self._env["get_psw"]()

    @psw.setter
    def psw(self, value: int) -> None:
        self._touch()
        self._env["set_psw"](value & 0xFFFF)

    @property
    def states(self) -> int:
        """States executed since construction (never reset, not even by RST)."""
        return self._cells["states"].cell_contents

    @property
    def int_mask(self) -> int:
        return self._get("IM")

    @property
    def int_pending(self) -> int:
        return self._get("IP")

    @property
    def sp(self) -> int:
        return self._rw[facts.SP_ADDR >> 1]

    @sp.setter
    def sp(self, value: int) -> None:
        self._touch()
        self._rw[facts.SP_ADDR >> 1] = value & 0xFFFF

    def request_interrupt(self, level: int) -> None:
        """Set INT_PENDING bit ``level`` (0-7), as a peripheral's event does."""
        if not 0 <= level <= 7:
            raise EmulationError(f"interrupt level {level} is not 0..7")
        self._env["request_irq"](1 << level)

    def interrupt_ready(self) -> bool:
        """True if an interrupt would be accepted at the next instruction boundary."""
        return bool(self._get("irq")) and self._get("states") != self._get("noirq")

    # --- memory API (data view: below 100H is the register file and SFRs) -----------------
    def read8(self, addr: int) -> int:
        """Read a byte as an instruction would (SFR reads may have side effects)."""
        return self._env["rd8"](addr & 0xFFFF)

    def read16(self, addr: int) -> int:
        """Read a little-endian word at any address (an odd address reads two bytes)."""
        addr &= 0xFFFF
        if addr & 1:
            return self.read8(addr) | self.read8((addr + 1) & 0xFFFF) << 8
        return self._env["rd16"](addr)

    def write8(self, addr: int, value: int) -> None:
        self._touch()
        self._env["wr8"](addr & 0xFFFF, value & 0xFF)

    def write16(self, addr: int, value: int) -> None:
        addr &= 0xFFFF
        value &= 0xFFFF
        self._touch()
        if addr & 1:
            self.write8(addr, value & 0xFF)
            self.write8((addr + 1) & 0xFFFF, value >> 8)
        else:
            self._env["wr16"](addr, value)

    @property
    def parked(self) -> bool:
        """Whether the CPU is parked in a proven register-only idle loop: until an interrupt
        request or an outside write, it only goes round the loop (see ``N8097BH.advance_to``).
        Writes through this API, ``pc``/``psw``/``sp``, ``load`` and a reset unpark it."""
        return self._env["parked"]()

    @property
    def instructions(self) -> int:
        """Instructions executed so far, those of skipped idle-loop iterations included (the
        real chip executes them); interrupt entries are not instructions.  A statistic: like
        ``states`` it runs on across resets."""
        return self._cells["icount"].cell_contents

    @property
    def interrupts(self) -> int:
        """Interrupt entries so far (a statistic; runs on across resets)."""
        return self._cells["nirq"].cell_contents

    @property
    def run_slices(self) -> int:
        """Entries into the core so far: calls of :meth:`run_until` and :meth:`step`, and
        interrupt entries (a statistic; runs on across resets)."""
        return self._cells["slice"].cell_contents

    def count_exits(self) -> ExitCounter:
        """Start counting the accesses this CPU's instructions make outside the core: the SFR
        window (the chip's peripherals) and external memory that is not plain RAM or ROM
        (devices, unmapped space).  Each is a call out of the instruction into Python.  For
        profiling: counting slows the core.  Stop with :meth:`ExitCounter.stop`; a later
        :meth:`attach_sfr` ends the counting of SFR accesses."""
        return ExitCounter(self._env)

    @property
    def skipped_states(self) -> int:
        """States skipped in idle loops so far (a statistic; the emulated state is unaffected)."""
        return self._skipped[0]

    @property
    def skipped_instructions(self) -> int:
        """Instructions of skipped idle-loop iterations so far (counted in ``instructions``;
        ``instructions - skipped_instructions`` is what the emulator actually ran)."""
        return self._skipped[1]

    @property
    def skip_idle_loops(self) -> bool:
        """Whether provably idle busy-wait loops are skipped (results are identical either way)."""
        return self._env["SKIP"]

    @skip_idle_loops.setter
    def skip_idle_loops(self, on: bool) -> None:
        self._env["SKIP"] = bool(on)

    def is_stable(self, addr: int) -> bool:
        """Whether a data read at ``addr`` returns the same value, with no further side effect,
        until the next scheduler event (see :mod:`.idle`)."""
        addr &= 0xFFFF
        if addr >= 0x100:
            page = self.memory.page_type[addr >> 8]
            if page < DEVICE or page == UNMAPPED:
                return True
            dev = self.memory.device_at(addr)
            return dev is None or getattr(dev, "stable", False)
        if addr >= 0x18 or addr < 2 or addr in (facts.INT_MASK_ADDR, facts.INT_PENDING_ADDR):
            return True
        check = getattr(self.sfr, "is_stable", None)
        return bool(check(addr)) if check is not None else False

    def peek8(self, addr: int) -> int:
        """Read a byte without side effects (for debuggers and tracers)."""
        addr &= 0xFFFF
        if addr >= 0x100:
            return self.memory.peek8(addr)
        if addr >= 0x18:
            return self.regs[addr]
        if addr == facts.INT_MASK_ADDR:
            return self._get("IM")
        if addr == facts.INT_PENDING_ADDR:
            return self._get("IP")
        if addr >= 2:
            return self.sfr.peek8(addr)
        return 0

    def load(self, addr: int, data: bytes) -> None:
        """Place ``data`` at ``addr``: below 100H into the register file, else into external
        memory (whatever its type, as a programmer would)."""
        self._touch()
        data = bytes(data)
        if addr < 0x100:
            n = min(len(data), 0x100 - addr)
            for i in range(n):
                self.write8(addr + i, data[i])
            data, addr = data[n:], 0x100
        if data:
            self.memory.load(addr, data)

    def fetch_byte(self, addr: int) -> int:
        """A byte as the instruction fetch sees it (external memory even below 100H)."""
        return self.memory.fetch8(addr & 0xFFFF)

    # --- code cache -----------------------------------------------------------------------
    def decode_at(self, pc: int) -> Instr:
        return decode(self.fetch_byte, pc & 0xFFFF)

    def _block_at(self, pc: int) -> list[Instr]:
        """The instructions one closure runs from ``pc``: a straight run (see
        :func:`.codegen.generate_block`) while the code is in ROM, which no instruction can
        write (code in RAM may be rewritten by the instruction before it: one at a time)."""
        ins = self.decode_at(pc)
        instrs = [ins]
        if not self.blocks or (self._inside[pc] and not self._targets[pc]):
            # entered inside a block, not by a jump (an interrupt returned there, a run
            # stopped there): one instruction at a time to the end of that block, rather
            # than compile another
            return instrs
        page = self.memory.page_type
        end = pc + ins.length - 1
        if page[pc >> 8] != ROM or end > 0xFFFF or page[end >> 8] != ROM:
            return instrs
        ends = codegen.BLOCK_ENDS
        while ins.op.sem not in ends and len(instrs) < codegen.MAX_BLOCK:
            nxt = ins.pc + ins.length
            if nxt > 0xFFFF or page[nxt >> 8] != ROM:
                break
            try:
                ins = self.decode_at(nxt)
            except IllegalInstruction:
                break  # it faults when it is reached, on its own
            end = nxt + ins.length - 1
            if end > 0xFFFF or page[end >> 8] != ROM:
                break
            instrs.append(ins)
        return instrs

    def _mark_targets(self, instrs: list[Instr]) -> None:
        """Remember where the jumps and calls of a block lead (and where calls return): a
        block starts there even inside another block.  Code already compiled there one
        instruction at a time is compiled again, as a block."""
        targets, inside, code, miss = self._targets, self._inside, self._code, self._miss
        for ins in instrs:
            sem = ins.op.sem
            if sem in codegen.CONDITIONAL or sem in ("sjmp", "ljmp"):
                dests = (ins.values[-1],)
            elif sem in ("scall", "lcall"):
                dests = (ins.values[0], ins.next_pc)
            else:
                continue
            for t in dests:
                if not targets[t]:
                    targets[t] = 1
                    if inside[t] and t not in self._blocks and code[t] is not miss:
                        code[t] = miss

    def _loop_id(self, ins: Instr) -> int | None:
        """The idle-loop record of ``ins`` if it is the latch of a provably idle loop (one
        record per latch, whichever block ends with it)."""
        loop_id = self._latches.get(ins.pc)
        if loop_id is not None:
            return loop_id
        if idle.is_latch_candidate(ins) and idle.qualifies(ins, self.decode_at, self.is_stable):
            # code compiled over the body before the loop was known does not count its exits
            # (the code only: another loop over these bytes keeps its record)
            self._drop_code(ins.values[-1], ins.pc, loops=False)
            loop_id = len(self._loops)
            regs = idle.footprint(ins, self.decode_at)
            self._loops.append([None, 0, (ins.values[-1], ins.next_pc, ins.pc),
                                idle.register_only(ins, self.decode_at),
                                idle.iteration_length(ins, self.decode_at),
                                operator.itemgetter(*regs) if regs else _no_registers, None])
            self._latches[ins.pc] = loop_id
        return loop_id

    def _exit_flags(self, ins: Instr) -> int:
        """Whether ``ins`` leaves the body of a known idle loop: a jump in it other than its
        latch (codegen.EXIT_TAKEN), or its latch if that is conditional (EXIT_FALL)."""
        if ins.op.sem not in idle.JUMPS or not self._latches:
            return 0
        flags = 0
        for loop_id in self._latches.values():
            head, end, latch = self._loops[loop_id][2]
            if head <= ins.pc < end:
                if ins.pc != latch:
                    flags |= codegen.EXIT_TAKEN
                elif ins.op.sem in codegen.CONDITIONAL:
                    flags |= codegen.EXIT_FALL
        return flags

    def _compile_at(self, pc: int):
        instrs = self._block_at(pc)
        if len(instrs) == 1:
            loop_id = self._loop_id(instrs[0])
            src, params = codegen.generate(instrs[0], self.memory, loop_id,
                                           self._exit_flags(instrs[0]))
        else:
            loop_ids = [self._loop_id(ins) for ins in instrs]
            exits = [self._exit_flags(ins) for ins in instrs]
            src, params = codegen.generate_block(instrs, self.memory, loop_ids, exits)
            self._mark_targets(instrs)
        code = codegen.compile_function(src, "mk")
        mk = self._factories.get(code)
        if mk is None:
            mk = self._factories[code] = codegen.bind(code, self._env, self._cells)
        fn = mk(*params)
        self._code[pc] = fn
        self._lengths[pc] = instrs[0].length
        last = instrs[-1]
        end = last.pc + last.length - 1
        if len(instrs) > 1:
            self._blocks[pc] = end
            inside = self._inside
            for ins in instrs[1:]:
                inside[ins.pc] = 1
        for i in range(pc, end + 1):
            self._covered[i & 0xFFFF] = 1
        return fn

    def _uncache(self, addr: int) -> None:
        """External RAM at ``addr`` was written: drop instructions that cover it (blocks are
        never in RAM)."""
        self._drop_code(addr, addr, blocks=False)
        self._covered[addr] = 0

    def _memory_changed(self, start: int | None, end: int | None) -> None:
        if start is None:
            self.flush_code_cache()
        else:
            self._drop_code(start, end)

    def _drop_code(self, start: int, end: int, blocks: bool = True, loops: bool = True) -> None:
        """Bytes ``start..end`` changed: forget the compiled instructions that cover any of
        them (an instruction is at most 7 bytes long; a block is listed in ``_blocks``) and,
        with ``loops``, re-check idle loops over them."""
        code, lengths, miss = self._code, self._lengths, self._miss
        for q in range(start - 6, end + 1):
            p = q & 0xFFFF  # code wraps round the top of memory
            # starts inside the range, or starts before it and reaches into it
            if code[p] is not miss and (q >= start or start - q < lengths[p]):
                code[p] = miss
        if blocks and self._blocks:
            self._drop_blocks(start, end)
        if loops and self._loops:
            self._drop_loops(start, end)

    def _drop_blocks(self, start: int, end: int) -> None:
        for p, last in list(self._blocks.items()):
            if p <= end and start <= last:
                self._code[p] = self._miss
                del self._blocks[p]
                self._inside[p + 1:last + 1] = bytes(last - p)

    def _drop_loops(self, start: int, end: int) -> None:
        """Code in ``start..end`` changed: latches of idle loops over it must be re-checked
        (and every block that ends with one)."""
        self._park[0] = None
        for loop_id, rec in enumerate(self._loops):
            head, stop, latch = rec[2]
            if head <= end and start < stop:
                self._code[latch] = self._miss
                if self._latches.get(latch) == loop_id:
                    del self._latches[latch]
                if self._blocks:
                    self._drop_blocks(latch, latch)

    def flush_code_cache(self) -> None:
        """Forget every compiled instruction (after a memory-map change or a bulk load)."""
        miss = self._miss
        code = self._code
        for i in range(0x10000):
            code[i] = miss
        self._covered[:] = bytes(0x10000)
        self._park[0] = None
        self._loops.clear()
        self._latches.clear()
        self._blocks.clear()
        self._inside[:] = bytes(0x10000)
        self._targets[:] = bytes(0x10000)

    # --- execution ------------------------------------------------------------------------
    def reset(self) -> None:
        """Chip reset: PC = 2080H, PSW = 0 (flags, I, INT_MASK), INT_PENDING = 0."""
        self._touch()
        self._set("pc", facts.RESET_PC)
        self._env["set_psw"](0)
        self._set("IP", 0)
        self._set("noirq", -1)  # no boundary is blocked: an interrupt may enter at once
        self._env["upd_irq"]()
        if self.on_reset is not None:
            self.on_reset()

    def step(self) -> int:
        """Execute one instruction (or one interrupt entry); return the states it took."""
        try:
            return self._env["step1"]()
        except BusError as exc:
            raise self._located(exc) from exc
        except EmulationError:
            raise
        except Exception as exc:  # a bug or a device failure: name where it happened
            raise EmulatorFault(f"internal error at PC={self.pc:04X}H: {exc!r}") from exc

    def run(self, states: int) -> int:
        """Run until at least ``states`` more states have passed; return the states run."""
        start = self._get("states")
        self.run_until(start + states)
        return self._get("states") - start

    def run_until(self, state: int) -> int:
        """Run until the state counter reaches ``state`` (stopping at the first instruction
        boundary at or after it); return the new state count."""
        try:
            return self._env["run_loop"](state)
        except BusError as exc:
            raise self._located(exc) from exc
        except EmulationError:
            raise
        except Exception as exc:
            raise EmulatorFault(f"internal error at PC={self.pc:04X}H: {exc!r}") from exc

    def _located(self, exc: BusError) -> BusError:
        """A device failure, with the address of the instruction that made the access."""
        if getattr(exc, "pc", None) is not None:
            return exc
        located = BusError(f"{exc} (instruction at PC={self.pc:04X}H)")
        located.pc = self.pc
        return located

    def stop_at(self, state: int) -> None:
        """Lower the end of the current run (an SFR write that creates an earlier event)."""
        cell = self._cells["stop"]
        if state < cell.cell_contents:
            cell.cell_contents = state
