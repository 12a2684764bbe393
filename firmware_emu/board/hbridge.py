"""The H-bridge between a joint board's PWM output and its motor.

Inputs: the chip's PWM output (as the average high fraction of P2.5, reported by the chip on
every change, see :class:`~firmware_emu.chip.pwm.Pwm`), a direction pin, an enable pin and a brake
pin (active levels configurable).  Output: the average voltage across the motor terminals,
handed to the motor plant as a piecewise-constant input whenever it changes.

Why averaging: the PWM period is 64 µs (256 states at 12 MHz) while the motor's electrical time
constant is milliseconds, so the plant sees the period average (ripple is not modelled).  The
driver's dead time removes a fixed part of every period: the effective duty is
``max(0, duty - deadband)``.  Disabled or braking, the bridge applies 0 V (both low-side
switches on; a coasting open circuit is not modelled).  The motor current, measured through a
sense resistor and amplifier, is offered to an A/D channel as a voltage around a mid-scale
offset so that both directions are readable.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class HBridgeParams:
    supply_V: float = 24.0
    deadband_fraction: float = 0.02  # dead time / PWM period
    dir_active_high: bool = True  # DIR pin high = forward (positive voltage)
    enable_active_high: bool = True
    brake_active_high: bool = True
    sense_resistor_ohm: float = 0.02
    sense_gain: float = 8.0  # amplifier V/V
    sense_offset_V: float = 2.5  # output at zero current


class HBridge:
    def __init__(self, params: HBridgeParams, apply_voltage: Callable[[int, float], None]):
        self.params = params
        self.apply_voltage = apply_voltage  # apply_voltage(time_ps, volts)
        self.duty = 0.0
        self.forward = True
        self.enabled = True
        self.braking = False
        self.volts = 0.0

    # Signal listeners --------------------------------------------------------------------
    def on_pwm(self, fraction: float, time_ps: int) -> None:
        self.duty = fraction
        self._update(time_ps)

    def on_dir(self, level: int, time_ps: int) -> None:
        self.forward = bool(level) == self.params.dir_active_high
        self._update(time_ps)

    def on_enable(self, level: int, time_ps: int) -> None:
        self.enabled = bool(level) == self.params.enable_active_high
        self._update(time_ps)

    def on_brake(self, level: int, time_ps: int) -> None:
        self.braking = bool(level) == self.params.brake_active_high
        self._update(time_ps)

    def output_voltage(self) -> float:
        p = self.params
        if not self.enabled or self.braking:
            return 0.0
        effective = self.duty - p.deadband_fraction
        if not effective > 0.0:  # max(0.0, effective), without the call (the same result)
            effective = 0.0
        volts = p.supply_V * effective
        return volts if self.forward else -volts

    def _update(self, time_ps: int) -> None:
        volts = self.output_voltage()
        if volts != self.volts:
            self.volts = volts
            self.apply_voltage(time_ps, volts)

    def sense_voltage(self, current_A: float) -> float:
        """The current-sense amplifier's output for a motor current."""
        p = self.params
        return p.sense_offset_V + current_A * p.sense_resistor_ohm * p.sense_gain
