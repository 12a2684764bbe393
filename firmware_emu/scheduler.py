"""The emulated clock: one integer time line and one event queue for everything emulated.

Global time is an integer number of **picoseconds** (``int``, never ``float``).  Everything the
robot side does -- CPU run slices, HSO matches, A/D completions, serial bit times, bus
deliveries, plant updates, host ticks -- is an :class:`Event` in one :class:`Scheduler`.

Ordering is total and deterministic: events run by ``(time_ps, seq)`` where ``seq`` is a
counter incremented at every (re)scheduling, so events at the same time run in the order they
were scheduled.  No event is ever dropped: an event runs exactly once unless it is cancelled.

A callback is called as ``callback(*args)``.  Like simavr's cycle timers, it may return its own
next time: returning an ``int`` re-arms the same :class:`Event` at that absolute time (a CPU
slice returns the time it wants to run again); returning ``None`` ends it.  A callback that
cancels its own event stays cancelled, whatever it returns.

:class:`StateClock` maps a board's state counter (1 state = 3 XTAL periods on the 8X9XBH) to
global time exactly, with rational arithmetic on integers, so that a crystal whose state time
is not a whole number of picoseconds (11.0592 MHz) never drifts.

This module knows nothing about the CPU, the chip, the plant or the host.
"""

from __future__ import annotations

import heapq
import math
import operator
from collections.abc import Callable
from fractions import Fraction
from math import gcd

from .errors import EmulationError

__all__ = [
    "PS_PER_S", "PS_PER_MS", "PS_PER_US", "PS_PER_NS",
    "SchedulerError", "EventError", "Event", "Periodic", "Scheduler", "StateClock",
]

PS_PER_S = 1_000_000_000_000
PS_PER_MS = 1_000_000_000
PS_PER_US = 1_000_000
PS_PER_NS = 1_000

#: Sane XTAL range for :class:`StateClock` (Hz).  Generic bounds, not the 8X9XBH data-sheet
#: limits (those belong to the chip): below 1 kHz is surely a unit mistake (MHz given as Hz),
#: above 1 GHz a state would be shorter than a few picoseconds.
XTAL_MIN_HZ = 1_000
XTAL_MAX_HZ = 1_000_000_000


class SchedulerError(EmulationError):
    """Misuse of the scheduler: a time in the past, a non-integer time, a bad return value."""


class EventError(SchedulerError):
    """A callback raised.  The original exception is ``__cause__``; the queue stays usable."""

    def __init__(self, event: Event, exc: BaseException):
        self.event = event
        self.time_ps = event.time_ps
        super().__init__(f"event {event.name!r} at t={event.time_ps} ps raised "
                         f"{type(exc).__name__}: {exc}")


def _check_time(value, what: str) -> int:
    if type(value) is int:
        return value
    if not isinstance(value, bool):
        try:
            return operator.index(value)  # numpy integers and other exact integer types
        except TypeError:
            pass
    raise SchedulerError(f"{what} must be an int number of picoseconds, "
                         f"got {type(value).__name__} {value!r}")


class Event:
    """A scheduled callback.  Returned by :meth:`Scheduler.at` and friends; use it to cancel
    or move the event.  ``time_ps`` is the time it is (or was last) scheduled for."""

    __slots__ = ("_sched", "time_ps", "_seq", "callback", "args", "_name", "_pending",
                 "_cancelled", "owner")

    def __init__(self, sched: Scheduler, callback: Callable, args: tuple, name: str,
                 owner=None):
        self._sched = sched
        self.callback = callback
        self.args = args
        self._name = name
        #: The processor whose own world the callback touches and nothing else (a chip's
        #: peripheral event), or ``None``: it may touch anything (see :meth:`Scheduler.at`).
        self.owner = owner
        self.time_ps = 0
        self._seq = -1
        self._pending = False
        self._cancelled = False

    @property
    def name(self) -> str:
        """The name given at scheduling, else the callback's qualified name."""
        if self._name:
            return self._name
        return getattr(self.callback, "__qualname__", None) or repr(self.callback)

    @property
    def pending(self) -> bool:
        """True while the event is queued and will run."""
        return self._pending

    @property
    def cancelled(self) -> bool:
        return self._cancelled

    def cancel(self) -> None:
        """Make sure the event never runs (no-op if it already ran or was cancelled)."""
        self._cancelled = True
        if self._pending:
            self._pending = False
            self._sched._stale += 1

    def reschedule(self, time_ps: int) -> None:
        """Move the event to ``time_ps`` (re-arming it if it ran or was cancelled).  It is
        ordered as if newly scheduled now (a fresh sequence number)."""
        self._sched._push(self, time_ps)

    def __repr__(self) -> str:
        state = "pending" if self._pending else ("cancelled" if self._cancelled else "idle")
        return f"<Event {self.name!r} t={self.time_ps} ps {state}>"


