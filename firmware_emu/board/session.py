"""Run one joint board on its own, for people developing firmware: load it, optionally bridge
its serial port to a pty or a pyserial URL and trace pins to a VCD file, run it for a while
(optionally paced to real time so a human at a terminal can follow) and summarise.  The VCD
trace (through the chip's observation API) has the traced pins and the raw PWM_CONTROL."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from ..chip.serial_bridge import SerialBridge
from ..chip.vcd import VcdWriter
from .board import JointBoard
from .config import load_board_config

DEFAULT_TRACE_PINS = ("HSO.0", "HSO.1", "HSO.2", "HSO.3", "P1.0", "P1.1", "P1.2", "EXTINT")


@dataclass
class SessionSummary:
    emulated_s: float
    wall_s: float
    states: int
    instructions: int  # executed by the chip (skipped idle-loop iterations included)
    resets: dict  # ResetLog.summary(): count, by_cause, first and last few (state, cause)
    encoder_count: int
    motor_speed_rad_s: float
    serial_sent: bytes
    serial_received: bytes


class BoardSession:
    """One board with its firmware (anything :meth:`JointBoard.load_firmware` takes: a
    ``Program``, a ``Path`` to a file, or ASM-96 source text)."""

    def __init__(self, firmware, board_config: str | Path | None = None, pty: bool = False,
                 url: str | None = None, vcd: str | Path | None = None,
                 trace_pins=DEFAULT_TRACE_PINS):
        self.board = JointBoard(load_board_config(board_config))
        self.board.load_firmware(firmware)
        chip = self.board.chip
        self.bridge = None
        if pty or url:
            self.bridge = SerialBridge(chip, url=url, pty=pty)
        self.vcd = VcdWriter(vcd, chip, trace_pins, pwm=True) if vcd else None

    @property
    def serial_name(self) -> str | None:
        return self.bridge.name if self.bridge is not None else None

    def run(self, seconds: float, realtime: bool = False, slice_s: float = 0.01,
            clock=time.perf_counter, sleep=time.sleep) -> SessionSummary:
        """Run ``seconds`` of emulated time in slices; with ``realtime``, after each slice
        ``sleep`` until ``clock`` has caught up with the emulated time."""
        board = self.board
        wall0 = clock()
        done = 0.0
        while done < seconds:
            step = min(slice_s, seconds - done)
            board.run_for(step)
            done += step
            if realtime:
                lag = done - (clock() - wall0)
                if lag > 0:
                    sleep(lag)
        t = board.scheduler.now
        bridge = self.bridge
        return SessionSummary(done, clock() - wall0, board.chip.states,
                              board.chip.cpu.instructions, board.chip.resets.summary(),
                              board.encoder.count(t),
                              board.drive.motor_speed_rad_s(t),
                              bytes(bridge.sent) if bridge else b"",
                              bytes(bridge.received) if bridge else b"")

    def close(self) -> None:
        if self.bridge is not None:
            self.bridge.close()
        if self.vcd is not None:
            self.vcd.close()
