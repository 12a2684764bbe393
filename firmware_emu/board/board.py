"""The joint-controller board: an N8097BH, its external memory, a quadrature counter, the host
mailbox, DIP switches, an Intel 82527 CAN controller and an H-bridge, wired to one DC drive of
the plant.

The wiring comes from a :class:`~.config.BoardConfig` (TOML).  The board does not own the
clock: it plugs its chip into a scheduler (its own if none is given) and its bridge into a
plant drive (a stand-alone wheel drive from the plant's defaults if none is given).

``board.observe`` watches the board without changing it (bus accesses of its devices, SFR and
PWM writes, pins; see :mod:`firmware_emu.chip.observe`).
"""

from __future__ import annotations

from pathlib import Path

from intelhex import IntelHexError

from bus.can_segment import CanSegment

from ..asm import AsmError, Program, assemble, assemble_file, read_hex
from ..chip import N8097BH
from ..errors import EmulationError
from ..mcs96 import MemoryBus
from ..plant import RobotPlant, WheelDrive, default_config
from ..scheduler import Scheduler
from .config import BoardConfig, load_board_config
from .devices import DipSwitches, Mailbox, QuadratureCounter
from .hbridge import HBridge
from .i82527 import I82527

#: The shortest CAN frame (a standard data frame with no data, before stuffing), in bits.
CAN_LOOKAHEAD_BITS = 44

_FIRMWARE_SUFFIXES = (".a96", ".asm", ".src", ".inc", ".hex", ".ihx")


class FirmwareError(EmulationError):
    """Firmware that cannot be loaded (bad file, assembly errors, code outside the EPROM)."""