class Periodic:
    """A series of calls at ``start_ps + n * period_ps`` (n = 0, 1, ...), computed from n, so
    the phase never drifts.  Returned by :meth:`Scheduler.every`."""

    __slots__ = ("start_ps", "period_ps", "count", "callback", "args", "event")

    def __init__(self, sched: Scheduler, period_ps: int, start_ps: int, callback: Callable,
                 args: tuple, name: str):
        self.start_ps = start_ps
        self.period_ps = period_ps
        self.count = 0  # calls made so far
        self.callback = callback
        self.args = args
        self.event = sched.at(start_ps, self._tick, name=name or
                              getattr(callback, "__qualname__", "") or repr(callback))

    @property
    def next_time_ps(self) -> int:
        return self.start_ps + self.count * self.period_ps

    def cancel(self) -> None:
        self.event.cancel()

    def _tick(self) -> None:
        self.count += 1
        # Re-arm before calling, so that the series survives an exception in the callback
        # and a cancel() from inside the callback stops it.
        self.event.reschedule(self.start_ps + self.count * self.period_ps)
        self.callback(*self.args)


class Scheduler:
    """The global event queue.  ``now`` is the current global time in picoseconds."""

    __slots__ = ("_now", "_heap", "_seq", "_stale", "_stop", "_running", "_processors",
                 "_advancers", "_settlers", "_max_slice")

    def __init__(self, start_ps: int = 0):
        self._now = _check_time(start_ps, "start_ps")
        self._max_slice: int | None = None
        self._heap: list[tuple[int, int, Event]] = []
        self._seq = 0
        self._stale = 0  # heap entries that no longer stand for a pending event
        self._stop = False
        self._running = False
        self._processors: list = []
        self._advancers: list = []  # their bound advance_to methods
        self._settlers: list = []  # the bound settle methods of those that have one

    # -- time -----------------------------------------------------------------------------

    @property
    def now(self) -> int:
        """Current global time (ps).  During a callback: the event's time."""
        return self._now

    def __len__(self) -> int:
        """Number of pending events."""
        return len(self._heap) - self._stale

    # -- scheduling -----------------------------------------------------------------------

    def at(self, time_ps: int, callback: Callable, *args, name: str = "", owner=None) -> Event:
        """Schedule ``callback(*args)`` at absolute ``time_ps`` (>= ``now``).

        ``owner``: a registered processor if the callback touches that processor's own world
        only (its chip's peripherals); before it runs, only that processor is settled (see
        :meth:`add_processor`).  Without an owner every processor is settled first."""
        ev = Event(self, callback, args, name, owner)
        self._push(ev, time_ps)
        return ev

    def after(self, delay_ps: int, callback: Callable, *args, name: str = "") -> Event:
        """Schedule ``callback(*args)`` ``delay_ps`` (>= 0) after ``now``."""
        delay_ps = _check_time(delay_ps, "delay_ps")
        if delay_ps < 0:
            raise SchedulerError(f"event {name or callback!r}: negative delay {delay_ps} ps")
        return self.at(self._now + delay_ps, callback, *args, name=name)

    def every(self, period_ps: int, callback: Callable, *args, start_ps: int | None = None,
              name: str = "") -> Periodic:
        """Call ``callback(*args)`` at ``start_ps + n * period_ps`` for n = 0, 1, ... until
        cancelled.  ``start_ps`` defaults to ``now + period_ps``.  The callback's return value
        is ignored."""
        period_ps = _check_time(period_ps, "period_ps")
        if period_ps <= 0:
            raise SchedulerError(f"periodic {name or callback!r}: period must be > 0 ps, "
                                 f"got {period_ps}")
        if start_ps is None:
            start_ps = self._now + period_ps
        return Periodic(self, period_ps, start_ps, callback, args, name)

    def _push(self, ev: Event, time_ps: int) -> None:
        if type(time_ps) is not int:  # (the message is built only when it is needed)
            time_ps = _check_time(time_ps, f"time of event {ev.name!r}")
        if time_ps < self._now:
            raise SchedulerError(f"event {ev.name!r} scheduled at t={time_ps} ps, "
                                 f"before now={self._now} ps")
        if ev._pending:
            self._stale += 1  # its old heap entry is now stale
        ev.time_ps = time_ps
        ev._seq = seq = self._seq
        self._seq = seq + 1
        ev._pending = True
        ev._cancelled = False
        heapq.heappush(self._heap, (time_ps, seq, ev))
        if self._stale > 64 and self._stale > len(self._heap) // 2:
            self._compact()

    def _compact(self) -> None:
        # Drop stale entries; the order of the rest is unchanged since (time, seq) is total.
        self._heap = [e for e in self._heap if e[2]._pending and e[2]._seq == e[1]]
        heapq.heapify(self._heap)
        self._stale = 0

    def _pop_stale(self) -> None:
        heap = self._heap
        while heap:
            _, seq, ev = heap[0]
            if ev._pending and ev._seq == seq:
                return
            heapq.heappop(heap)
            self._stale -= 1

    def add_processor(self, processor) -> None:
        """Register a processor: an object with ``advance_to(time_ps)`` (a board's CPU).

        Processors are not events.  Before the events at time ``t`` run, every processor is
        advanced to ``t`` (a CPU stops at its first instruction boundary at or after ``t``), and
        at the end of :meth:`run_until` to its limit: whatever the processors and callbacks do
        on the way, every processor has been advanced to the end of every run.

        The contract of ``advance_to(t)``: return having reached ``t``, or earlier only if an
        event earlier than ``t`` is pending (one the processor scheduled while running); the
        scheduler then runs that event and calls ``advance_to`` again.  A processor may also
        cancel or move the event it was being advanced to: the scheduler then advances it
        further, to the next event or the limit.  A processor that schedules an event earlier
        than the time it was advanced to is fine: the earliest event always runs next.

        A processor may also *defer* an advance: when nothing it does until ``t`` can be seen
        by anyone or depend on anything but itself (a CPU parked in a proven idle loop), it may
        return at once, remember ``t`` and run there only when ``settle()`` is called (its
        results are the same either way: a run in one slice equals the run in many).  The
        scheduler settles the owner of an event before the event runs (every processor for an
        event without an owner) and every processor at the end of :meth:`run_until` (unless
        told not to: :meth:`run_until_unsettled`); whatever else touches a processor from
        outside settles it first.
        """
        self._processors.append(processor)
        self._advancers.append(processor.advance_to)
        settle = getattr(processor, "settle", None)
        if settle is not None:
            self._settlers.append(settle)

    def settle(self) -> None:
        """Bring every processor that deferred an advance up to where it was advanced."""
        for settle in self._settlers:
            settle()

    @property
    def max_slice_ps(self) -> int | None:
        """Lookahead between processors (ps), or ``None`` (the default: none).

        Processors are advanced one after the other, each up to the next event, so a processor
        advanced early in a round does not see an event that a later one creates (a CAN frame
        another board starts).  With a lookahead L, a round advances every processor by at most
        L at a time and looks at the queue again in between, so no processor runs more than L
        past an event created by another.  That is exact for couplings whose effects come at
        least L after their cause (a CAN frame ends at least 44 bit times after it starts)."""
        return self._max_slice

    @max_slice_ps.setter
    def max_slice_ps(self, value: int | None) -> None:
        if value is not None:
            value = _check_time(value, "max_slice_ps")
            if value <= 0:
                raise SchedulerError(f"max_slice_ps must be > 0 ps or None, got {value}")
        self._max_slice = value

    def limit_slice(self, lookahead_ps: int) -> None:
        """Lower :attr:`max_slice_ps` to at most ``lookahead_ps`` (never raise it): for a
        coupling whose effects come at least that long after their cause."""
        if self._max_slice is None or lookahead_ps < self._max_slice:
            self.max_slice_ps = lookahead_ps

    def _advance(self, limit_ps: int) -> int:
        """Advance every processor to the next event time, or ``limit_ps`` if that is sooner
        (in steps of at most ``max_slice_ps``, re-reading the queue after each); return that
        target time."""
        self._pop_stale()
        heap = self._heap
        target = heap[0][0] if heap and heap[0][0] < limit_ps else limit_ps
        q = self._max_slice
        if q is None or target - self._now <= q:
            for processor in self._processors:
                processor.advance_to(target)
            return target
        horizon = self._now
        while horizon < target:
            horizon = min(target, horizon + q)
            for processor in self._processors:
                processor.advance_to(horizon)
            self._pop_stale()
            heap = self._heap
            if heap and heap[0][0] < target:
                target = heap[0][0]
        return target

    # -- inspection -----------------------------------------------------------------------

    def peek_time(self) -> int | None:
        """Time of the next pending event, or ``None`` if there is none.  A CPU may run up to
        (not including the effects of) this time without missing anything."""
        self._pop_stale()
        return self._heap[0][0] if self._heap else None

    # -- running --------------------------------------------------------------------------

    def stop(self) -> None:
        """From a callback: end the current :meth:`run_until` after this callback returns."""
        self._stop = True

    def _next_live_ps(self) -> float:
        """The time of the earliest live event (cancelled entries on top of the queue are
        dropped on the way), or infinity when none is queued."""
        heap = self._heap
        while heap:
            _, seq, ev = heap[0]
            if ev._pending and ev._seq == seq:
                return heap[0][0]
            heapq.heappop(heap)
            self._stale -= 1
        return math.inf

    def run_until(self, time_ps: int) -> bool:
        """Run every pending event with time <= ``time_ps`` in order, including events that
        callbacks schedule on the way, then set ``now = time_ps``.  Every processor has then
        been advanced (and settled) to ``time_ps``.

        Returns True if the run reached ``time_ps``, False if a callback called :meth:`stop`
        (then ``now`` stays at that callback's time and later events stay queued).
        """
        try:
            return self.run_until_unsettled(time_ps)
        finally:
            for settle in self._settlers:
                settle()

    def run_until_unsettled(self, time_ps: int) -> bool:
        """:meth:`run_until`, except that processors which deferred their advance to
        ``time_ps`` stay deferred: for a caller that then touches only what settles the
        processors it touches (a host's port access to one board's mailbox), so that the
        boards it does not touch cost nothing."""
        if type(time_ps) is not int:
            time_ps = _check_time(time_ps, "run_until time")
        if time_ps < self._now:
            raise SchedulerError(f"run_until({time_ps} ps) is before now={self._now} ps")
        if self._running:
            raise SchedulerError("run_until called from inside a callback")
        self._stop = False
        heap = self._heap
        pop = heapq.heappop
        procs = self._processors
        target = time_ps
        if procs and self._max_slice is None:
            # Fast path (a host polling in small steps): no event is due by time_ps, so the
            # first round advances every processor to time_ps -- what the loop below does
            # first too.  If that round leaves nothing due either, the run is over.
            if self._next_live_ps() > time_ps:
                self._running = True
                try:
                    for advance_to in self._advancers:
                        advance_to(time_ps)
                finally:
                    self._running = False
                if self._next_live_ps() > time_ps:
                    self._now = time_ps
                    return True
            heap = self._heap
        self._running = True
        try:
            while True:
                if procs:
                    target = self._advance(time_ps)
                    heap = self._heap  # _compact may have replaced the list
                while heap:  # drop stale entries (the processors may have cancelled events)
                    t, seq, ev = heap[0]
                    if ev._pending and ev._seq == seq:
                        break
                    pop(heap)
                    self._stale -= 1
                if heap and heap[0][0] <= target:
                    t, seq, ev = pop(heap)
                    self._fire(ev, t)
                    if self._stop:
                        self._stop = False
                        return False
                    heap = self._heap
                    continue
                if target < time_ps:
                    # The processors were advanced to an event that was cancelled or moved
                    # on the way (a chip reset cancels its peripherals' events): go on.
                    continue
                break
            self._now = time_ps
            return True
        finally:
            self._running = False

    def run_next(self) -> Event | None:
        """Run the next pending event (moving ``now`` to its time) and return it; return
        ``None`` and leave ``now`` alone if the queue is empty (if the processors cancel the
        last pending event while being advanced to it, ``now`` moves to that time and ``None``
        is returned)."""
        if self._running:
            raise SchedulerError("run_next called from inside a callback")
        self._pop_stale()
        if not self._heap:
            return None
        self._running = True
        try:
            if self._processors:
                while True:  # until the event the processors reached is still the next one
                    target = self._advance(self._heap[0][0])
                    self._pop_stale()
                    if not self._heap:  # the processors cancelled every event
                        self._now = target
                        return None
                    if self._heap[0][0] <= target:
                        break
            t, _, ev = heapq.heappop(self._heap)
            self._fire(ev, t)
        finally:
            self._running = False
            self._stop = False
            for settle in self._settlers:
                settle()
        return ev

    def _fire(self, ev: Event, t: int) -> None:
        self._now = t
        ev._pending = False
        owner = ev.owner
        if owner is None:
            for settle in self._settlers:
                settle()
        else:
            owner.settle()
        try:
            nxt = ev.callback(*ev.args)
        except Exception as exc:
            raise EventError(ev, exc) from exc
        if nxt is not None:
            if ev._cancelled:
                return
            if type(nxt) is not int:
                raise SchedulerError(f"event {ev.name!r} at t={t} ps: callback returned "
                                     f"{nxt!r}; expected None or an int time in ps")
            self._push(ev, nxt)


