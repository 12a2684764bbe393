"""Devices on a joint board's external bus: the quadrature counter, the host mailbox and the
DIP switches.

All are :class:`~firmware_emu.mcs96.Device` callbacks.  A device access happens at the start
state of the accessing instruction, which is what ``chip.cpu.states`` holds while an instruction
runs, so a device converts that to global time to ask the plant where the shaft is.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..mcs96 import Device

if TYPE_CHECKING:  # pragma: no cover
    from ..chip import N8097BH


class QuadratureCounter:
    """A 16-bit up/down quadrature counter with 4x decoding, modelled on the HP HCTL-2016, plus
    a 16-bit capture register loaded by the board's SYNC strobe.

    The HCTL-2016 is read a byte at a time: selecting the high byte latches the count (its
    *inhibit* logic) and reading the low byte afterwards releases the latch, so a count that
    changes between the two reads is never torn.  The capture register (two 74HC574s clocked
    by the SYNC strobe, see :meth:`capture`) holds the count at the instant of the last SYNC,
    so every board samples its position at the same instant whatever its firmware is doing.
    Register map (offsets from ``base``):

    ====== ===================================================================================
    +0     count low byte (the latched one if +1 was read first, which releases the latch);
           a word read of +0 returns the whole count at once
    +1     count high byte; reading it latches the count
    +2     write: reset the count to 0 (the chip's RST input)
    +4     captured count (word read; or low byte, then +5 high byte)
    +6     read: capture status, bit 0 = a capture happened since the last read of +6 (the
           read clears it), bit 1 = more than one capture since then (one was overwritten)
    ====== ===================================================================================

    Like the HCTL-2016 it has no index input; the encoder's index pulse, where used, goes to a
    chip pin (an HSI input, say).  ``counts_at(time_ps)`` gives the encoder's total quadrature
    count (any integer); the counter keeps its low 16 bits relative to the last reset.
    """

    SIZE = 8

    def __init__(self, chip: N8097BH, base: int, counts_at: Callable[[int], int],
                 name: str = "encoder"):
        self.chip = chip
        self.base = base
        self.counts_at = counts_at
        self.offset = 0
        self._latched: int | None = None
        self.captured = 0
        self.capture_flags = 0
        #: ``(time_ps, count)`` of the last capture, for tests and traces.
        self.last_capture: tuple[int, int] | None = None
        self.device = Device(name, base, base + self.SIZE - 1, self.read8, self.write8,
                             read16=self.read16, peek8=self.peek8)

    def _now_ps(self) -> int:
        return self.chip.now_ps()

    def count(self, time_ps: int | None = None) -> int:
        t = self.chip.now_ps() if time_ps is None else time_ps
        return (self.counts_at(t) - self.offset) & 0xFFFF

    def capture(self, time_ps: int) -> None:
        """The SYNC strobe: load the capture register with the count at ``time_ps``."""
        self.captured = self.count(time_ps)
        self.capture_flags = 3 if self.capture_flags & 1 else 1
        self.last_capture = (time_ps, self.captured)

    def read8(self, addr: int) -> int:
        off = addr - self.base
        if off == 0:
            if self._latched is not None:
                value, self._latched = self._latched, None
                return value & 0xFF
            return self.count() & 0xFF
        if off == 1:
            self._latched = self.count()
            return self._latched >> 8
        if off == 4:
            return self.captured & 0xFF
        if off == 5:
            return self.captured >> 8
        if off == 6:
            value, self.capture_flags = self.capture_flags, 0
            return value
        return 0xFF

    def read16(self, addr: int) -> int:
        if addr == self.base:
            self._latched = None
            return self.count()
        if addr == self.base + 4:
            return self.captured
        return self.read8(addr) | self.read8(addr + 1) << 8

    def write8(self, addr: int, value: int) -> None:
        if addr - self.base == 2:
            self.offset = self.counts_at(self._now_ps())
            self._latched = None

    def peek8(self, addr: int) -> int:
        off = addr - self.base
        if off in (0, 1):
            c = self._latched if (off == 0 and self._latched is not None) else self.count()
            return c & 0xFF if off == 0 else c >> 8
        if off in (4, 5):
            return self.captured >> (8 * (off - 4)) & 0xFF
        if off == 6:
            return self.capture_flags
        return 0xFF


class Mailbox:
    """The board's side of the host link: a byte FIFO each way plus status flags.

    Two FIFOs of ``depth`` bytes (default 64; a depth of 1 is a plain latch pair), as a board
    of the period built its host port from FIFO chips.  Register map (offsets from ``base``), as
    the firmware sees it:

    ====== ===================================================================================
    +0     read: DATA_IN, the oldest byte the host wrote (removes it; FFH if there is none)
    +1     write: DATA_OUT, a byte for the host (dropped, and TX_OVERRUN set, if that FIFO is
           full)
    +2     read: STATUS — bit 0 RX_AVAIL (a host byte is waiting), bit 1 TX_FULL (no room for
           the host), bit 2 RX_OVERRUN (the host wrote into a full FIFO; the byte was lost),
           bit 3 TX_EMPTY (the host has taken every byte), bit 4 TX_OVERRUN (the firmware wrote
           into a full FIFO).  Reading STATUS clears both overrun bits.
    ====== ===================================================================================

    A host write of the SYNC token (7CH) also strobes the board's SYNC line (``on_sync``), which
    loads the encoder's capture register at that instant.  Every host write pulses the chip's
    EXTINT pin (a rising edge requests interrupt 7), whether
    or not the byte fitted, so the firmware must drain the FIFO while RX_AVAIL is set.  The far
    side (:meth:`host_write`, :meth:`host_read`, :meth:`host_status`, ``on_board_write``) is
    where the bus layer plugs in: the ISA interface card, a CAN node or a serial line.  Its
    status (:meth:`host_status`) has its own bits: ``HOST_RX_AVAIL`` (a board byte is waiting),
    ``HOST_TX_FULL``, ``HOST_TX_HALF`` (the host-to-board FIFO holds at least half its depth:
    the half-full flag of FIFO chips) and ``HOST_TX_EMPTY`` (the board has taken every byte).

    DATA_IN and STATUS are separate :class:`Device` objects: a STATUS read is stable between
    scheduler events (a busy-wait on it may be skipped), a DATA_IN read is not.
    """

    SIZE = 4
    #: The byte that is a whole SYNC frame on the mailbox link (bus/PROTOCOL.md): a comparator
    #: on the mailbox's input bus strobes SYNC when the host writes it.
    SYNC_TOKEN = 0x7C
    RX_AVAIL, TX_FULL, RX_OVERRUN, TX_EMPTY, TX_OVERRUN = 0x01, 0x02, 0x04, 0x08, 0x10
    RX_FULL = RX_AVAIL  # the name of bit 0 when the FIFO depth is 1
    HOST_RX_AVAIL, HOST_TX_FULL, HOST_TX_HALF, HOST_TX_EMPTY = 0x01, 0x02, 0x04, 0x08

    def __init__(self, chip: N8097BH, base: int, name: str = "mailbox", depth: int = 64):
        if type(depth) is not int or not 1 <= depth <= 4096:
            raise ValueError(f"{name}: FIFO depth must be an integer 1..4096, got {depth!r}")
        self.chip = chip
        self.base = base
        self.depth = depth
        self.to_board: deque[int] = deque()
        self.to_host: deque[int] = deque()
        self._sticky = 0  # RX_OVERRUN / TX_OVERRUN
        #: Counters: bytes lost because a FIFO was full, per direction.
        self.host_overruns = 0
        self.board_overruns = 0
        #: ``on_board_write(byte, time_ps)``: the firmware wrote a byte for the host.
        self.on_board_write: Callable[[int, int], None] | None = None
        #: ``on_board_read(time_ps)``: the firmware took a host byte (room for the host again).
        self.on_board_read: Callable[[int], None] | None = None
        #: ``on_sync(time_ps)``: the host wrote the SYNC token (the board's SYNC strobe).
        self.on_sync: Callable[[int], None] | None = None
        self.data_device = Device(f"{name} data", base, base + 1, self._read_data,
                                  self._write_data, peek8=self._peek_data)
        self.status_device = Device(f"{name} status", base + 2, base + self.SIZE - 1,
                                    self._read_status, self._write_status,
                                    peek8=self._peek_status, stable=True)
        self.devices = (self.data_device, self.status_device)

    def _now_ps(self) -> int:
        return self.chip.now_ps()

    # --- the firmware's side --------------------------------------------------------------
    @property
    def status(self) -> int:
        """STATUS as the firmware would read it (without clearing anything)."""
        value = self._sticky
        if self.to_board:
            value |= self.RX_AVAIL
        if len(self.to_host) >= self.depth:
            value |= self.TX_FULL
        if not self.to_host:
            value |= self.TX_EMPTY
        return value

    def _read_data(self, addr: int) -> int:
        if addr != self.base or not self.to_board:
            return 0xFF
        value = self.to_board.popleft()
        if self.on_board_read is not None:
            self.on_board_read(self._now_ps())
        return value

    def _write_data(self, addr: int, value: int) -> None:
        if addr != self.base + 1:
            return
        if len(self.to_host) >= self.depth:
            self._sticky |= self.TX_OVERRUN
            self.board_overruns += 1
            return
        self.to_host.append(value & 0xFF)
        if self.on_board_write is not None:
            self.on_board_write(value & 0xFF, self._now_ps())

    def _peek_data(self, addr: int) -> int:
        if addr == self.base and self.to_board:
            return self.to_board[0]
        return 0xFF

    def _read_status(self, addr: int) -> int:
        if addr != self.base + 2:
            return 0xFF
        value = self.status
        self._sticky = 0
        return value

    def _write_status(self, addr: int, value: int) -> None:
        pass  # read-only

    def _peek_status(self, addr: int) -> int:
        return self.status if addr == self.base + 2 else 0xFF

    # --- the host's side ------------------------------------------------------------------
    def host_write(self, value: int, time_ps: int | None = None) -> bool:
        """The host writes a byte (at the scheduler's current time unless given).  Returns
        False if the FIFO was full and the byte was lost (the firmware sees RX_OVERRUN)."""
        self.chip.settle()  # the board is where the host is before it sees the byte
        t = self.chip.scheduler.now if time_ps is None else time_ps
        if value == self.SYNC_TOKEN and self.on_sync is not None:
            self.on_sync(t)
        stored = len(self.to_board) < self.depth
        if stored:
            self.to_board.append(value & 0xFF)
        else:
            self._sticky |= self.RX_OVERRUN
            self.host_overruns += 1
        pin = self.chip.pin("EXTINT")
        pin.set(1, t)
        pin.set(0, t)
        return stored

    def host_read(self) -> int:
        """The host takes the oldest board byte (FFH if there is none)."""
        self.chip.settle()
        return self.to_host.popleft() if self.to_host else 0xFF

    def host_status(self) -> int:
        # no settle: only the firmware changes what this reads, and a board whose advance is
        # deferred (parked in its idle loop) runs no firmware until it is settled
        value = 0
        if self.to_host:
            value |= self.HOST_RX_AVAIL
        n = len(self.to_board)
        if n >= self.depth:
            value |= self.HOST_TX_FULL
        if 2 * n >= self.depth:
            value |= self.HOST_TX_HALF
        if not n:
            value |= self.HOST_TX_EMPTY
        return value


class DipSwitches:
    """Two banks of DIP switches read through a buffer on the external bus: the node ID and
    the CAN bit rate a board reads at reset, like the real part.

    ====== ===================================================================================
    +0     read: node ID (bits 6-0, 1..127; bit 7 reads 0)
    +1     read: bit-rate index (bits 3-0) in the CiA 305 table: 0 = 1000, 1 = 800, 2 = 500,
           3 = 250, 4 = 125, 6 = 50, 7 = 20, 8 = 10 kbit/s; bits 6-4: the links the firmware
           serves (bit 4 the ISA mailbox, bit 5 CAN, bit 6 the serial port)
    ====== ===================================================================================
    """

    SIZE = 2
    BITRATES_KBIT = {1000: 0, 800: 1, 500: 2, 250: 3, 125: 4, 50: 6, 20: 7, 10: 8}
    LINK_BITS = {"isa": 0x10, "can": 0x20, "serial": 0x40}

    def __init__(self, base: int, node_id: int, bitrate_kbit: int, name: str = "dip",
                 links: tuple[str, ...] = ("isa",)):
        self.base = base
        self.node_id = node_id
        self.bitrate_kbit = bitrate_kbit
        self.links = tuple(links)
        self.device = Device(name, base, base + self.SIZE - 1, self.read8, self.write8,
                             peek8=self.read8, stable=True)

    def read8(self, addr: int) -> int:
        off = addr - self.base
        if off == 0:
            return self.node_id & 0x7F
        value = self.BITRATES_KBIT[self.bitrate_kbit]
        for link in self.links:
            value |= self.LINK_BITS[link]
        return value

    def write8(self, addr: int, value: int) -> None:
        pass  # a buffer: writes go nowhere
