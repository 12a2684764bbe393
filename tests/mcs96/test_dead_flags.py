"""A pure run's fast path leaves out flag assignments that a later line of the run overwrites
before anything reads them, and nothing else (``codegen._live_flags_only``).  That the result
is exact for real code is test_blocks' differential test; these pin the rules themselves."""

from __future__ import annotations

from firmware_emu.mcs96.codegen import _live_flags_only


def test_a_flag_overwritten_before_any_read_is_left_out():
    lines = ["r = x + y", "C = r >> 16", "Z = not r", "r = x - y", "C = 1 if r >= 0 else 0",
             "Z = not r", "RW[p1] = r"]
    assert _live_flags_only(lines) == ["r = x + y", "r = x - y", "C = 1 if r >= 0 else 0",
                                       "Z = not r", "RW[p1] = r"]


def test_a_read_keeps_the_assignment_it_reads():
    lines = ["C = r >> 16", "r = x + y + C", "C = r >> 16"]
    assert _live_flags_only(lines) == lines
    # the right-hand side of an assignment is a read
    lines = ["V = ((x ^ r) & (y ^ r)) >> 15", "N = (r >> 15) ^ V", "V = 0", "N = 0"]
    assert _live_flags_only(lines) == ["V = 0", "N = 0"]


def test_every_flag_is_read_at_the_end_and_at_every_return():
    assert _live_flags_only(["Z = not r"]) == ["Z = not r"]
    lines = ["Z = not r", "if Z:", "    pc = p3", "    return NS1 + p4", "Z = 0"]
    assert _live_flags_only(lines) == lines


def test_a_conditional_line_reads_and_kills_nothing():
    # sticky Z and the VT latch keep what comes before them
    lines = ["Z = not r", "if r: Z = 0", "V = v1", "if V: VT = 1", "Z = 1", "V = 0", "VT = 0"]
    assert _live_flags_only(lines) == ["Z = not r", "if r: Z = 0", "V = v1", "if V: VT = 1",
                                       "Z = 1", "V = 0", "VT = 0"]
    # an assignment inside a branch may not happen: the one before it stays
    lines = ["V = 0", "if y == 0:", "    V = VT = 1", "else:", "    V = q", "V = 1"]
    assert _live_flags_only(lines) == ["V = 0", "if y == 0:", "    V = VT = 1", "else:",
                                       "    V = q", "V = 1"]


def test_multiple_targets_go_only_when_all_are_dead():
    lines = ["C = V = 0", "C = r >> 16"]
    assert _live_flags_only(lines) == lines  # V is still read at the end
    assert _live_flags_only(["C = V = 0", "C = 1", "V = 1"]) == ["C = 1", "V = 1"]
    # a target that is not a flag keeps the line
    assert _live_flags_only(["Z = t = 0", "Z = 1"]) == ["Z = t = 0", "Z = 1"]


def test_names_that_merely_contain_a_flag_letter_are_not_flags():
    lines = ["Z = not r", "x = CC[p1] + NS2 + VTX", "Z = 0"]
    assert _live_flags_only(lines) == ["x = CC[p1] + NS2 + VTX", "Z = 0"]
