"""The N8097BH: the 8X9XBH CPU with its on-chip peripherals attached.

The chip owns the SFR window (read and write meanings differ, §1.2 of the reference sheet), the
peripherals and the chip's pins (:class:`~.signals.Signal` objects by name).  Peripherals are
computed from the CPU state counter when read and schedule an event for each thing that happens
at a given state (an HSO match, the end of an A/D conversion, a serial TI/RI, a timer overflow,
the watchdog): the event's callback gets the exact state.  The CPU runs as a *processor* of the
scheduler, up to each event; when it creates an event earlier than the end of its current run
(an HSO entry due soon), it stops there first.

It offers the :class:`~firmware_emu.mcs96.Cpu` memory and run API, with the peripherals live, so
a bare chip runs a program without any other wiring (it then makes its own scheduler), and
``chip.observe``, the observation API (:mod:`.observe`).
"""

from __future__ import annotations

from collections.abc import Callable

from ..errors import EmulationError
from ..mcs96 import Cpu, MemoryBus
from ..scheduler import Scheduler, StateClock
from . import regs
from .adc import Adc
from .hsi import Hsi
from .hso import Hso
from .observe import ChipObserver
from .pwm import Pwm
from .resetlog import ResetLog
from .serial import SerialPort
from .signals import Signal
from .timers import Timers, Watchdog

INPUT_PINS = ("HSI.0", "HSI.1", "HSI.2", "HSI.3", "EXTINT", "ACH7", "T2CLK", "T2RST", "RXD")
OUTPUT_PINS = ("HSO.0", "HSO.1", "HSO.2", "HSO.3", "HSO.4", "HSO.5", "P2.5", "P2.6", "P2.7",
               *(f"P1.{n}" for n in range(8)))
P2_WRITABLE = 0xE1  # P2.0, P2.5, P2.6, P2.7 latches
P2_RESET = 0xC1

# SFRs whose reads are stable between scheduler events (see firmware_emu.mcs96.idle):
# everything except HSI_TIME (its read moves the FIFO), TIMER1 (counts every 8 states), PORT0
# (analog inputs sampled live) and PORT2 (carries the PWM waveform).
_UNSTABLE = frozenset({0x04, 0x05, 0x0A, 0x0B, 0x0E, 0x10})


