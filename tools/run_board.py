#!/usr/bin/env python3
"""Run one joint board (N8097BH + counter + mailbox + H-bridge + motor) with a firmware.

Examples:
  run_board.py bench/board_pd.a96 --seconds 2 --vcd pins.vcd
  run_board.py my_firmware.a96 --pty --realtime --seconds 600   # then: screen /dev/pts/N
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from firmware_emu.board.session import BoardSession  # noqa: E402
from firmware_emu.errors import EmulationError  # noqa: E402
from tools.cliargs import positive_float  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[2:]))
    ap.add_argument("firmware", type=Path, help="ASM-96 source (.a96) or Intel HEX (.hex)")
    ap.add_argument("--seconds", type=positive_float, default=1.0, help="emulated seconds to run")
    ap.add_argument("--board", help="board TOML overriding firmware_emu/board/joint_board.toml")
    ap.add_argument("--pty", action="store_true", help="bridge the serial port to a new pty")
    ap.add_argument("--url", help="bridge the serial port to a pyserial URL (loop://, ...)")
    ap.add_argument("--vcd", help="write a VCD trace of the HSO and bridge pins here")
    ap.add_argument("--realtime", action="store_true", help="pace the emulation to wall time")
    args = ap.parse_args(argv)
    if args.seconds <= 0:
        ap.error("--seconds must be > 0")
    try:
        session = BoardSession(args.firmware, args.board, pty=args.pty, url=args.url,
                               vcd=args.vcd)
        if session.serial_name and args.pty:
            print(f"serial port on {session.serial_name}", flush=True)
        try:
            s = session.run(args.seconds, realtime=args.realtime)
        finally:
            session.close()
    except EmulationError as exc:
        print(f"run_board: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    print(f"{s.emulated_s:g} s emulated in {s.wall_s:.2f} s ({s.emulated_s / s.wall_s:.1f}x), "
          f"{s.states} states, {s.instructions} instructions")
    causes = ", ".join(f"{cause} x{n}" for cause, n in s.resets["by_cause"].items())
    print(f"encoder {s.encoder_count}, motor {s.motor_speed_rad_s:.2f} rad/s, "
          f"resets {s.resets['count']}" + (f" ({causes})" if causes else ""))
    if s.serial_sent or s.serial_received:
        print(f"serial: sent {s.serial_sent!r}, received {s.serial_received!r}")
    if args.vcd:
        print(f"wrote {args.vcd}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
