"""The 10-bit A/D converter of the 8097BH: 8 channels, 88-state conversion, done interrupt.

Each channel's input is a callable ``source(time_ps) -> volts`` the board provides (a motor's
current-sense voltage, say), evaluated once, at the start of the conversion (sample and hold).
The result is ``floor(v / VREF * 1024)`` clamped to 0..1023, reported in AD_RESULT as bits 15-6
with the channel in bits 2-0 and bit 3 = busy.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING

from . import regs

if TYPE_CHECKING:  # pragma: no cover
    from .n8097bh import N8097BH

CONVERSION_STATES = 88
VREF_V = 5.0


class Adc:
    def __init__(self, chip: N8097BH):
        self.chip = chip
        self.sources: list[Callable[[int], float] | None] = [None] * 8
        self.command = 0
        self.result = 0  # 10-bit code of the last conversion
        self.channel = 0
        self.busy = False
        self._event = None  # the pending end of conversion, if any
        self._done_event = None  # the event that ends conversions (rearmed for each one)
        #: (start state, channel, code) of the last 256 conversions
        self.conversions: deque[tuple[int, int, int]] = deque(maxlen=256)

    def connect(self, channel: int, source: Callable[[int], float]) -> None:
        self.sources[channel] = source

    def reset(self, state: int) -> None:
        self.command = 0
        self.busy = False
        if self._event is not None:
            self._event.cancel()
            self._event = None

    def write_command(self, value: int, state: int) -> None:
        self.command = value & 0x0F
        if value & 0x08:
            self.start(state)

    def start(self, state: int, from_hso: bool = False) -> None:
        """Start a conversion of the AD_COMMAND channel (a new start restarts a busy one)."""
        self.channel = self.command & 7
        source = self.sources[self.channel]
        volts = source(self.chip.clock.states_to_ps(state)) if source is not None else 0.0
        code = int(volts / VREF_V * 1024)
        code = 0 if code < 0 else 1023 if code > 1023 else code
        self.busy = True
        # one event for every conversion: a restart moves a pending one (it never ends twice)
        event = self._done_event
        if event is None:
            event = self._done_event = self.chip.at_state(state + CONVERSION_STATES,
                                                          self._done, code, name="A/D done")
        else:
            self.chip.rearm_at_state(event, state + CONVERSION_STATES, code)
        self._event = event
        self.conversions.append((state, self.channel, code))

    def _done(self, state: int, code: int) -> None:
        self._event = None
        self.busy = False
        self.result = code
        self.chip.interrupt(regs.INT_AD_DONE)

    def result_word(self) -> int:
        return (self.result << 6) | (0x08 if self.busy else 0) | self.channel
