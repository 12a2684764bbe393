"""The CAN link's configuration: the 82527 bit timing for the CiA 305 rates (can_link.py, into
board.inc), the DIP switches' rate on a running board, the board configs the firmware refuses,
the host wiring helper, and an idle CAN board staying skippable."""

from __future__ import annotations

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from bus.can_segment import CanSegment
from firmware_emu.board import JointBoard, load_board_config
from firmware_emu.board.i82527 import bit_time_ps
from firmware_emu.firmware import FirmwareBuildError, board_include, build_joint_firmware
from firmware_emu.firmware.can_link import (
    CIA305_KBIT,
    CanLinkError,
    bit_timing,
    bit_timing_table,
    cpu_interface,
    host_can_bus,
)
from firmware_emu.scheduler import Scheduler

from ..deep import fuzz_settings
from .can_harness import CanRobot, booted


@fuzz_settings(200, deadline=None)
@given(xtal=st.integers(4_000_000, 20_000_000), kbit=st.sampled_from(sorted(CIA305_KBIT.values())))
@example(xtal=4_145_625, kbit=125)  # 3 x 11 quanta: exactly 0.5 % fast
def test_a_bit_timing_is_legal_and_gives_its_rate_by_the_82527s_formula(xtal, kbit):
    t = bit_timing(xtal, kbit * 1000)
    if t is None:
        # then no prescaler and no quanta count make the rate within 0.5 %
        sclk = xtal / (2 if xtal > 10_000_000 else 1)
        assert all(abs(sclk / (b * q) - kbit * 1000) > 0.005 * kbit * 1000
                   for b in range(1, 65) for q in range(6, 26))
        return
    assert 0 <= t.brp <= 63 and 2 <= t.tseg1 <= 15 and 1 <= t.tseg2 <= 7
    assert 1 <= t.sjw <= min(4, t.tseg2 + 1)
    assert t.quanta == 3 + t.tseg1 + t.tseg2
    assert abs(t.bitrate - kbit * 1000) <= 0.005 * kbit * 1000
    # the chip model's bit time is that rate's, in whole ps (so at exactly 0.5 % off, as a
    # 4 145 625 Hz crystal makes 125 kbit/s, the rounding may take it a hair beyond)
    bit_ps = bit_time_ps(xtal, cpu_interface(xtal), t.btr0, t.btr1)
    assert abs(bit_ps - 1e12 / t.bitrate) <= 0.5
    assert 0.6 < t.sample_point <= 0.9


def test_the_16_mhz_crystal_makes_every_rate_exactly_at_87_5_percent_where_it_can():
    table = bit_timing_table(16_000_000)
    assert all(t is not None and t.bitrate == CIA305_KBIT[i] * 1000 for i, t in table.items())
    assert {i for i, t in table.items() if t.sample_point == 0.875} == {2, 3, 4, 6, 7, 8}
    # the CANopen table for this controller class at an 8 MHz controller clock
    assert [(table[i].btr0, table[i].btr1) for i in (0, 1, 2, 3, 4, 6, 7, 8)] == [
        (0x00, 0x14), (0x00, 0x16), (0x00, 0x1C), (0x01, 0x1C), (0x03, 0x1C), (0x09, 0x1C),
        (0x18, 0x1C), (0x31, 0x1C)]
    assert cpu_interface(16_000_000) == 0x60  # DSC (SCLK 8 MHz), DMC


@pytest.mark.parametrize("kbit", sorted(CIA305_KBIT.values()))
def test_a_board_runs_at_its_dip_switch_rate(kbit):
    r = CanRobot((1,), kbit=kbit)
    boot = r.quiet(0.02, limit=0.05)
    assert [(m.arbitration_id, bytes(m.data)) for m in boot] == [(0x701, b"\x00")]
    can = r.boards[0].can
    t = bit_timing(16_000_000, kbit * 1000)
    assert (can.regs[0x3F], can.regs[0x4F], can.regs[0x02]) == (t.btr0, t.btr1, 0x60)
    assert can.bitrate == kbit * 1000
    r.shutdown()


@pytest.mark.parametrize("index", [5, 9, 15])
def test_a_reserved_or_unknown_dip_index_gives_500_kbit(index):
    sched = Scheduler()
    seg = CanSegment(sched)
    cfg = load_board_config(overrides={"dip": {"links": ["can"]}})
    board = JointBoard(cfg, sched, can_segment=seg)
    board.dip.BITRATES_KBIT = {500: index}  # the switches set to an index off the table
    board.load_firmware(build_joint_firmware(cfg))
    sched.run_until(10_000_000_000)
    assert board.chip.peek8(build_joint_firmware(cfg).symbols["BITIDX"]) == index
    assert board.can.bitrate == 500_000


