"""tools/bench_cost.py: reading valgrind's output, the per-emulated-second figure, and the
clear errors (the measurement itself needs valgrind and minutes: it is a benchmark, not a
test)."""

from __future__ import annotations

import pytest

from tools import bench_cost
from tools.bench_cost import CostError, parse_run, per_emulated_second

OUTPUT = """==123== Cachegrind, a high-precision tracing profiler
BENCH 0a55c3d5ce37b21d 2.1000000000000014
==123==
==123== I   refs:      14,297,541,815
"""


def test_a_run_is_its_instruction_count_digest_and_emulated_time():
    assert parse_run(OUTPUT) == (14_297_541_815, "0a55c3d5ce37b21d", pytest.approx(2.1))


@pytest.mark.parametrize("text", ["", OUTPUT.replace("I   refs", "D   refs"),
                                  OUTPUT.replace("BENCH", "bench"), OUTPUT + OUTPUT])
def test_output_it_cannot_read_is_an_error_that_shows_the_end(text):
    with pytest.raises(CostError, match="cannot read the run's output"):
        parse_run(text)


def test_the_start_up_cancels_out():
    startup, rate = 6_000_000_000, 3_500_000_000
    short = (startup + int(rate * 0.1), "a", 0.1)
    long = (startup + int(rate * 1.1), "b", 1.1)
    assert per_emulated_second(short, long) == pytest.approx(rate)
    with pytest.raises(CostError, match="not longer"):
        per_emulated_second(long, short)


def test_no_valgrind_is_one_clear_line_and_exit_2(monkeypatch, capsys):
    monkeypatch.setattr(bench_cost.shutil, "which", lambda name: None)
    assert bench_cost.main(["--link", "can"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("bench_cost: valgrind is not on the PATH")
    assert len(err.strip().splitlines()) == 1


def test_a_bad_duration_is_argparse_s_error(capsys):
    with pytest.raises(SystemExit) as exc:
        bench_cost.main(["--seconds", "0"])
    assert exc.value.code == 2
    assert "--seconds" in capsys.readouterr().err
