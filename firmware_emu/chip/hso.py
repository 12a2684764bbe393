"""High-speed outputs: the 8-entry CAM, its holding register, the HSO pins and software timers.

An entry is loaded by writing HSO_COMMAND, then HSO_TIME (the time write commits).  A TIMER1
entry fires at the state at which TIMER1 *becomes* equal to its time (so a time equal to the
current TIMER1 value, or already passed, waits for the timer to wrap: MAME's rule), scheduled
as one event per entry.  A TIMER2 entry fires when TIMER2 changes to its time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from . import regs

if TYPE_CHECKING:  # pragma: no cover
    from .n8097bh import N8097BH

CAM_SIZE = 8
_PIN_MASKS = {6: 0x03, 7: 0x0C}  # channels 6 and 7 drive two pins each


@dataclass(slots=True, eq=False)  # eq=False: an entry is itself (the CAM removes *this* one)
class CamEntry:
    command: int
    time: int
    loaded_state: int
    event: object = None


class Hso:
    def __init__(self, chip: N8097BH):
        self.chip = chip
        self.cam: list[CamEntry] = []
        self.holding: CamEntry | None = None
        self.command = 0
        self.time_lo = 0
        self.levels = 0  # HSO.0-HSO.5 output latches (IOS0 bits 0-5)
        self.fired: list[tuple[int, int, int]] = []  # (state, command, time), for tests/traces
        self.keep_log = False
        self._spare_events: list = []  # match events that have run, for new entries

    def reset(self, state: int) -> None:
        for entry in self.cam:
            if entry.event is not None:
                entry.event.cancel()
        self.cam = []
        self.holding = None
        self.command = 0
        self.time_lo = 0
        self._set_levels(0, state)

    # --- SFR side -------------------------------------------------------------------------
    def write_command(self, value: int, state: int) -> None:
        self.command = value

    def write_time_lo(self, value: int, state: int) -> None:
        self.time_lo = value

    def write_time_hi(self, value: int, state: int) -> None:
        self.commit(self.time_lo | (value << 8), state)

    def commit(self, time: int, state: int) -> None:
        """HSO_TIME written: the command/time pair goes into a free CAM slot or holding."""
        entry = CamEntry(self.command, time & 0xFFFF, state)
        if len(self.cam) < CAM_SIZE:
            self._insert(entry, state)
        else:
            self.holding = entry  # overwrites a waiting entry: the firmware checks IOS0.7

    def ios0_bits(self) -> int:
        value = self.levels
        if len(self.cam) >= CAM_SIZE:
            value |= regs.MASK.IOS0_CAM_FULL
        if self.holding is not None:
            value |= regs.MASK.IOS0_HOLD_FULL
        return value

    # --- matching -------------------------------------------------------------------------
    def _insert(self, entry: CamEntry, state: int) -> None:
        self.cam.append(entry)
        if not entry.command & 0x40:  # TIMER1 time base: schedule the match
            timers = self.chip.timers
            now = timers.t1_ticks(state)
            delta = (entry.time - now) & 0xFFFF or 0x10000
            fire = timers.t1_tick_state(now + delta)
            spare = self._spare_events
            if spare:  # an event of an entry that has fired, rearmed for this one
                entry.event = event = spare.pop()
                self.chip.rearm_at_state(event, fire, entry)
            else:
                entry.event = self.chip.at_state(fire, self._fire, entry, name="HSO match")

    def timer2_changed(self, state: int) -> None:
        t2 = self.chip.timers.t2
        for entry in [e for e in self.cam if e.command & 0x40 and e.time == t2]:
            self._fire(state, entry)

    def _fire(self, state: int, entry: CamEntry) -> None:
        if entry not in self.cam:  # pragma: no cover - removed by a reset
            return
        self.cam.remove(entry)
        event, entry.event = entry.event, None
        if self.keep_log:
            self.fired.append((state, entry.command, entry.time))
        self._action(entry.command, state)
        if self.holding is not None:
            held, self.holding = self.holding, None
            self._insert(held, state)
        if event is not None:  # it has run (a TIMER1 entry fires only by its event)
            self._spare_events.append(event)

    def _action(self, command: int, state: int) -> None:
        chip = self.chip
        channel = command & 0x0F
        want_int = command & 0x10
        if channel <= 7:
            pins = _PIN_MASKS.get(channel, 1 << channel)
            levels = self.levels | pins if command & 0x20 else self.levels & ~pins
            self._set_levels(levels, state)
            if want_int:
                chip.interrupt(regs.INT_HSO)
            return
        if channel <= 0x0B:
            chip.ios1 |= 1 << (channel - 8)
        elif channel == 0x0E:
            chip.timers.t2_reset(state)
        elif channel == 0x0F:
            chip.adc.start(state, from_hso=True)
        if want_int:
            chip.interrupt(regs.INT_SOFT_TIMER)

    def _set_levels(self, levels: int, state: int) -> None:
        changed = levels ^ self.levels
        self.levels = levels
        if not changed:
            return
        chip = self.chip
        t = chip.clock.states_to_ps(state)
        enabled = {4: chip.ioc1 & regs.MASK.IOC1_HSO4_EN, 5: chip.ioc1 & regs.MASK.IOC1_HSO5_EN}
        for n in range(6):
            if changed >> n & 1 and enabled.get(n, True):
                chip.pin(f"HSO.{n}").set(levels >> n & 1, t)