class JointBoard:
    def __init__(self, config: BoardConfig | None = None, scheduler: Scheduler | None = None,
                 drive=None, name: str | None = None, origin_ps: int = 0,
                 can_segment: CanSegment | None = None):
        """``can_segment``: the CAN bus the board's 82527 is plugged into (default: a segment
        of its own, with no other node on it)."""
        self.config = cfg = config if config is not None else load_board_config()
        self.name = name or cfg.name
        self.scheduler = scheduler if scheduler is not None else Scheduler()
        memory = MemoryBus()
        memory.map("unmapped", 0x0000, 0xFFFF)
        for region in cfg.memory:
            memory.map(region.kind, region.start, region.end, region.wait_states)
        self.chip = chip = N8097BH(cfg.xtal_hz, memory, self.scheduler, origin_ps, self.name)
        if drive is None:
            drive = WheelDrive(default_config(), self.scheduler.now, name=f"{self.name} drive")
        self.drive = drive
        self.encoder = QuadratureCounter(chip, cfg.encoder.base, drive.encoder_count,
                                         name=f"{self.name} encoder")
        memory.add_device(self.encoder.device, cfg.encoder.wait_states)
        self.mailbox = Mailbox(chip, cfg.mailbox.base, name=f"{self.name} mailbox",
                               depth=cfg.mailbox.fifo_depth)
        for device in self.mailbox.devices:
            memory.add_device(device, cfg.mailbox.wait_states)
        self.mailbox.on_sync = self.encoder.capture
        self.dip = DipSwitches(cfg.dip.base, cfg.dip.node_id, cfg.dip.bitrate_kbit,
                               links=cfg.dip.links,
                               name=f"{self.name} DIP switches")
        memory.add_device(self.dip.device, cfg.dip.wait_states)
        self.bridge = bridge = HBridge(cfg.bridge, drive.set_voltage)
        chip.pwm.connect(bridge.on_pwm)
        for pin, listener in ((cfg.bridge.dir_pin, bridge.on_dir),
                              (cfg.bridge.enable_pin, bridge.on_enable),
                              (cfg.bridge.brake_pin, bridge.on_brake)):
            signal = chip.pin(pin)
            listener(signal.level, self.scheduler.now)
            signal.connect(listener)
        chip.adc.connect(cfg.bridge.current_sense_channel,
                         lambda t: bridge.sense_voltage(drive.current_A(t)))
        #: The observation API (:mod:`firmware_emu.chip.observe`): the chip's, with the board's
        #: devices named by their config sections (``"encoder"``, ``"mailbox"``, ``"dip"``).
        self.observe = obs = chip.observe
        obs.alias("encoder", self.encoder.device)
        obs.alias("mailbox", *self.mailbox.devices)
        obs.alias("dip", self.dip.device)
        self.can: I82527 | None = None
        if cfg.can.present:
            self._add_can(cfg, can_segment)
            obs.alias("can", self.can.device)

    def _add_can(self, cfg: BoardConfig, segment: CanSegment | None) -> None:
        chip = self.chip
        sched = self.scheduler
        if segment is None:
            segment = CanSegment(sched, name=f"{self.name} can")
        clock, cpu = chip.clock, chip.cpu
        access_time = chip.now_ps

        def stop_cpu_at(time_ps: int) -> None:
            cpu.stop_at(clock.ps_to_states_ceil(time_ps))

        def on_bus(bit_time_ps: int) -> None:
            # Two CPUs on one segment: bound how far one runs past a frame the other starts
            # (see Scheduler.max_slice_ps; a frame lasts at least 44 bit times).
            if cfg.can.lookahead and sum(isinstance(p.node, I82527)
                                         for p in segment.ports) >= 2:
                sched.limit_slice(CAN_LOOKAHEAD_BITS * bit_time_ps)

        self.can = can = I82527(sched, segment, cfg.can.base, cfg.can.xtal_hz,
                                name=f"{self.name} 82527", access_time=access_time,
                                stop_cpu_at=stop_cpu_at, on_bus=on_bus)
        chip.memory.add_device(can.device, cfg.can.wait_states)
        on_bus(segment.bit_time_ps)  # the segment's nominal rate until Init is cleared
        if cfg.can.int_pin != "none":
            pin = chip.pin(cfg.can.int_pin)  # through an inverter: INT# low = pin high
            can.int_pin.connect(lambda level, t: pin.set(1 - level, t))
            pin.set(1 - can.int_pin.level, sched.now)
        # the board's RESET line resets the 82527 with the 8097BH
        chip_reset = cpu.on_reset

        def on_reset() -> None:
            chip_reset()
            can.hardware_reset(max(sched.now, access_time()))

        cpu.on_reset = on_reset

    # --- firmware -------------------------------------------------------------------------
    def load_firmware(self, firmware: Program | Path | str | None = None, *,
                      file: str | Path | None = None, include_paths=()) -> Program | None:
        """Program the EPROM, then reset the chip.  What is loaded is never guessed:

        * a :class:`~firmware_emu.asm.Program`: its image;
        * a :class:`pathlib.Path`, or ``file=`` (a path as ``str`` or ``Path``): that file, as
          Intel HEX if it ends in ``.hex``/``.ihx``, else as ASM-96 source;
        * a ``str``: ASM-96 source text, always (``"LD 30H, #1"`` is one line of source).

        Returns the assembled :class:`Program` (``None`` for a HEX file).  Assembly errors raise
        :class:`~firmware_emu.asm.AsmError` (every error, ``FILE:LINE:COL: error: ...``); a file
        that cannot be read, code outside the board's memory map or a wrong argument raise
        :class:`FirmwareError`.
        """
        if (firmware is None) == (file is None):
            raise FirmwareError(f"{self.name}: load_firmware takes one firmware: a Program, a "
                                "Path, source text, or file=...")
        if file is not None:
            if not isinstance(file, (str, Path)):
                raise FirmwareError(f"{self.name}: file= must be a path (str or Path), not "
                                    f"{type(file).__name__}")
            firmware = Path(file)
        if isinstance(firmware, Program):
            program, blocks = firmware, firmware.image
        elif isinstance(firmware, Path):
            program, blocks = self._read_file(firmware, include_paths)
        elif isinstance(firmware, str):
            program = self._assemble_text(firmware, include_paths)
            blocks = program.image
        else:
            raise FirmwareError(f"{self.name}: firmware must be a Program, a Path or ASM-96 "
                                f"source text (str), not {type(firmware).__name__}")
        memory = self.chip.memory
        for addr, data in blocks:
            for a in (addr, addr + len(data) - 1):
                if memory.base_type[a >> 8] == 3:  # unmapped
                    raise FirmwareError(f"{self.name}: firmware byte at {a:04X}H is outside the "
                                        "board's memory map")
            memory.load(addr, data)
        self.chip.reset(cause="firmware loaded")
        return program

    def _read_file(self, path: Path, include_paths) -> tuple[Program | None, list]:
        if not path.is_file():
            what = "is not a file" if path.exists() else "does not exist"
            raise FirmwareError(f"{self.name}: firmware file {path} {what}")
        if path.suffix.lower() in (".hex", ".ihx"):
            try:
                return None, read_hex(path)
            except (OSError, IntelHexError) as exc:
                raise FirmwareError(f"{self.name}: cannot read Intel HEX file {path}: "
                                    f"{exc}") from exc
        program = assemble_file(path, include_paths=include_paths)
        return program, program.image

    def _assemble_text(self, text: str, include_paths) -> Program:
        try:
            return assemble(text, filename=f"<{self.name} firmware>",
                            include_paths=include_paths)
        except AsmError as exc:
            stripped = text.strip()
            if "\n" in stripped or Path(stripped).suffix.lower() not in _FIRMWARE_SUFFIXES:
                raise
            # It failed, and it looks like a file name: say how to load a file.
            raise FirmwareError(f"{self.name}: {exc}\n(a str is ASM-96 source text; to load "
                                f"the file {stripped}, pass Path({stripped!r}) or "
                                f"file={stripped!r})") from exc

    # --- running --------------------------------------------------------------------------
    def run_for(self, seconds: float) -> None:
        """Run the whole scheduler for ``seconds`` of emulated time."""
        self.scheduler.run_until(self.scheduler.now + round(seconds * 1e12))


def paper_robot_boards(scheduler: Scheduler | None = None, plant: RobotPlant | None = None,
                       config: BoardConfig | None = None,
                       can_segment: CanSegment | None = None
                       ) -> tuple[list[JointBoard], RobotPlant]:
    """The paper's three joint boards (left wheel, right wheel, z screw) on one scheduler,
    their 82527s on one CAN segment (``can_segment``, default a new one: ``boards[0].can
    .segment``)."""
    scheduler = scheduler if scheduler is not None else Scheduler()
    plant = plant if plant is not None else RobotPlant(start_ps=scheduler.now)
    cfg = config if config is not None else load_board_config()
    if can_segment is None and cfg.can.present:
        can_segment = CanSegment(scheduler, name="can0")
    boards = [JointBoard(cfg, scheduler, drive, name, can_segment=can_segment)
              for name, drive in (("left", plant.left), ("right", plant.right), ("z", plant.z))]
    return boards, plant
