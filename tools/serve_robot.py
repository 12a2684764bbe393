#!/usr/bin/env python3
"""Serve the emulated robot live: paced to the wall clock, its boards reached over a python-can
bus (--interface/--channel) or, on the serial link, over a pty per board (--pty).

    tools/serve_robot.py --link can --interface socketcan --channel vcan0   # then: candump vcan0
    tools/serve_robot.py --link serial --pty        # prints /dev/pts/N for each node
    tools/serve_robot.py --link isa --channel robot --duration 10   # virtual: in-process only

The ``virtual`` interface only reaches clients in the same process (for those, call
``EmulatedRobot().serve(...)`` from Python); another process needs socketcan, a pty, or any
python-can interface both sides can open.  Ctrl-C (or --duration) stops it and prints what was
served.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from firmware_emu.errors import EmulationError  # noqa: E402
from firmware_emu.robot import EmulatedRobot  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--link", default="can", choices=("isa", "can", "serial"),
                    help="the boards' link the client reaches (default can)")
    ap.add_argument("--interface", default=None,
                    help="python-can interface to bridge to (default virtual; none with --pty)")
    ap.add_argument("--channel", default="robot", help="its channel (default robot)")
    ap.add_argument("--pty", action="store_true",
                    help="serial link: one pseudo-terminal per board (python-can serial framing)")
    ap.add_argument("--duration", type=float, default=None,
                    help="wall seconds to serve (default: until Ctrl-C)")
    ap.add_argument("--config", default=None, help="a robot TOML of your own")
    ap.add_argument("--timestamps", default="wall", choices=("wall", "emulated"),
                    help="frame timestamps: wall clock (default) or emulated seconds")
    args = ap.parse_args(argv)
    if args.duration is not None and not args.duration > 0:
        ap.error(f"--duration {args.duration}: must be a number of seconds > 0")
    if args.pty and args.link != "serial":
        ap.error("--pty: the ptys are the serial link's (give --link serial)")
    if args.pty and args.interface is not None:
        ap.error("--pty and --interface: choose one (the ptys carry the serial lines)")
    interface = None if args.pty else (args.interface or "virtual")
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        robot = EmulatedRobot(args.config, links=[args.link])
        server = robot.serve(args.link, interface, args.channel, pty=args.pty,
                             timestamps=args.timestamps)
    except EmulationError as exc:
        print(f"serve_robot: {exc}", file=sys.stderr)
        return 2
    if args.pty:
        for node, name in server.ptys.items():
            print(f"node {node}: can.Bus(interface='serial', channel='{name}')")
    else:
        print(f"nodes {sorted(robot.boards)} on the {args.link} link: "
              f"can.Bus(interface='{interface}', channel='{args.channel}')")
    sys.stdout.flush()
    try:
        end = None if args.duration is None else time.monotonic() + args.duration
        while server.running and (end is None or time.monotonic() < end):
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
    try:
        stats = server.stop()
    except EmulationError as exc:
        print(f"serve_robot: {exc}", file=sys.stderr)
        return 1
    finally:
        robot.shutdown()
    print(f"served {stats.emulated_s:.3f} emulated s in {stats.wall_s:.3f} wall s; frames in "
          f"{stats.frames_in}, out {stats.frames_out}, rejected {stats.rejected_in}; largest "
          f"lag behind the wall clock {stats.max_lag_s * 1e3:.0f} ms"
          + (f" ({stats.lag_warnings} times over {server.lag_warn_s * 1e3:.0f} ms)"
             if stats.lag_warnings else "")
          + (f"; {stats.spaced_in} client frames entered later, spaced as sent"
             if stats.spaced_in else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
