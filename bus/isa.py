"""The IBM-PC ISA bus of the paper's link, emulated: an 8-bit I/O port space whose every access
costs an ISA I/O cycle of emulated time, the shared interface card and the mother board whose
four slots hold the joint boards' mailboxes.

What it is for: carrying the host driver's ``IN``/``OUT`` (:mod:`bus.isa_driver`, through
:class:`EmulatedPortIO`) to the boards' mailboxes at exact emulated instants.  What it must
not know: the emulator.  It receives a clock (duck-typed: ``now`` in ps and
``run_until(time_ps)`` are all it uses) and mailboxes (duck-typed: ``host_write(byte,
time_ps) -> bool``, ``host_read() -> int``, ``host_status() -> bits``, an ``on_board_write``
hook attribute and optionally ``depth``), and never imports ``firmware_emu`` or ``hostpc``.

Timing (decisions; facts from the reference sheet §7):

* one 8-bit I/O cycle is ``io_cycle_bclk`` BCLK (default 6: 2 base + 4 wait states, the AT's
  standard for an 8-bit card) of an ``bclk_hz`` bus clock (default 8.33 MHz = 33.3 MHz / 4,
  which makes BCLK 120 ns and the cycle 720 ns), rounded once to whole picoseconds;
* an access takes effect at the **end** of its cycle (a write is latched on the trailing edge
  of IOW#, a read's data is taken at the end of IOR#); the host's time then is that instant;
* the string forms cost one cycle per byte and nothing else (a decision: the CPU's REP loop
  overhead, a few hundred ns on a 386, is taken as hidden behind the 720 ns bus cycle); the
  host CPU's own computing between accesses costs no emulated time;
* before an access the clock is run up to its instant (``run_until``), so every board has
  been advanced to that instant and every event due at or before it has run; then the device
  sees the access, with that instant as its time.  A string access does the same per byte.

The host's time (:meth:`IsaPortSpace.now_ps`) may run ahead of the clock between accesses: a
:meth:`~IsaPortSpace.delay` only moves the host's time, the next access (or
:meth:`~IsaPortSpace.sync`) brings the clock there.  If something else advanced the clock, the
host's time follows it.

The port layout of the card is in ``bus/PROTOCOL.md`` ("ISA interface card") and
:class:`InterfaceCard`.  :class:`IsaLink` builds the whole thing around a list of mailboxes
and a clock and opens the host driver on it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from .isa_config import (
    BROADCAST,
    CARD_PORTS,
    IRQ_ENABLE,
    SLOT_STRIDE,
    ST_RX_AVAIL,
    ST_TX_HALF,
    SUMMARY,
    IsaConfig,
    IsaConfigError,
    io_cycle_ps,
    load_isa_config,
)
from .portio import PortIO

__all__ = [
    "IsaError", "PortError", "Line", "IsaPortSpace", "MotherBoard", "InterfaceCard",
    "EmulatedPortIO", "IsaLink",
]


class IsaError(Exception):
    """Misuse of the emulated ISA bus (never raised for anything a board may legally do)."""


class PortError(IsaError):
    """An access to a port no device decodes, or a bad value or port number."""


class Line:
    """A wire with a level and listeners ``listener(level, time_ps)`` (the card's IRQ)."""

    __slots__ = ("name", "level", "changed_ps", "_listeners")

    def __init__(self, name: str, level: int = 0):
        self.name = name
        self.level = level
        self.changed_ps = 0
        self._listeners: list[Callable[[int, int], None]] = []

    def connect(self, listener: Callable[[int, int], None]) -> None:
        self._listeners.append(listener)

    def set(self, level: int, time_ps: int) -> None:
        if level == self.level:
            return
        self.level = level
        self.changed_ps = time_ps
        for listener in self._listeners:
            listener(level, time_ps)

    def __repr__(self) -> str:
        return f"Line({self.name}={self.level})"


def _port_name(port: int) -> str:
    return f"{port:03X}H" if isinstance(port, int) else repr(port)


class IsaPortSpace:
    """The PC's I/O port space (0000H-FFFFH, full 16-bit decode: no aliases) on the ISA bus.

    Devices are registered by port range with ``read(port, time_ps) -> int`` and
    ``write(port, value, time_ps)`` callbacks; an access to a port no device decodes raises
    :class:`PortError` naming the port (a real PC would read FFH; here it is a driver bug).
    """

    def __init__(self, clock, bclk_hz: int = 8_333_333, io_cycle_bclk: int = 6):
        for key, value, lo, hi in (("bclk_hz", bclk_hz, 1_000_000, 20_000_000),
                                   ("io_cycle_bclk", io_cycle_bclk, 2, 1000)):
            if type(value) is not int or not lo <= value <= hi:
                raise IsaError(f"ISA port space: {key} = {value!r} must be an integer "
                               f"from {lo} to {hi}")
        self.clock = clock
        # A port access brings the world up to its instant; boards it does not touch may stay
        # deferred (a scheduler that can defer says so with run_until_unsettled; the devices
        # an access touches settle what they touch).
        self._run_until = getattr(clock, "run_until_unsettled", clock.run_until)
        self.bclk_hz = bclk_hz
        self.io_cycle_bclk = io_cycle_bclk
        #: One 8-bit I/O cycle (ps) for a device registered without its own cycle length.
        self.cycle_ps = io_cycle_ps(bclk_hz, io_cycle_bclk)
        self._readers: list = [None] * 0x10000
        self._writers: list = [None] * 0x10000
        self._cycles = [self.cycle_ps] * 0x10000
        self._names: list = [None] * 0x10000
        self._ranges: list[tuple[int, int, str]] = []
        self._t = clock.now
        #: Statistics: I/O cycles run, by direction, and the host's time spent in delays.
        self.reads = 0
        self.writes = 0
        self.delayed_ps = 0

    # --- devices --------------------------------------------------------------------------
    def register(self, name: str, first: int, last: int, read: Callable[[int, int], int],
                 write: Callable[[int, int, int], None], cycle_bclk: int | None = None) -> None:
        """Map ``first..last`` to a device.  ``cycle_bclk`` overrides the cycle length for
        it (a card holding IOCHRDY low for longer, say)."""
        if not (type(first) is int and type(last) is int and 0 <= first <= last <= 0xFFFF):
            raise PortError(f"device {name!r}: bad port range {first!r}..{last!r}")
        for lo, hi, other in self._ranges:
            if first <= hi and lo <= last:
                raise PortError(f"device {name!r} at {_port_name(first)}-{_port_name(last)} "
                                f"overlaps {other!r} at {_port_name(lo)}-{_port_name(hi)}")
        cycle = self.cycle_ps
        if cycle_bclk is not None:
            if type(cycle_bclk) is not int or not 2 <= cycle_bclk <= 1000:
                raise PortError(f"device {name!r}: cycle_bclk = {cycle_bclk!r} must be an "
                                "integer from 2 to 1000")
            cycle = io_cycle_ps(self.bclk_hz, cycle_bclk)
        self._ranges.append((first, last, name))
        for p in range(first, last + 1):
            self._readers[p] = read
            self._writers[p] = write
            self._cycles[p] = cycle
            self._names[p] = name

    def device_name(self, port: int) -> str | None:
        return self._names[port] if type(port) is int and 0 <= port <= 0xFFFF else None

    def cycle_of(self, port: int) -> int:
        """The I/O cycle length (ps) of an access to ``port``."""
        return self._cycles[port]

    def _no_device(self, what: str, port) -> PortError:
        if type(port) is not int or not 0 <= port <= 0xFFFF:
            return PortError(f"{what} port {port!r}: not a port number (0000H-FFFFH)")
        known = ", ".join(f"{n} {_port_name(a)}-{_port_name(b)}" for a, b, n in self._ranges)
        return PortError(f"{what} port {_port_name(port)}: no device decodes it "
                         f"(devices: {known or 'none'})")

    def _lookup(self, table, what, port):
        try:
            fn = table[port] if port >= 0 else None
        except (TypeError, IndexError):
            fn = None
        if fn is None:
            raise self._no_device(what, port)
        return fn

    # --- host time ------------------------------------------------------------------------
    def now_ps(self) -> int:
        t = self._t
        now = self.clock.now
        return now if now > t else t

    def delay(self, duration_ps: int) -> None:
        """The host waits ``duration_ps`` off the bus (only the host's time moves)."""
        if type(duration_ps) is not int or duration_ps < 0:
            raise IsaError(f"delay of {duration_ps!r} ps: must be an int >= 0")
        self._t = self.now_ps() + duration_ps
        self.delayed_ps += duration_ps

    def sync(self) -> None:
        """Run the clock up to the host's time."""
        t = self._t
        if t > self.clock.now:
            self.clock.run_until(t)

    # --- single accesses ------------------------------------------------------------------
    def inb(self, port: int) -> int:
        try:
            read = self._readers[port] if port >= 0 else None
        except (TypeError, IndexError):
            read = None
        if read is None:
            raise self._no_device("IN from", port)
        t = self._t
        clock = self.clock
        now = clock.now
        if now > t:
            t = now
        t += self._cycles[port]
        self._run_until(t)
        self._t = t
        self.reads += 1
        return read(port, t)

    def outb(self, port: int, value: int) -> None:
        try:
            write = self._writers[port] if port >= 0 else None
        except (TypeError, IndexError):
            write = None
        if write is None:
            raise self._no_device("OUT to", port)
        if type(value) is not int or not 0 <= value <= 0xFF:
            raise PortError(f"OUT to port {_port_name(port)}: value {value!r} is not a byte")
        t = self._t
        clock = self.clock
        now = clock.now
        if now > t:
            t = now
        t += self._cycles[port]
        self._run_until(t)
        self._t = t
        self.writes += 1
        write(port, value, t)

    # --- string accesses ------------------------------------------------------------------
    # Measured (bench/bench_isa.py): a chain of scheduler events, one per byte, costs more
    # wall time than one run_until per byte (each byte needs every board advanced to its
    # instant either way, and an event adds its own bookkeeping), so a string access is the
    # single access in a tight loop.
    def outsb(self, port: int, data: bytes) -> None:
        write = self._lookup(self._writers, "OUTSB to", port)
        try:
            data = bytes(data)
        except (TypeError, ValueError) as exc:
            raise PortError(f"OUTSB to port {_port_name(port)}: data {data!r} is not bytes "
                            f"({exc})") from None
        cycle = self._cycles[port]
        run_until = self._run_until
        t = self.now_ps()
        for value in data:
            t += cycle
            run_until(t)
            self._t = t
            write(port, value, t)
        self.writes += len(data)

    def insb(self, port: int, count: int) -> bytes:
        read = self._lookup(self._readers, "INSB from", port)
        if type(count) is not int or count < 0:
            raise PortError(f"INSB from port {_port_name(port)}: count {count!r} must be an "
                            "int >= 0")
        out = bytearray(count)
        cycle = self._cycles[port]
        run_until = self._run_until
        t = self.now_ps()
        for i in range(count):
            t += cycle
            run_until(t)
            self._t = t
            out[i] = read(port, t)
        self.reads += count
        return bytes(out)


class MotherBoard:
    """The mother board: ``slots`` slots (numbered from 1), each empty or holding a board's
    mailbox, wired to the interface card by a cable."""

    def __init__(self, slots: int = 4):
        if type(slots) is not int or not 1 <= slots <= 4:
            raise IsaError(f"mother board: slots = {slots!r} must be an integer from 1 to 4")
        self.slots: list = [None] * slots

    def insert(self, slot: int, mailbox) -> None:
        self._check(slot)
        for attr in ("host_write", "host_read", "host_status"):
            if not callable(getattr(mailbox, attr, None)):
                raise IsaError(f"slot {slot}: {mailbox!r} is not a board mailbox (no {attr})")
        if self.slots[slot - 1] is not None:
            raise IsaError(f"slot {slot} is already occupied")
        self.slots[slot - 1] = mailbox

    def remove(self, slot: int):
        self._check(slot)
        mailbox, self.slots[slot - 1] = self.slots[slot - 1], None
        return mailbox

    def _check(self, slot) -> None:
        if type(slot) is not int or not 1 <= slot <= len(self.slots):
            raise IsaError(f"slot {slot!r}: the mother board has slots 1 to {len(self.slots)}")

    @property
    def occupied(self) -> tuple[int, ...]:
        return tuple(n + 1 for n, mb in enumerate(self.slots) if mb is not None)


class InterfaceCard:
    """The PC's interface card to the mother board: a 16-port block at ``base``.

    ====== =====================================================================================
    +2n-2  slot n DATA (n = 1-4).  R: the oldest byte from the board (FFH if none; an empty
           slot reads FFH).  W: a byte to the board (an empty slot ignores it).
    +2n-1  slot n STATUS.  R: bit 0 RX_AVAIL (a board byte is waiting), bit 1 TX_FULL, bit 2
           TX_HALF (the host-to-board FIFO is at least half full), bit 3 TX_EMPTY, bits 7-4 0.
           An empty slot reads FFH (bits 7-4 set: that is how a driver detects it).  W: ignored.
    +8     BROADCAST.  W: the byte goes to every occupied slot in the same cycle (the SYNC
           token, NMT).  R: FFH.
    +9     SUMMARY.  R: bits 3-0 RX_AVAIL of slots 4-1, bits 7-4 TX_HALF of slots 4-1 (empty
           slots 0).  One read tells a polling driver which boards have something.  W: ignored.
    +0AH   IRQ_ENABLE.  R/W: bit n-1 lets slot n's RX_AVAIL drive the card's IRQ line; bits
           7-4 read 0.  0 after power-on.  The line is the OR of the enabled RX_AVAIL flags.
    +0BH.. unused: read FFH, writes ignored.
    ====== =====================================================================================

    The card counts the bytes it wrote into a full FIFO (``lost_bytes[slot]``): the board sees
    its RX_OVERRUN; a driver that keeps to the flow control never causes one.
    """

    PORTS = CARD_PORTS

    def __init__(self, mother_board: MotherBoard, base: int = 0x300, irq: int = 5,
                 name: str = "ISA interface card"):
        if type(base) is not int or base % self.PORTS or not 0x100 <= base <= 0x3F0:
            raise IsaError(f"{name}: base {base!r} must be a multiple of 10H from 100H to 3F0H")
        self.name = name
        self.mother_board = mother_board
        self.slots = mother_board.slots  # the same list: inserting a board shows at once
        self.base = base
        self.irq_number = irq
        #: The card's IRQ output (level; high while an enabled slot has a byte waiting).
        self.irq = Line(f"{name} IRQ{irq}")
        self.irq_enable = 0
        self.lost_bytes = [0] * len(self.slots)
        self._hooked: set[int] = set()
        self.hook_slots()

    def hook_slots(self) -> None:
        """Listen to every occupied slot's board writes (for the IRQ line); call again after
        inserting a board."""
        for n, mb in enumerate(self.slots):
            if mb is not None and id(mb) not in self._hooked:
                self._hooked.add(id(mb))
                mb.on_board_write = self._board_write_hook(n, getattr(mb, "on_board_write",
                                                                      None))

    def _board_write_hook(self, n: int, previous):
        bit = 1 << n

        def hook(byte: int, time_ps: int) -> None:
            if self.irq_enable & bit:
                self.irq.set(1, time_ps)
            if previous is not None:
                previous(byte, time_ps)
        return hook

    def attach(self, ports: IsaPortSpace) -> None:
        ports.register(self.name, self.base, self.base + self.PORTS - 1, self.read, self.write)

    def _update_irq(self, time_ps: int) -> None:
        level = 0
        en = self.irq_enable
        if en:
            for n, mb in enumerate(self.slots):
                if en >> n & 1 and mb is not None and mb.host_status() & ST_RX_AVAIL:
                    level = 1
                    break
        self.irq.set(level, time_ps)

    def read(self, port: int, time_ps: int) -> int:
        off = port - self.base
        slots = self.slots
        if off < SLOT_STRIDE * len(slots):
            mb = slots[off >> 1]
            if mb is None:
                return 0xFF
            if off & 1:
                return mb.host_status() & 0x0F
            value = mb.host_read()
            if self.irq.level:
                self._update_irq(time_ps)
            return value
        if off == SUMMARY:
            value = 0
            for n, mb in enumerate(slots):
                if mb is not None:
                    st = mb.host_status()
                    if st & ST_RX_AVAIL:
                        value |= 1 << n
                    if st & ST_TX_HALF:
                        value |= 0x10 << n
            return value
        if off == IRQ_ENABLE:
            return self.irq_enable
        return 0xFF

    def write(self, port: int, value: int, time_ps: int) -> None:
        off = port - self.base
        slots = self.slots
        if off < SLOT_STRIDE * len(slots):
            if off & 1:
                return
            mb = slots[off >> 1]
            if mb is not None and not mb.host_write(value, time_ps):
                self.lost_bytes[off >> 1] += 1
            return
        if off == BROADCAST:
            for n, mb in enumerate(slots):
                if mb is not None and not mb.host_write(value, time_ps):
                    self.lost_bytes[n] += 1
        elif off == IRQ_ENABLE:
            self.irq_enable = value & ((1 << len(slots)) - 1)
            self._update_irq(time_ps)


class EmulatedPortIO(PortIO):
    """:class:`~bus.portio.PortIO` on the emulated port space: every access costs its I/O
    cycle of emulated time (and runs the boards up to it); the time base is emulated time."""

    def __init__(self, ports: IsaPortSpace, card: InterfaceCard | None = None):
        self.ports = ports
        self.card = card
        # the port space's own bound methods, so that an access costs no extra call
        self.inb = ports.inb
        self.outb = ports.outb
        self.insb = ports.insb
        self.outsb = ports.outsb
        self.now_ps = ports.now_ps
        self.delay = ports.delay
        self.sync = ports.sync

    # The abstract methods, for the interface's sake: the instance attributes above are what
    # is called.
    def inb(self, port: int) -> int:
        return self.ports.inb(port)

    def outb(self, port: int, value: int) -> None:
        self.ports.outb(port, value)

    def now_ps(self) -> int:
        return self.ports.now_ps()

    def delay(self, duration_ps: int) -> None:
        self.ports.delay(duration_ps)

    def irq_pending(self) -> bool:
        if self.card is None:
            return super().irq_pending()
        self.ports.sync()  # the line as it is at the host's time
        return bool(self.card.irq.level)


class IsaLink:
    """The PC side of the paper's link around a clock and the boards' mailboxes: the port
    space, the mother board with ``mailboxes[i]`` in slot ``i + 1`` (``None`` = empty slot),
    the interface card and an :class:`EmulatedPortIO`; :meth:`bus` opens the host driver.

    ``config`` is an :class:`~bus.isa_config.IsaConfig`, a TOML path, or ``None`` for the
    shipped defaults (``bus/isa_card.toml``)::

        link = IsaLink(scheduler, [b.mailbox for b in boards])
        bus = link.bus()                  # an IsaBus (python-can BusABC)
        bus.send(can.Message(arbitration_id=0x201, data=b"...", is_extended_id=False))
        reply = bus.recv(0.005)           # advances emulated time, at most 5 ms

    The card sets each mailbox's ``on_board_write`` hook (for its IRQ line), calling a hook
    that was there before; set your own before building the link.  The link does not own the
    clock: anything else may run it between the driver's calls (the host's time follows).
    Waiting in ``recv`` costs a scheduler run per poll interval; host code that knows nothing
    is due should run the clock instead (see ``bench/bench_isa.py`` for both costs).
    """

    def __init__(self, clock, mailboxes: Sequence, config: IsaConfig | str | None = None):
        cfg = config if isinstance(config, IsaConfig) else load_isa_config(config)
        self.config = cfg
        self.clock = clock
        mailboxes = list(mailboxes)
        if len(mailboxes) > cfg.slots:
            raise IsaConfigError("IsaLink", "card.slots", cfg.slots,
                                 f"{len(mailboxes)} mailboxes given for {cfg.slots} slots")
        self.ports = IsaPortSpace(clock, cfg.bclk_hz, cfg.io_cycle_bclk)
        self.mother_board = MotherBoard(cfg.slots)
        for n, mb in enumerate(mailboxes):
            if mb is None:
                continue
            depth = getattr(mb, "depth", None)
            if depth is not None and depth != cfg.board_fifo_depth:
                raise IsaConfigError("IsaLink", "driver.board_fifo_depth", cfg.board_fifo_depth,
                                     f"the board in slot {n + 1} has a {depth}-byte FIFO")
            self.mother_board.insert(n + 1, mb)
        self.card = InterfaceCard(self.mother_board, cfg.card_base, cfg.irq)
        self.card.attach(self.ports)
        self.io = EmulatedPortIO(self.ports, self.card)

    def bus(self, channel: str = "isa0", **kwargs):
        """Open the host driver (:class:`bus.isa_driver.IsaBus`) on this link."""
        from .isa_driver import IsaBus

        return IsaBus(channel=channel, io=self.io, config=self.config, **kwargs)
