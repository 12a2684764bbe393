"""The PWM output: an 8-bit counter advancing every state, period 256 states.

The pin is high while the counter is below PWM_CONTROL (0 = always low); a written value takes
effect at the start of the next period.  Listeners (the H-bridge) are told each change of the
effective duty with the exact time it takes effect, so nothing is evaluated per period.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

from . import regs

if TYPE_CHECKING:  # pragma: no cover
    from .n8097bh import N8097BH

PERIOD_STATES = 256


class Pwm:
    def __init__(self, chip: N8097BH):
        self.chip = chip
        self.origin = 0
        self.duty = 0  # effective value
        self.written = 0
        self.enabled = False  # IOC1.0: P2.5 is the PWM output
        #: (effective state, duty) of the last 64 duty changes
        self.changes: deque[tuple[int, int]] = deque([(0, 0)], maxlen=64)
        self._listeners: list[Callable[[float, int], None]] = []
        self._last_fraction = 0.0
        self._event = None  # the pending reload, if any
        self._reload_event = None

    def connect(self, listener: Callable[[float, int], None]) -> None:
        """``listener(high_fraction, time_ps)`` whenever the average level of P2.5 changes:
        duty/256 while IOC1.0 routes the PWM to the pin, else the P2.5 latch (0 or 1)."""
        self._listeners.append(listener)

    def reset(self, state: int) -> None:
        self.origin = state
        self.written = 0
        if self._event is not None:
            self._event.cancel()
            self._event = None
        self._apply(0, state)

    def next_period_start(self, state: int) -> int:
        k = (state - self.origin) // PERIOD_STATES + 1
        return self.origin + k * PERIOD_STATES

    def write(self, value: int, state: int) -> None:
        self.written = value
        if self._event is None and value != self.duty:
            event = self._reload_event  # one event for every reload, rearmed
            if event is None:
                event = self._reload_event = self.chip.at_state(
                    self.next_period_start(state), self._period, name="PWM reload")
            else:
                self.chip.rearm_at_state(event, self.next_period_start(state))
            self._event = event

    def _period(self, state: int) -> None:
        self._event = None
        self._apply(self.written, state)

    def set_enabled(self, enabled: bool, state: int) -> None:
        self.enabled = enabled
        self._notify(state)

    def _apply(self, duty: int, state: int) -> None:
        if duty == self.duty:
            return
        self.duty = duty
        self.changes.append((state, duty))
        self._notify(state)

    def _notify(self, state: int) -> None:
        """Tell listeners if the pin's average level changed (called on duty, IOC1, P2)."""
        if self.enabled:
            fraction = self.duty / PERIOD_STATES
        else:
            fraction = float(self.chip.ports.p2_latch >> 5 & 1)
        if fraction == self._last_fraction:
            return
        self._last_fraction = fraction
        t = self.chip.clock.states_to_ps(state)
        for listener in self._listeners:
            listener(fraction, t)

    refresh = _notify

    def level(self, state: int) -> int:
        """The PWM waveform at ``state`` (before IOC1.0 routes it to P2.5)."""
        duty = self.duty_at(state)
        return 1 if (state - self.origin) % PERIOD_STATES < duty else 0

    def duty_at(self, state: int) -> int:
        for s, d in reversed(self.changes):
            if s <= state:
                return d
        return self.changes[0][1]

    def pin_level(self, state: int) -> int:
        chip = self.chip
        if chip.ioc1 & regs.MASK.IOC1_PWM:
            return self.level(state)
        return chip.ports.p2_latch >> 5 & 1
