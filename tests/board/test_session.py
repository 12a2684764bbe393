"""The stand-alone board session behind tools/run_board.py."""

import subprocess
import sys
from pathlib import Path

from firmware_emu.board import bench
from firmware_emu.board.session import BoardSession

ROOT = Path(__file__).resolve().parents[2]

ECHO = """
$INCLUDE(8x9xbh.inc)
        CSEG    AT 2080H
START:  LDB     BAUD_RATE, #13H
        LDB     BAUD_RATE, #80H
        LDB     SP_CON, #SP_MODE1 OR (1 SHL SP_CON_REN)
        LDB     SBUF, #'a'
LOOP:   JBC     SP_STAT, SP_STAT_RI, LOOP
        LDB     30H, SBUF
        INCB    30H
        STB     30H, SBUF
        SJMP    LOOP
"""


def test_session_with_loop_url_and_vcd(tmp_path):
    session = BoardSession(ECHO, url="loop://", vcd=tmp_path / "t.vcd")
    summary = session.run(0.01)
    session.close()
    assert summary.serial_sent[:4] == b"abcd"
    assert summary.serial_received[:3] == b"abc"
    assert summary.states >= 40_000
    assert summary.states // 45 < summary.instructions < summary.states // 4
    assert (tmp_path / "t.vcd").read_text().startswith("$timescale 1ps $end")


def test_realtime_pacing_sleeps_until_the_clock_catches_up():
    now = [100.0]  # a fake wall clock that only sleeping advances
    sleeps = []

    def sleep(seconds):
        sleeps.append(seconds)
        now[0] += seconds

    session = BoardSession(bench.FIRMWARE)
    summary = session.run(0.05, realtime=True, slice_s=0.01, clock=lambda: now[0], sleep=sleep)
    session.close()
    assert len(sleeps) == 5 and all(abs(s - 0.01) < 1e-9 for s in sleeps)
    assert abs(summary.wall_s - 0.05) < 1e-9


def test_tool_reports_errors_without_a_traceback(tmp_path):
    bad = tmp_path / "bad.a96"
    bad.write_text("        FROB 1\n")
    result = subprocess.run([sys.executable, str(ROOT / "tools" / "run_board.py"), str(bad)],
                            capture_output=True, text=True)
    assert result.returncode == 1
    assert "bad.a96:1:9: error:" in result.stderr
    assert "Traceback" not in result.stderr