@pytest.mark.parametrize("over, words", [
    ({"can": {"present": False}}, "no 82527"),
    ({"can": {"int_pin": "HSI.1"}}, "HSI.0"),
    ({"can": {"xtal_hz": 20_000_000}, "dip": {"bitrate_kbit": 800}}, "bitrate_kbit = 800"),
])
def test_board_configs_the_can_link_cannot_serve_are_refused_by_name(over, words):
    dip = {"links": ["can"], **over.get("dip", {})}
    cfg = load_board_config(overrides={**over, "dip": dip})
    with pytest.raises(FirmwareBuildError, match=words):
        board_include(cfg)
    # without the CAN link the same board builds
    cfg = load_board_config(overrides={**over, "dip": {**dip, "links": ["isa"]}})
    assert "CAN_BT0_2" in board_include(cfg)


def test_host_can_bus_takes_the_boards_rate_and_refuses_what_it_cannot_wire():
    r = booted((1, 2), kbit=250)
    assert r.bus.bitrate == 250_000 and r.u(2, 0x1000) == 0x00020192
    with pytest.raises(CanLinkError, match="not on 'other'"):
        host_can_bus(r.boards, CanSegment(r.sched, name="other"))
    with pytest.raises(CanLinkError, match="no boards"):
        host_can_bus([])
    sched = Scheduler()
    isa = JointBoard(load_board_config(), sched)
    with pytest.raises(CanLinkError, match="does not serve the CAN link"):
        host_can_bus([isa])
    lone = JointBoard(load_board_config(overrides={"dip": {"links": ["can"]}}), r.sched)
    with pytest.raises(CanLinkError, match="segment"):
        host_can_bus([r.boards[0], lone])
    other = JointBoard(load_board_config(overrides={"dip": {"links": ["can"],
                                                            "bitrate_kbit": 500}}),
                       r.sched, can_segment=r.segment)
    with pytest.raises(CanLinkError, match="bitrate_kbit = 500"):
        host_can_bus([r.boards[0], other])
    none = JointBoard(load_board_config(overrides={"can": {"present": False}}), sched)
    with pytest.raises(CanLinkError, match="no 82527"):
        host_can_bus([none])
    r.shutdown()


def _cycle_run(skip: bool):
    r = booted(links=("can",))
    for b in r.boards:
        b.chip.cpu.skip_idle_loops = skip
    skipped0 = sum(b.chip.cpu.skipped_states for b in r.boards)
    total0 = sum(b.chip.cpu.states for b in r.boards)
    r.nmt(0x01)
    for k in range(5):
        r.sync()
        for node in (1, 2, 3):
            r.send(0x200 + node, bytes([6, 0]) + (100 * k).to_bytes(4, "little"))
        r.run(0.01)
    state = [(bytes(b.chip.peek8(a) for a in range(0x1A, 0x100)),
              bytes(b.chip.peek8(a) for a in range(0x100, 0x600)), b.chip.cpu.states,
              bytes(b.can.regs)) for b in r.boards]
    log = [(t, f.can_id, f.data) for t, f in r.log]
    skipped = sum(b.chip.cpu.skipped_states for b in r.boards) - skipped0
    total = sum(b.chip.cpu.states for b in r.boards) - total0
    r.shutdown()
    return state, log, skipped / total


def test_the_can_link_keeps_the_main_loop_skippable_with_the_same_result():
    on, log_on, share_on = _cycle_run(True)
    off, log_off, share_off = _cycle_run(False)
    assert log_on == log_off and on == off
    assert share_off == 0 and share_on > 0.6  # most of a SYNC cycle is idle, and skipped


def test_a_board_serving_isa_and_can_answers_a_can_request_on_both():
    r = booted((1,), links=("isa", "can"))
    mb = r.boards[0].mailbox
    while mb.host_status() & mb.HOST_RX_AVAIL:  # (the boot-up message on the ISA side)
        mb.host_read()
    assert r.u(1, 0x1000) == 0x00020192  # over CAN
    r.run(0.002)
    wire = bytearray()
    while mb.host_status() & mb.HOST_RX_AVAIL:
        wire.append(mb.host_read())
    # the same response in the mailbox framing: flag, COB-ID 581H with DLC 8, the data, CRC
    assert wire[:3] == bytes([0x7E, 0x81, 0x85]) and bytes(wire[3:11]) == bytes.fromhex(
        "4300100092010200")
    r.shutdown()
