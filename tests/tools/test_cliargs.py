"""The command-line tools' shared argument types, and the tools refusing bad numbers the way
a user sees it: argparse's one-line error naming the option, exit status 2, no traceback."""

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from tools.cliargs import (
    finite_float,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
)

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(("kind", "text", "value"), [
    (finite_float, "-2.5", -2.5), (positive_float, "1e-3", 1e-3), (nonnegative_float, "0", 0.0),
    (positive_int, "1", 1), (positive_int, "0x10", 16), (nonnegative_int, "0", 0),
])
def test_good_values_pass(kind, text, value):
    assert kind(text) == value


@pytest.mark.parametrize(("kind", "text", "problem"), [
    (finite_float, "abc", "is not a number"), (finite_float, "nan", "not a finite number"),
    (positive_float, "0", "must be > 0"), (positive_float, "-inf", "not a finite number"),
    (nonnegative_float, "-0.1", "must be >= 0"), (positive_int, "0", "must be >= 1"),
    (positive_int, "2.5", "is not an integer"), (nonnegative_int, "-1", "must be >= 0"),
])
def test_bad_values_name_the_value_and_the_problem(kind, text, problem):
    with pytest.raises(argparse.ArgumentTypeError, match=problem) as exc:
        kind(text)
    assert repr(text) in str(exc.value)


@pytest.mark.parametrize("cmd", [
    ["tools/bench_robot.py", "--seconds", "0"],
    ["tools/bench_robot.py", "--period-ms", "-10"],
    ["tools/bench_cpu.py", "--repeat", "0"],
    ["tools/bench_board.py", "--seconds", "-1"],
    ["bench/bench_links.py", "--sdo", "0"],
    ["bench/bench_servo_floor.py", "0"],
    ["bench/bench_can.py", "--board-seconds", "-1"],
    ["bench/bench_isa.py", "--poll-us", "0.0005"],
])
def test_a_tool_refuses_a_bad_number_in_one_line(cmd):
    r = subprocess.run([sys.executable, str(ROOT / cmd[0]), *cmd[1:]], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stdout == "", (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith(f"{Path(cmd[0]).name}: error: ") and cmd[-1] in last, last
