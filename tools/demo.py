#!/usr/bin/env python3
"""Assemble an ASM-96 program, run it on the 8X9XBH core and print a trace and the states used.

Default: examples/demo.a96 (a PD step, a [reg]+ table copy and a divide), run until it reaches
its idle loop.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from firmware_emu.asm import AsmError, assemble_file  # noqa: E402
from firmware_emu.errors import EmulationError  # noqa: E402
from firmware_emu.mcs96 import Cpu  # noqa: E402
from firmware_emu.mcs96.trace import trace  # noqa: E402
from tools.cliargs import positive_int  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("source", nargs="?", default=str(ROOT / "examples" / "demo.a96"))
    ap.add_argument("--start", default="START", help="entry label (default START)")
    ap.add_argument("--stop", default="IDLE", help="label at which to stop (default IDLE)")
    ap.add_argument("--max-steps", type=positive_int, default=200)
    args = ap.parse_args(argv)
    try:
        program = assemble_file(args.source)
        cpu = Cpu()
        program.load_into(cpu)
        cpu.pc = program.symbols.get(args.start.upper(), cpu.pc)
        stop = program.symbols.get(args.stop.upper())
        print(f"{Path(args.source).name}: {sum(len(b) for _, b in program.image)} bytes; "
              f"running from {cpu.pc:04X}H")
        steps = 0
        for step in trace(cpu, args.max_steps, stop_pc=stop):
            print(step.format())
            steps += 1
    except (AsmError, EmulationError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    us = cpu.states * 0.25
    print(f"{steps} instructions, {cpu.states} states = {us:.2f} us at 12 MHz "
          f"(1 state = 3 XTAL periods)")
    regs = " ".join(f"{name}={cpu.read16(program.symbols[name]):04X}H"
                    for name in ("ERR", "ACC", "TMP") if name in program.symbols)
    if regs:
        print(regs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
