"""The host's end of one board's serial line, as a co-simulated python-can ``Bus``.

The line carries python-can's ``serial`` framing (:mod:`bus.serial_framing`) at ``baudrate``,
8 data bits, no parity, one stop bit: 10 bit times a byte.  The host's UART and the board's run
at the same rate (in emulation both use the rate the board's crystal makes, e.g. 46875 Bd
exactly; a real PC's UART at 38400 Bd against a board making 37500 Bd is 2.3 % off, which a
UART tolerates).

* ``send(msg)`` frames the message (timestamp field: emulated ms, modulo 2**32) and puts its
  bytes on the line back to back at exact bit times, after any frame still going out; the
  board's receiver gets each byte through ``endpoint.receive(byte, start_ps)``.  It returns at
  once, like a write into a serial driver's buffer.
* The board's transmitted bytes come back through ``endpoint.connect_tx(listener)``
  (``listener(byte, ninth, start_ps, end_ps)``); a frame is delivered at the end of the stop
  bit of its end byte 0xBB, stamped with that emulated time in seconds (the board's own
  timestamp field is not used).  Noise, truncated and malformed frames are counted
  (:meth:`counters`) and skipped, never raised.
* ``recv(timeout)`` advances emulated time (``scheduler.run_until``) until a frame that passes
  the filters has arrived or ``timeout`` emulated seconds have passed (python-can's own
  ``BusABC.recv`` counts wall time, so it is overridden).

Duck-typed, so ``bus`` never imports the emulator: ``scheduler`` has ``now`` (ps), ``at``,
``run_until`` and ``stop`` (and optionally ``peek_time``); ``endpoint`` has
``receive(byte, start_ps=...)`` and ``connect_tx(listener)`` -- the chip's serial port
(``firmware_emu.chip.serial.SerialPort``) has both; ``firmware_emu.board.serial_host`` wires a
board.
"""

from __future__ import annotations

import math
from collections import deque
from fractions import Fraction

import can

from .emulated_can import EmulatedCyclicSendTask
from .serial_framing import SerialFrameDecoder, SerialFrameError, encode_message

__all__ = ["EmulatedSerialBus", "BITS_PER_BYTE"]

PS_PER_S = 1_000_000_000_000
PS_PER_MS = 1_000_000_000
BITS_PER_BYTE = 10  # start, 8 data, stop