class N8097BH:
    """An N8097BH chip.

    ``xtal_hz``: crystal frequency (default 12 MHz; one state = 3 XTAL periods).
    ``memory``: the external bus (default: 64 KB RAM).  ``scheduler``: the shared emulated
    clock (default: a private one).  ``origin_ps``: global time of this chip's state 0.
    """

    def __init__(self, xtal_hz: int = 12_000_000, memory: MemoryBus | None = None,
                 scheduler: Scheduler | None = None, origin_ps: int = 0, name: str = "chip"):
        self.name = name
        self._pending_cause: str | None = None  # set by reset() for the CPU's on_reset hook
        self.clock = StateClock(xtal_hz, origin_ps)
        self.scheduler = scheduler if scheduler is not None else Scheduler()
        self.cpu = Cpu(memory, sfr=_ChipSfrs(self))
        self._states_cell = self.cpu._cells["states"]  # the CPU's state counter (read only)
        self._parked = self.cpu._env["parked"]
        #: The time a deferred advance is owed to (see advance_to), or None.
        self._owed: int | None = None
        #: A time (ps) the CPU has certainly reached: ``clock.states_to_ps`` of its state count
        #: after the last run this chip made (the count only grows, so it is never ahead of
        #: the CPU; runs made by others leave it behind, which costs only the exact check).
        self._ready_ps = origin_ps
        #: Statistic: advances deferred (the CPU was parked) and later settled in one run.
        self.deferred_advances = 0
        self._event_names: dict[str, str] = {}
        self._origin_ps = self.clock.origin_ps
        self._state_num = self.clock.state_ps.numerator
        self._state_den = self.clock.state_ps.denominator
        self.memory = self.cpu.memory
        self._scheduler_at = self.scheduler.at
        self._cpu_stop_at = self.cpu.stop_at
        #: The observation API: listeners for bus accesses, SFR and PWM writes, pins.
        self.observe = ChipObserver(self, _ChipSfrs)
        self.pins: dict[str, Signal] = {n: Signal(f"{name}.{n}") for n in INPUT_PINS}
        self.pins.update({n: Signal(f"{name}.{n}") for n in OUTPUT_PINS})
        self.pins["RXD"].level = 1
        self.ios1 = 0
        self.ioc0 = 0
        self.ioc1 = 0
        #: Resets after power-on: the first and last few ``(state, cause)`` and a count per
        #: cause (bounded: a chip in a reset loop resets a million times a second).
        self.resets = ResetLog()
        self.timers = Timers(self)
        self.watchdog = Watchdog(self)
        self.hso = Hso(self)
        self.hsi = Hsi(self)
        self.pwm = Pwm(self)
        self.adc = Adc(self)
        self.serial = SerialPort(self)
        self.ports = _Ports(self)
        self.pins["EXTINT"].connect(lambda lvl, t: self._extint_pin(lvl, t, from_ach7=False))
        self.pins["ACH7"].connect(lambda lvl, t: self._extint_pin(lvl, t, from_ach7=True))
        self.pins["T2CLK"].connect(self._t2clk)
        self.pins["T2RST"].connect(self._t2rst)
        self.cpu.on_reset = self._cpu_reset
        self.scheduler.add_processor(self)
        self._reset_peripherals(0)

    # --- pins and events ------------------------------------------------------------------
    def pin(self, name: str) -> Signal:
        try:
            return self.pins[name]
        except KeyError:
            raise EmulationError(f"{self.name} has no pin {name!r} (pins: "
                                 f"{', '.join(sorted(self.pins))})") from None

    def at_state(self, state: int, callback: Callable, *args, name: str = ""):
        """Schedule ``callback(state, *args)`` at the chip's ``state``; the CPU stops there."""
        full = self._event_names.get(name)
        if full is None:
            full = self._event_names[name] = f"{self.name}: {name}"
        # self.clock.states_to_ps(state), inline
        event = self._scheduler_at(self._origin_ps + state * self._state_num // self._state_den,
                                   callback, state, *args, name=full, owner=self)
        self._cpu_stop_at(state)
        return event

    def rearm_at_state(self, event, state: int, *args) -> None:
        """Schedule ``event``, one :meth:`at_state` made (pending, ran or cancelled), again:
        ``callback(state, *args)`` at ``state``, as a new :meth:`at_state` would (a fresh
        place in the queue; a pending one is moved), without making a new event."""
        event.args = (state, *args)
        # self.clock.states_to_ps(state), inline
        event.reschedule(self._origin_ps + state * self._state_num // self._state_den)
        self._cpu_stop_at(state)

    def now_ps(self) -> int:
        """Global time (ps) of the CPU's present state (``clock.states_to_ps(cpu.states)``;
        during an instruction: its start state, where a device access happens)."""
        return (self._origin_ps
                + self._states_cell.cell_contents * self._state_num // self._state_den)

    def interrupt(self, level: int) -> None:
        if self._owed is not None:
            self.settle()
        self.cpu.request_interrupt(level)

    def _extint_pin(self, level: int, time_ps: int, from_ach7: bool) -> None:
        if level and bool(self.ioc1 & regs.MASK.IOC1_EXT_ACH7) == from_ach7:
            self.interrupt(regs.INT_EXTINT)

    def _t2clk(self, level: int, time_ps: int) -> None:
        if not self.ioc0 & regs.MASK.IOC0_T2CLK_HSI1:
            self.timers.t2_clock_edge(self.clock.ps_to_states_ceil(time_ps))

    def _t2rst(self, level: int, time_ps: int) -> None:
        ioc0 = self.ioc0
        if level and ioc0 & regs.MASK.IOC0_T2_EXTRST and not ioc0 & regs.MASK.IOC0_T2RST_HSI0:
            self.timers.t2_reset(self.clock.ps_to_states_ceil(time_ps))

    # --- reset ----------------------------------------------------------------------------
    def reset(self, state: int | None = None, cause: str = "reset") -> None:
        """Reset the chip (RESET pin, watchdog, RST): CPU and peripherals, not register RAM."""
        self.settle()
        state = self.cpu.states if state is None else state
        self.resets.record(state, cause)
        self._pending_cause = cause
        self.cpu.reset()  # calls _cpu_reset

    def _cpu_reset(self) -> None:
        cause = self._pending_cause
        self._pending_cause = None
        state = self.cpu.states
        if cause is None:  # RST instruction
            self.resets.record(state, "RST instruction")
        self._reset_peripherals(state)

    def _reset_peripherals(self, state: int) -> None:
        self.ios1 = 0
        self.ioc0 = 0
        self.ioc1 = regs.MASK.IOC1_PWM  # reset: IOC1 = (IOC1 & AEh) | 01h (MAME); P2.5 = PWM
        self.timers.reset(state)
        self.watchdog.reset(state)
        self.hso.reset(state)
        self.hsi.reset(state)
        self.ports.reset(state)
        self.pwm.reset(state)
        self.pwm.set_enabled(True, state)
        self.adc.reset(state)
        self.serial.reset(state)

    # --- processor interface --------------------------------------------------------------
    def advance_to(self, time_ps: int) -> None:
        """Run the CPU to the first instruction boundary at or after ``time_ps``.

        The CPU's run ends early where a peripheral scheduled an event (``at_state``).  The
        CPU returns there only if an event is still due at or before the state it reached, so
        that the scheduler runs it first.  If the event is gone (a reset cancelled it), the
        CPU runs on, to the next pending event or to ``time_ps``: returning early then would
        leave the CPU behind the clock with nothing to advance it again.

        A CPU parked in a proven register-only idle loop (no interrupt pending; see
        ``Cpu.parked``) defers the advance: until the next event (which the scheduler
        guarantees is not before ``time_ps``) it can only go round the loop, reading and
        writing nothing but its registers, so nobody can tell.  It runs there at
        :meth:`settle`, which the scheduler calls before this chip's events and at the end of
        a run, and which everything that touches the chip from outside calls first (an
        interrupt request, the host's side of a board's mailbox).
        """
        if time_ps <= self._ready_ps:  # the last run already ended at or after time_ps
            return
        # clock.ps_to_states_ceil(time_ps), inline: a board already there (its last
        # instruction ended at or after time_ps) returns at once
        target = -((self._origin_ps - time_ps) * self._state_den // self._state_num)
        if self._states_cell.cell_contents >= target:
            return
        if self._parked():
            self._owed = time_ps
            self.deferred_advances += 1
            return
        self._owed = None
        self._run_to(time_ps, target)

    def settle(self) -> None:
        """Run a deferred advance now (a no-op if there is none)."""
        time_ps = self._owed
        if time_ps is not None:
            self._owed = None
            self._run_to(time_ps, self.clock.ps_to_states_ceil(time_ps))

    def _run_to(self, time_ps: int, target: int) -> None:
        run_until = self.cpu.run_until
        states = run_until(target)
        while states < target:  # stopped short: at an event, or where one was cancelled
            due = self.scheduler.peek_time()
            if due is not None and due < time_ps:
                due_state = self.clock.ps_to_states_ceil(due)
                if due_state <= states:
                    break  # the scheduler runs that event, then advances us again
                states = run_until(due_state)
            else:
                states = run_until(target)
        # clock.states_to_ps(states), inline
        self._ready_ps = self._origin_ps + states * self._state_num // self._state_den

    # --- the Cpu API, with the peripherals live -------------------------------------------
    @property
    def pc(self) -> int:
        self.settle()
        return self.cpu.pc

    @pc.setter
    def pc(self, value: int) -> None:
        self.settle()
        self.cpu.pc = value

    @property
    def psw(self) -> int:
        self.settle()
        return self.cpu.psw

    @psw.setter
    def psw(self, value: int) -> None:
        self.settle()
        self.cpu.psw = value

    @property
    def states(self) -> int:
        if self._owed is not None:
            self.settle()
        return self.cpu.states

    def load(self, addr: int, data: bytes) -> None:
        self.settle()
        self.cpu.load(addr, data)

    def read8(self, addr: int) -> int:
        self.settle()
        return self.cpu.read8(addr)

    def read16(self, addr: int) -> int:
        self.settle()
        return self.cpu.read16(addr)

    def write8(self, addr: int, value: int) -> None:
        self.settle()
        self.cpu.write8(addr, value)

    def write16(self, addr: int, value: int) -> None:
        self.settle()
        self.cpu.write16(addr, value)

    def peek8(self, addr: int) -> int:
        self.settle()
        return self.cpu.peek8(addr)

    def step(self) -> int:
        """Run the events due now, then one instruction (or interrupt entry)."""
        self.scheduler.run_until(max(self.scheduler.now, self.clock.states_to_ps(self.cpu.states)))
        return self.cpu.step()

    def run(self, states: int) -> int:
        """Run (the whole scheduler) until this chip has run at least ``states`` more states."""
        start = self.cpu.states
        self.run_until_state(start + states)
        return self.cpu.states - start

    def run_until_state(self, state: int) -> None:
        self.scheduler.run_until(max(self.scheduler.now, self.clock.states_to_ps(state)))


class _Ports:
    """Ports 0-2.  P1 and P2.6/P2.7 are quasi-bidirectional: a read gives latch AND the level
    the outside world pulls the pin to (``p1_external``, default all high)."""

    def __init__(self, chip: N8097BH):
        self.chip = chip
        self.p1_latch = 0x00  # the pin signals start low; reset drives them to the latches
        self.p2_latch = 0x00
        self.p1_external = 0xFF
        self.p2_external = 0xFF
        self._p1_pins = tuple(chip.pins[f"P1.{n}"] for n in range(8))

    def reset(self, state: int) -> None:
        self.write_p1(0xFF, state)
        self.write_p2(P2_RESET, state)

    def write_p1(self, value: int, state: int) -> None:
        changed = value ^ self.p1_latch
        self.p1_latch = value
        if changed:
            t = self.chip.clock.states_to_ps(state)
            for n, pin in enumerate(self._p1_pins):
                if changed >> n & 1:
                    pin.set(value >> n & 1, t)

    def write_p2(self, value: int, state: int) -> None:
        value = (value & P2_WRITABLE) | (self.p2_latch & ~P2_WRITABLE)
        changed = value ^ self.p2_latch
        self.p2_latch = value
        t = self.chip.clock.states_to_ps(state)
        for n in (5, 6, 7):
            if changed >> n & 1:
                self.chip.pins[f"P2.{n}"].set(value >> n & 1, t)
        if changed & 0x20:
            self.chip.pwm.refresh(state)

    def read_p0(self, state: int) -> int:
        t = self.chip.clock.states_to_ps(state)
        value = 0
        for n, source in enumerate(self.chip.adc.sources):
            if source is not None and source(t) >= 2.5:
                value |= 1 << n
        return value

    def read_p1(self, state: int) -> int:
        return self.p1_latch & self.p1_external

    def read_p2(self, state: int) -> int:
        chip = self.chip
        pins = chip.pins
        value = self.p2_latch & 0x01  # TXD latch (idle high)
        value |= pins["RXD"].level << 1
        value |= pins["EXTINT"].level << 2
        value |= pins["T2CLK"].level << 3
        value |= pins["T2RST"].level << 4
        value |= chip.pwm.pin_level(state) << 5
        value |= self.p2_latch & self.p2_external & 0xC0
        return value


class _ChipSfrs:
    """The SFR handler the CPU delegates 02H-17H to (08H/09H stay with the CPU)."""

    def __init__(self, chip: N8097BH):
        self.chip = chip

    # byte reads -------------------------------------------------------------------------
    def read8(self, addr: int, state: int) -> int:
        c = self.chip
        if addr == 0x02:
            return c.adc.result_word() & 0xFF
        if addr == 0x03:
            return c.adc.result_word() >> 8
        if addr == 0x04:
            return c.hsi.time_lo()
        if addr == 0x05:
            return c.hsi.read_time_hi(state)
        if addr == 0x06:
            return c.hsi.status()
        if addr == 0x07:
            return c.serial.rx_byte
        if addr == 0x0A:
            return c.timers.timer1(state) & 0xFF
        if addr == 0x0B:
            return c.timers.timer1(state) >> 8
        if addr == 0x0C:
            return c.timers.t2 & 0xFF
        if addr == 0x0D:
            return c.timers.t2 >> 8
        if addr == 0x0E:
            return c.ports.read_p0(state)
        if addr == 0x0F:
            return c.ports.read_p1(state)
        if addr == 0x10:
            return c.ports.read_p2(state)
        if addr == 0x11:
            return c.serial.read_stat(state)
        if addr == 0x15:
            return c.hso.ios0_bits()
        if addr == 0x16:
            value = c.ios1
            c.ios1 &= 0xC0  # reading IOS1 clears the timer and software-timer flags
            return value
        return 0xFF  # 12H-14H, 17H: nothing to read on the 8X9XBH

    def read16(self, addr: int, state: int) -> int:
        c = self.chip
        if addr == 0x0A:
            return c.timers.timer1(state)
        if addr == 0x0C:
            return c.timers.t2
        if addr == 0x02:  # AD_RESULT: its two bytes at once
            return c.adc.result_word()
        return self.read8(addr, state) | self.read8(addr + 1, state) << 8

    # byte writes ------------------------------------------------------------------------
    def write8(self, addr: int, value: int, state: int) -> None:
        c = self.chip
        # (the SFRs a servo loop writes every period first: the addresses are distinct, so
        # the order of the tests is only a matter of speed)
        if addr == 0x02:
            c.adc.write_command(value, state)
        elif addr == 0x04:
            c.hso.write_time_lo(value, state)
        elif addr == 0x05:
            c.hso.write_time_hi(value, state)
        elif addr == 0x06:
            c.hso.write_command(value, state)
        elif addr == 0x17:
            c.pwm.write(value, state)
        elif addr == 0x0F:
            c.ports.write_p1(value, state)
        elif addr == 0x0A:
            c.watchdog.write(value, state)
        elif addr == 0x03:
            c.hsi.write_mode(value, state)
        elif addr == 0x07:
            c.serial.write_sbuf(value, state)
        elif addr == 0x0E:
            c.serial.write_baud(value, state)
        elif addr == 0x10:
            c.ports.write_p2(value, state)
        elif addr == 0x11:
            c.serial.write_con(value, state)
        elif addr == 0x15:
            c.ioc0 = value & ~regs.MASK.IOC0_T2_RESET  # bit 1 is a strobe, not stored
            if value & regs.MASK.IOC0_T2_RESET:
                c.timers.t2_reset(state)
        elif addr == 0x16:
            c.ioc1 = value
            c.pwm.set_enabled(bool(value & regs.MASK.IOC1_PWM), state)
        # 0BH-0DH (timer high bytes / TIMER2) and 12H-14H are read-only or reserved: ignored

    def write16(self, addr: int, value: int, state: int) -> None:
        self.write8(addr, value & 0xFF, state)
        self.write8(addr + 1, value >> 8, state)

    def peek8(self, addr: int) -> int:
        c = self.chip
        state = c.cpu.states
        if addr == 0x04:
            return c.hsi.peek_time() & 0xFF
        if addr == 0x05:
            return c.hsi.peek_time() >> 8
        if addr == 0x11:
            return c.serial.sp_stat
        if addr == 0x16:
            return c.ios1
        return self.read8(addr, state)

    def is_stable(self, addr: int) -> bool:
        return addr not in _UNSTABLE
