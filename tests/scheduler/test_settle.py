"""Deferred advances: the scheduler settles an event's owner before the event runs (every
processor for an event without an owner), every processor at the end of ``run_until`` and
``run_next``, and none at the end of ``run_until_unsettled``."""

from __future__ import annotations

from firmware_emu.scheduler import Scheduler


class Lazy:
    """Defers every advance; ``pos`` is where it really is."""

    def __init__(self, sched: Scheduler):
        self.pos = sched.now
        self.owed = None
        sched.add_processor(self)

    def advance_to(self, time_ps: int) -> None:
        self.owed = time_ps

    def settle(self) -> None:
        if self.owed is not None:
            self.pos, self.owed = self.owed, None


def test_an_owned_event_settles_only_its_owner():
    s = Scheduler()
    a, b = Lazy(s), Lazy(s)
    seen = []
    s.at(100, lambda: seen.append((a.pos, b.pos)), owner=a)
    s.run_until_unsettled(150)
    assert seen == [(100, 0)]  # a was brought to the event, b was not touched
    assert (a.pos, b.pos) == (100, 0) and a.owed == b.owed == 150


def test_an_event_without_owner_settles_everyone():
    s = Scheduler()
    a, b = Lazy(s), Lazy(s)
    seen = []
    s.at(100, lambda: seen.append((a.pos, b.pos)))
    s.run_until_unsettled(150)
    assert seen == [(100, 100)]


def test_run_until_and_run_next_settle_at_the_end():
    s = Scheduler()
    a, b = Lazy(s), Lazy(s)
    s.run_until(70)
    assert (a.pos, b.pos) == (70, 70)
    s.at(90, lambda: None, owner=b)
    s.run_next()
    assert (a.pos, b.pos) == (90, 90)
    s.run_until_unsettled(120)
    assert (a.pos, b.pos) == (90, 90)
    s.settle()
    assert (a.pos, b.pos) == (120, 120)
