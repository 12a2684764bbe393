"""The three serial lines behind one router (``EmulatedRobot.bus("serial")``) wake the host at
the instant a frame arrives, not at the next 50 us poll step; the scheduler's lookahead keeps
that exact: no board has run so far past the instant that the host's answer reaches it late
(a byte needs 9.5 bit times to reach the receiver, the lookahead is 9)."""

from __future__ import annotations

import can
import pytest

from bus.router import NodeRouterBus
from firmware_emu import robot_bench
from firmware_emu.robot import JOINT_NODES, EmulatedRobot
from tests.robot.test_emulated_clock import _SilentLink  # a link that can only be polled

UPLOAD_1000 = bytes([0x40, 0x00, 0x10, 0, 0, 0, 0, 0])


@pytest.fixture(scope="module")
def robot():
    return EmulatedRobot(links=["serial"], stepper_unit=False)


def test_frames_come_back_at_their_arrival_and_no_board_is_too_far_past_it(robot):
    bus = robot.bus("serial")
    assert bus.wake_on_arrival
    sched = robot.scheduler
    bit_ps = min(robot.bus("serial", n).bit_time_ps for n in JOINT_NODES)
    assert sched.max_slice_ps == int(9 * bit_ps)
    booted = set()
    while booted != set(JOINT_NODES):  # the boot-up messages
        msg = bus.recv(0.1)
        assert msg is not None, f"boot-up seen from {sorted(booted)} only"
        if msg.arbitration_id - 0x700 in JOINT_NODES:
            booted.add(msg.arbitration_id - 0x700)
    answered = 0
    for round_ in range(4):
        for node in JOINT_NODES:
            # each request goes out the instant the previous answer came in, to another board
            bus.send(can.Message(arbitration_id=0x600 + node, data=UPLOAD_1000,
                                 is_extended_id=False))
            while True:
                msg = bus.recv(0.05)
                assert msg is not None, f"round {round_}: node {node} did not answer"
                now = sched.now
                assert round(msg.timestamp * 1e12) == now  # woken at the arrival itself
                ahead = max(b.chip.now_ps() for b in robot.boards.values()) - now
                assert ahead < 9.5 * bit_ps, (node, ahead)
                if msg.arbitration_id == 0x580 + node:
                    answered += 1
                    break
    assert answered == 12


def test_the_robot_bench_without_host_gains_runs_on_the_serial_lines():
    """Requests sent the instant an answer arrives, to the next board: without the lookahead
    the third board had already run past the first byte of its request (its receiver overran
    and the request was lost: "node 3: no SDO answer")."""
    res = robot_bench.run(seconds=0.05, link="serial")
    assert res.tpdos >= 6 * (res.cycles - 1) > 0


def test_one_line_alone_sets_the_lookahead_too():
    """A line's own recv also returns at the arrival, and its host may answer on another
    line: the lookahead comes with the first line made, not only with the router."""
    robot = EmulatedRobot(links=["serial"], stepper_unit=False)
    assert robot.scheduler.max_slice_ps is None
    line = robot.bus("serial", 2)
    assert robot.scheduler.max_slice_ps == int(9 * line.bit_time_ps)


def test_waking_needs_links_that_can_wake(robot):
    with pytest.raises(ValueError, match="node 2 .*cannot wake the clock"):
        NodeRouterBus({1: robot.bus("serial", 1), 2: _SilentLink()}, robot.clock,
                      wake_on_arrival=True)
    # polling works with any link
    assert not NodeRouterBus({2: _SilentLink()}, robot.clock).wake_on_arrival