class EmulatedSerialBus(can.BusABC):
    """python-can bus over one emulated serial line.

    ``endpoint``: the board's serial port (see the module docstring).  ``scheduler``: the
    emulated clock.  ``baudrate``: the line's rate in Bd (an int, a float or a
    :class:`~fractions.Fraction`: 46875, or ``Fraction(12_000_000, 320)``).  ``gap_s``: a frame
    from the board whose next byte comes after a longer silence is dropped as truncated
    (default: 3 byte times but at least 2 ms, as the firmware does).  ``rx_queue_size``:
    0 = unbounded, else a full queue drops the new frame (counted in ``rx_overruns``).
    ``can_filters`` as in python-can.
    """

    def __init__(self, endpoint, scheduler, baudrate=46_875, channel: str | None = None,
                 gap_s: float | None = None, rx_queue_size: int = 0, name: str = "host",
                 can_filters=None, **kwargs):
        for attr in ("receive", "connect_tx"):
            if not callable(getattr(endpoint, attr, None)):
                raise TypeError(f"EmulatedSerialBus: the endpoint has no {attr}() (expected "
                                "a serial port: receive(byte, start_ps), connect_tx(listener))")
        for attr in ("at", "run_until", "stop"):
            if not callable(getattr(scheduler, attr, None)):
                raise TypeError(f"EmulatedSerialBus: the scheduler has no {attr}()")
        try:
            rate = Fraction(baudrate)
        except (TypeError, ValueError):
            rate = None
        if isinstance(baudrate, bool) or rate is None or not 50 <= rate <= 10_000_000:
            raise ValueError(f"EmulatedSerialBus: baudrate {baudrate!r} must be a number from "
                             "50 to 10000000 Bd")
        if type(rx_queue_size) is not int or rx_queue_size < 0:
            raise ValueError(f"EmulatedSerialBus: rx_queue_size {rx_queue_size!r} must be an "
                             "integer >= 0")
        self.endpoint = endpoint
        self.scheduler = scheduler
        self.baudrate = rate
        self.bit_time_ps = Fraction(PS_PER_S) / rate
        self._byte_ps = BITS_PER_BYTE * self.bit_time_ps
        if gap_s is None:
            gap_ps = max(2 * PS_PER_MS, int(3 * self._byte_ps) + 1)
        else:
            if type(gap_s) not in (int, float) or not gap_s > 0:
                raise ValueError(f"EmulatedSerialBus: gap_s {gap_s!r} must be a number > 0")
            gap_ps = max(1, round(gap_s * PS_PER_S))
        self.channel = channel if channel is not None else "serial"
        self.channel_info = f"emulated serial line {self.channel!r} at {float(rate):g} Bd"
        self.node_name = name
        self.rx_queue_size = rx_queue_size
        self._decoder = SerialFrameDecoder(gap_ps)
        self._rx: deque[can.Message] = deque()
        self._waiting = False
        # times on the line in 1/q ps, q the byte time's denominator, so they stay exact
        self._q = self._byte_ps.denominator
        self._byte_q = self._byte_ps.numerator
        self._line_free_q = scheduler.now * self._q  # when the host's transmitter is idle
        self._line_free_ps = scheduler.now  # (the same, rounded up to a ps)
        #: Frames and bytes sent, frames dropped on a full receive queue.
        self.frames_sent = 0
        self.bytes_sent = 0
        self.rx_overruns = 0
        endpoint.connect_tx(self._on_tx)
        super().__init__(channel=self.channel, can_filters=can_filters, **kwargs)

    # --- the board's bytes ----------------------------------------------------------------
    def _on_tx(self, byte: int, ninth: int, start_ps: int, end_ps: int) -> None:
        if self._is_shutdown:
            return
        for frame in self._decoder.feed(byte, end_ps):
            msg = frame.to_message(end_ps / PS_PER_S, self.channel)
            self.scheduler.at(end_ps, self._deliver, msg, name=f"{self.node_name}: serial rx")

    def _deliver(self, msg: can.Message) -> None:
        if self._is_shutdown:
            return
        if self.rx_queue_size and len(self._rx) >= self.rx_queue_size:
            self.rx_overruns += 1
            return
        self._rx.append(msg)
        if self._waiting and self._matches_filters(msg):
            self._waiting = False
            self.scheduler.stop()

    # --- python-can API -------------------------------------------------------------------
    def counters(self) -> dict[str, int]:
        """The receive side's frame counts: frames, truncated, bad_headers, skipped_bytes, and
        rx_overruns (frames dropped on a full queue)."""
        return {**self._decoder.counters(), "rx_overruns": self.rx_overruns}

    @property
    def line_free_ps(self) -> int:
        """Emulated time (ps) at which the last frame sent has left the host's transmitter."""
        return self._line_free_ps

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self._is_shutdown:
            raise can.CanOperationError("send() on a shut-down EmulatedSerialBus")
        try:
            data = encode_message(msg, (self.scheduler.now // PS_PER_MS) & 0xFFFF_FFFF)
        except SerialFrameError as exc:
            raise can.CanOperationError(f"EmulatedSerialBus {self.node_name}: {exc}") from None
        self.send_bytes(data)
        self.frames_sent += 1

    def send_bytes(self, data: bytes) -> int:
        """Raw bytes onto the line after whatever is going out (noise, a truncated frame, or
        frames built by hand); returns the time (ps) at which the line is free again."""
        data = bytes(data)
        q = self._q
        start = max(self.scheduler.now * q, self._line_free_q)  # in 1/q ps: exact, no drift
        self._line_free_q = start + len(data) * self._byte_q
        self._line_free_ps = -(-self._line_free_q // q)
        self.bytes_sent += len(data)
        if data:
            self.scheduler.at(-(-start // q), self._put, data, start,
                              name=f"{self.node_name}: serial tx")
        return self._line_free_ps

    def _put(self, data: bytes, start: int) -> None:
        receive = self.endpoint.receive
        q, byte_q = self._q, self._byte_q
        for k, byte in enumerate(data):
            receive(byte, start_ps=-(-(start + k * byte_q) // q))

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """The next received message that passes the filters, waiting up to ``timeout``
        emulated seconds (``None``: until one arrives; an error if nothing is scheduled that
        could ever bring one)."""
        if self._is_shutdown:
            raise can.CanOperationError("recv() on a shut-down EmulatedSerialBus")
        if timeout is not None and (isinstance(timeout, bool)
                                    or not isinstance(timeout, (int, float)) or timeout < 0):
            raise ValueError(f"recv: timeout {timeout!r} must be None or a number >= 0")
        sched = self.scheduler
        # rounded up to whole ps: a float wait loop whose ``end - now`` leaves a residue
        # below a ps must still see time move (it would spin for ever otherwise)
        deadline = None if timeout is None else sched.now + math.ceil(timeout * PS_PER_S)
        while True:
            rx = self._rx
            while rx:
                msg = rx.popleft()
                if self._matches_filters(msg):
                    return msg
            now = sched.now
            if deadline is not None and now >= deadline:
                return None
            if deadline is None:
                peek = getattr(sched, "peek_time", None)
                if peek is not None and peek() is None:
                    raise can.CanOperationError(
                        "recv(timeout=None) would wait for ever: nothing is scheduled on the "
                        "emulated clock that could bring a frame")
                limit = now + PS_PER_S
            else:
                limit = deadline
            self._waiting = True
            try:
                sched.run_until(limit)
            finally:
                self._waiting = False

    def arm_wakeup(self, armed: bool) -> None:
        """While armed, a frame that passes the filters stops the emulated clock at the
        instant it arrives (``scheduler.stop``), as it does while ``recv`` waits."""
        self._waiting = bool(armed)

    def _recv_internal(self, timeout):  # pragma: no cover - recv is overridden
        msg = self._rx.popleft() if self._rx else None
        return msg, False

    def _send_periodic_internal(self, msgs, period, duration=None, autostart=True,
                                modifier_callback=None):
        """Periodic sending on the emulated clock (python-can's default uses a thread and
        wall time)."""
        return EmulatedCyclicSendTask(self, msgs, period, duration, autostart,
                                      modifier_callback)

    def __del__(self):  # an emulated line holds no OS resource: no "not shut down" warning
        pass

    def shutdown(self) -> None:
        """Stop listening (the board's port keeps its listener, which then does nothing)."""
        super().shutdown()