class StateClock:
    """Exact map between a board's state counter and global time (ps).

    One state lasts ``xtal_periods_per_state / xtal_hz`` seconds, i.e. the rational number
    ``P = xtal_periods_per_state * 10**12 / xtal_hz`` picoseconds.  State ``s`` (counted from 0
    at ``origin_ps``) starts at ``states_to_ps(s) = origin_ps + floor(s * P)``.  The inverse
    functions are defined against that floored time, so they are consistent with it:

    - ``ps_to_states_ceil(t)``: the first state that starts at or after ``t``;
    - ``ps_to_states_floor(t)``: the last state that starts at or before ``t``;

    and ``ps_to_states_ceil(states_to_ps(s)) == ps_to_states_floor(states_to_ps(s)) == s``
    (this needs P >= 1 ps, which the XTAL range guarantees).
    """

    __slots__ = ("xtal_hz", "origin_ps", "xtal_periods_per_state", "_num", "_den")

    def __init__(self, xtal_hz: int, origin_ps: int = 0, xtal_periods_per_state: int = 3):
        if isinstance(xtal_hz, bool) or not isinstance(xtal_hz, (int, float, Fraction)):
            raise SchedulerError(f"xtal_hz must be a number of Hz, got {xtal_hz!r}")
        if isinstance(xtal_hz, float):
            if not xtal_hz.is_integer():
                raise SchedulerError(f"xtal_hz must be a whole number of Hz, got {xtal_hz!r} "
                                     "(give an int, or a Fraction for an exotic crystal)")
            xtal_hz = int(xtal_hz)
        if not XTAL_MIN_HZ <= xtal_hz <= XTAL_MAX_HZ:
            raise SchedulerError(f"xtal_hz = {xtal_hz} Hz is outside the sane range "
                                 f"{XTAL_MIN_HZ}..{XTAL_MAX_HZ} Hz (a unit mistake?)")
        if type(xtal_periods_per_state) is not int or xtal_periods_per_state < 1:
            raise SchedulerError(f"xtal_periods_per_state must be an int >= 1, "
                                 f"got {xtal_periods_per_state!r}")
        self.xtal_hz = xtal_hz
        self.origin_ps = _check_time(origin_ps, "origin_ps")
        self.xtal_periods_per_state = xtal_periods_per_state
        p = Fraction(xtal_periods_per_state * PS_PER_S) / Fraction(xtal_hz)
        self._num = p.numerator
        self._den = p.denominator
        assert gcd(self._num, self._den) == 1

    @property
    def state_ps(self) -> Fraction:
        """Exact duration of one state in ps."""
        return Fraction(self._num, self._den)

    def states_to_ps(self, states: int) -> int:
        """Global time (ps) at which state ``states`` starts (floor of the exact value)."""
        return self.origin_ps + states * self._num // self._den

    def ps_to_states_ceil(self, time_ps: int) -> int:
        """The first state starting at or after ``time_ps``."""
        return -((self.origin_ps - time_ps) * self._den // self._num)

    def ps_to_states_floor(self, time_ps: int) -> int:
        """The last state starting at or before ``time_ps``."""
        return -((self.origin_ps - time_ps - 1) * self._den // self._num) - 1

    def __repr__(self) -> str:
        return (f"StateClock(xtal_hz={self.xtal_hz}, origin_ps={self.origin_ps}, "
                f"xtal_periods_per_state={self.xtal_periods_per_state})")
