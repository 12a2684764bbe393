"""What the robot bench costs in host machine instructions per emulated second: a figure that
does not move with the machine's load, for comparing two versions of the emulator.

Wall-clock and CPU-second figures on the 2-core development machine vary by up to +-30 % from
run to run (a shared virtual machine), so a change worth 1-5 % cannot be seen in them.  This
runs ``firmware_emu.robot_bench.run`` (the robot bench of ``tools/bench_robot.py``: three
boards, the 10 ms SYNC + RPDO + TPDO cycle) under valgrind's cachegrind, once for ``--warm``
emulated seconds and once for ``--warm`` + ``--seconds``, and prints the difference of the two
instruction counts per emulated second: the start-up (imports, assembly, code generation) and
the boot-up cancel out.  Each run also prints the bench's final state digest, so an exact
optimisation shows the same digests with fewer instructions.  The count still varies by about
0.2 % of a run's total between two runs of the same build (allocation addresses): about 1 % of
the figure with ``--seconds 1``, 0.3 % with ``--seconds 3``.

Needs valgrind on the PATH (not a Python package: ``apt install valgrind``); each run takes
about 25-60 s on the development machine (valgrind runs the interpreter 20-40x slower).

Run:  .venv/bin/python tools/bench_cost.py [--link isa|can|serial|all] [--seconds S] [--warm S]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tools.cliargs import positive_float  # noqa: E402

LINKS = ("isa", "can", "serial")

#: The bench run inside valgrind: prints its digest and emulated seconds on one line.
_CHILD = ("from firmware_emu import robot_bench; "
          "r = robot_bench.run(seconds={seconds!r}, link={link!r}); "
          "print('BENCH', r.digest[:16], repr(r.emulated_s))")

_IREFS = re.compile(r"^==\d+==\s+I\s+refs:\s+([\d,]+)\s*$", re.MULTILINE)
_BENCH = re.compile(r"^BENCH (\S+) (\S+)$", re.MULTILINE)


class CostError(Exception):
    """A measurement that could not be made (no valgrind, a failing run, unreadable output)."""


def _tail(output: str) -> str:
    return "\n".join(output.strip().splitlines()[-5:])


def parse_run(output: str) -> tuple[int, str, float]:
    """(instructions, digest, emulated seconds) from the output of one valgrind run."""
    irefs = _IREFS.findall(output)
    bench = _BENCH.findall(output)
    if len(irefs) != 1 or len(bench) != 1:
        raise CostError(f"cannot read the run's output (expected one 'I refs' line and one "
                        f"BENCH line); its end:\n{_tail(output)}")
    digest, emulated = bench[0]
    return int(irefs[0].replace(",", "")), digest, float(emulated)


def run_once(link: str, seconds: float, python: str = sys.executable) -> tuple[int, str, float]:
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        raise CostError("valgrind is not on the PATH (it is not a Python package: install it "
                        "with the system's package manager, e.g. apt install valgrind)")
    cmd = [valgrind, "--tool=cachegrind", "--cache-sim=no", "--cachegrind-out-file=/dev/null",
           python, "-c", _CHILD.format(seconds=seconds, link=link)]
    env = {**os.environ, "PYTHONHASHSEED": "0"}  # the same dict and set orders every run
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False, env=env)
    output = proc.stdout + proc.stderr
    if proc.returncode != 0:
        raise CostError(f"the {link} bench run under valgrind failed (exit {proc.returncode}):"
                        f"\n{_tail(output)}")
    return parse_run(output)


def per_emulated_second(short: tuple[int, str, float], long: tuple[int, str, float]) -> float:
    """Instructions per emulated second between a short and a long run of the same bench."""
    span = long[2] - short[2]
    if not span > 0:
        raise CostError(f"the long run ({long[2]} s) is not longer than the short one "
                        f"({short[2]} s)")
    return (long[0] - short[0]) / span


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--link", choices=(*LINKS, "all"), default="isa")
    ap.add_argument("--seconds", type=positive_float, default=2.0,
                    help="emulated seconds measured (default 2)")
    ap.add_argument("--warm", type=positive_float, default=0.1,
                    help="emulated seconds of the short run whose cost is subtracted "
                         "(default 0.1)")
    args = ap.parse_args(argv)
    links = LINKS if args.link == "all" else (args.link,)
    print("host instructions per emulated second (cachegrind), robot bench, 10 ms cycle")
    print(f"{'link':6s} {'G instr / emulated s':>21s}  {'start-up G':>10s}  digests (short, long)")
    try:
        for link in links:
            short = run_once(link, args.warm)
            long = run_once(link, args.warm + args.seconds)
            rate = per_emulated_second(short, long)
            startup = short[0] - rate * short[2]
            print(f"{link:6s} {rate / 1e9:21.3f}  {startup / 1e9:10.2f}  {short[1]} {long[1]}")
    except CostError as exc:
        print(f"bench_cost: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
