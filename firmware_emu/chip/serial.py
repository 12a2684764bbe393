"""The serial port of the 8X9XBH: modes 0-3, SBUF, SP_CON/SP_STAT, BAUD_RATE, TI/RI timing.

Timing is kept in XTAL periods, where every bit boundary is an integer (a state is 3 XTAL
periods, and an asynchronous bit 64·(B+1) of them, which is not a whole number of states), and
converted to the first state at or after it.

* BAUD_RATE takes two byte writes, low then high.  Bit 15 = 1: the XTAL clocks the port;
  asynchronous bit = 64·(B+1) XTAL periods, mode-0 bit = 4·(B+1) (B = bits 14-0).  Bit 15 = 0
  selects T2CLK, which this model does not clock: using the port then is an error that names
  the PC (no formula for the 8X9XBH was found; ``facts.DECISIONS['serial-t2clk-baud']``).
* Mode 1: start, 8 data bits (with PEN, 7 data bits + even parity), stop.  Modes 2 and 3: start,
  8 data, a 9th bit (TB8; in mode 3 with PEN the even parity of the data), stop.  Mode 0: 8 bits
  shifted out on RXD with the clock on TXD.
* Transmission starts at the SBUF write.  TI is set when the last data bit (the 9th in modes
  2/3) is out, at the start of the stop bit, and the hardware clears TB8 then.  A write after
  TI is accepted: the frame starts when the stop bit is out (the documented way to send back
  to back).  Only a write while data bits are still shifting out is lost, and counted in
  ``tx_overruns`` (the 8X9XBH has no transmit buffer).
* Reception (``receive``) needs REN; SBUF and RB8 are loaded and RI set in the middle of the stop
  bit.  In mode 2, RI is set only if the 9th bit is 1.  SP_STAT bit 7 is the parity error (RPE)
  with PEN in modes 1 and 3, the 9th bit (RB8) in modes 2 and 3 without PEN, else 0.  A frame
  arriving while RI is still set overwrites SBUF (no overrun flag on the BH).
* Mode-0 reception starts whenever REN = 1 and RI = 0 and none is running: on an SP_CON write,
  and when a read of SP_STAT clears RI.  The byte shifted in comes from ``mode0_input`` (FFH if
  it is empty).
* Reading SP_STAT clears TI and RI.  Each setting of TI or RI requests the serial interrupt.

The decisions behind these rules, with their sources, are in ``facts.DECISIONS`` (keys
``serial-*``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..errors import EmulationError
from . import regs

if TYPE_CHECKING:  # pragma: no cover
    from .n8097bh import N8097BH

XTAL_PER_STATE = 3


def _parity(byte: int) -> int:
    return bin(byte).count("1") & 1


class SerialPort:
    def __init__(self, chip: N8097BH):
        self.chip = chip
        self.sp_con = 0
        self.sp_stat = 0
        self.baud = 0
        self._baud_low: int | None = None
        self.rx_byte = 0
        self.tx_busy_until = 0  # state at which the line is idle again (end of the stop bit)
        self.tx_overruns = 0
        self._tx_free_xtal = 0  # XTAL time at which the last accepted frame's stop bit ends
        self._tx_data_until = 0  # state at which its data bits are out (its TI state)
        self._rx_free_xtal = 0  # XTAL time at which the receiver can start a new frame
        self._rx0_busy = False  # a mode-0 reception is shifting in
        self.mode0_input: deque[int] = deque()
        self._tx_listeners: list[Callable[[int, int, int, int], None]] = []
        self.sent: list[tuple[int, int]] = []  # (state TI was set, byte), for tests/traces
        self._events: list = []  # pending RI events (and any fired ones), cancelled by a reset
        self._ti_event = None  # the TI event, made once and re-armed for every frame
        self._prune_at = 8

    def reset(self, state: int) -> None:
        self.sp_con = 0
        self.sp_stat = 0
        self._baud_low = None
        self.tx_busy_until = state
        self._tx_free_xtal = state * XTAL_PER_STATE
        self._tx_data_until = state
        self._rx0_busy = False
        for event in self._events:
            event.cancel()
        self._events = []
        if self._ti_event is not None:
            self._ti_event.cancel()

    def _at(self, state: int, callback, *args, name: str) -> None:
        events = self._events
        if len(events) > self._prune_at:  # drop those that ran (a reset cancels the rest)
            events[:] = [e for e in events if e.pending]
            self._prune_at = max(8, 2 * len(events))  # (a frame's bytes may all be pending)
        events.append(self.chip.at_state(state, callback, *args, name=name))

    def connect_tx(self, listener: Callable[[int, int, int, int], None]) -> None:
        """``listener(byte, ninth_bit, start_ps, end_ps)`` for every transmitted frame, called
        when SBUF is written (``start_ps`` is later if the frame waits for a stop bit)."""
        self._tx_listeners.append(listener)

    # --- configuration --------------------------------------------------------------------
    @property
    def mode(self) -> int:
        return self.sp_con & 3

    def write_baud(self, value: int, state: int) -> None:
        if self._baud_low is None:
            self._baud_low = value
        else:
            self.baud = self._baud_low | (value << 8)
            self._baud_low = None

    def bit_xtal(self, mode: int | None = None, use: str = "used by the instruction") -> int:
        """Length of one bit in XTAL periods."""
        if not self.baud & 0x8000:
            raise EmulationError(
                f"{self.chip.name}: serial port {use} at PC={self.chip.cpu.pc:04X}H with "
                f"BAUD_RATE = {self.baud:04X}H: bit 15 = 0 selects T2CLK as the baud clock, "
                "which this model does not clock (no formula for the 8X9XBH was found, see "
                "facts.DECISIONS['serial-t2clk-baud']); set bit 15 to clock it from XTAL1")
        b = (self.baud & 0x7FFF) + 1
        mode = self.mode if mode is None else mode
        return 4 * b if mode == 0 else 64 * b

    def frame_bits(self, mode: int) -> int:
        return 8 if mode == 0 else 10 if mode == 1 else 11

    def write_con(self, value: int, state: int) -> None:
        self.sp_con = value & 0x1F
        self._mode0_check(state)

    def read_stat(self, state: int) -> int:
        value = self.sp_stat
        self.sp_stat &= ~(regs.MASK.SP_STAT_TI | regs.MASK.SP_STAT_RI)
        if value & regs.MASK.SP_STAT_RI:
            self._mode0_check(state)  # clearing RI with REN = 1 starts a mode-0 reception
        return value

    # --- transmit -------------------------------------------------------------------------
    def write_sbuf(self, value: int, state: int) -> None:
        # facts: serial-tx-after-ti -- only a write while data bits are shifting is lost
        if state < self._tx_data_until:
            self.tx_overruns += 1
            return
        mode = self.mode
        bit = self.bit_xtal(mode)
        data, ninth = value & 0xFF, 0
        if mode == 1 and self.sp_con & 0x04:
            data = (value & 0x7F) | (_parity(value & 0x7F) << 7)
        elif mode in (2, 3):
            ninth = _parity(data) if (mode == 3 and self.sp_con & 0x04) else self.sp_con >> 4 & 1
        # A write during the previous frame's stop bit is held until the stop bit is out.
        start_x = max(state * XTAL_PER_STATE, self._tx_free_xtal)
        data_bits = 8 if mode == 0 else 9 if mode == 1 else 10  # incl. the start bit
        ti_state = -(-(start_x + data_bits * bit) // XTAL_PER_STATE)
        self._tx_free_xtal = end_x = start_x + self.frame_bits(mode) * bit
        end_state = -(-end_x // XTAL_PER_STATE)
        self.tx_busy_until = end_state
        self._tx_data_until = ti_state
        # One TI is pending at most: a write is accepted only once the last one's data bits
        # are out, and TI comes then, before any instruction that starts there.
        ti = self._ti_event
        if ti is not None and not ti.pending:
            self.chip.rearm_at_state(ti, ti_state, data)
        else:
            if ti is not None:
                self._events.append(ti)  # (never so: kept for a reset to cancel all the same)
            self._ti_event = self.chip.at_state(ti_state, self._tx_done, data, name="serial TI")
        clock = self.chip.clock
        start_ps = clock.states_to_ps(-(-start_x // XTAL_PER_STATE))
        for listener in self._tx_listeners:
            listener(data, ninth, start_ps, clock.states_to_ps(end_state))

    def _tx_done(self, state: int, byte: int) -> None:
        self.sp_stat |= regs.MASK.SP_STAT_TI
        self.sp_con &= ~regs.MASK.SP_CON_TB8  # facts: serial-tb8 -- cleared after each frame
        self.sent.append((state, byte))
        del self.sent[:-1024]
        self.chip.interrupt(regs.INT_SERIAL)

    # --- receive --------------------------------------------------------------------------
    def receive(self, byte: int, start_ps: int | None = None, ninth: int | None = None) -> int:
        """A frame arrives on RXD starting at ``start_ps`` (default: now, or when the previous
        frame has ended).  ``byte`` is the 8 bits after the start bit (in mode 1 with PEN, 7
        data bits and the parity bit); ``ninth`` the 9th bit in modes 2 and 3 (default: 1 in
        mode 2, the even parity of ``byte`` in mode 3 with PEN, else 1).  Returns the time
        (ps) at which the line is free again."""
        chip = self.chip
        clock = chip.clock
        mode = self.mode
        if mode == 0:
            raise EmulationError("serial port: receive() feeds asynchronous frames; in mode 0 "
                                 "append to mode0_input instead")
        if start_ps is None:
            start_ps = chip.scheduler.now
        bit = self.bit_xtal(mode, use="receiving a frame with the CPU")
        start_x = max(clock.ps_to_states_ceil(start_ps) * XTAL_PER_STATE, self._rx_free_xtal)
        nbits = self.frame_bits(mode)
        self._rx_free_xtal = start_x + nbits * bit
        if not self.sp_con & 0x08:  # REN clear: the frame goes by unseen
            return clock.states_to_ps(-(-self._rx_free_xtal // XTAL_PER_STATE))
        if ninth is None:
            ninth = _parity(byte & 0xFF) if (mode == 3 and self.sp_con & 0x04) else 1
        mid_stop = start_x + (2 * nbits - 1) * bit // 2
        self._at(-(-mid_stop // XTAL_PER_STATE), self._rx_done, byte & 0xFF, ninth & 1,
                 name="serial RI")
        return clock.states_to_ps(-(-self._rx_free_xtal // XTAL_PER_STATE))

    def _rx_done(self, state: int, byte: int, ninth: int) -> None:
        mode = self.mode
        self.rx_byte = byte
        pen = self.sp_con & 0x04
        # facts: serial-rb8 -- SP_STAT.7 is RPE with parity (modes 1 and 3), RB8 = the 9th
        # bit without it (modes 2 and 3; mode 2 has no parity), and 0 in modes 0 and 1.
        if mode == 1:
            bit7 = _parity(byte) if pen else 0  # 7 data bits + even parity: odd = error
        elif mode == 3 and pen:
            bit7 = 1 if _parity(byte) != ninth else 0
        elif mode in (2, 3):
            bit7 = ninth
        else:
            bit7 = 0
        rb8_mask = regs.MASK.SP_STAT_RB8
        self.sp_stat = (self.sp_stat & ~rb8_mask) | (rb8_mask if bit7 else 0)
        if mode == 0:
            self._rx0_busy = False
        if mode == 2 and not ninth:
            return
        self.sp_stat |= regs.MASK.SP_STAT_RI
        self.chip.interrupt(regs.INT_SERIAL)

    def _mode0_check(self, state: int) -> None:
        """facts: serial-mode0-rx -- in mode 0 a reception starts whenever REN = 1 and RI = 0
        (after an SP_CON write, or a read of SP_STAT that cleared RI) and none is running."""
        if (self.mode == 0 and self.sp_con & 0x08 and not self._rx0_busy
                and not self.sp_stat & regs.MASK.SP_STAT_RI):
            self._rx0_busy = True
            byte = self.mode0_input.popleft() if self.mode0_input else 0xFF
            done_x = state * XTAL_PER_STATE + 8 * self.bit_xtal(0)
            self._at(-(-done_x // XTAL_PER_STATE), self._rx_done, byte, 1,
                     name="serial mode 0 RI")
