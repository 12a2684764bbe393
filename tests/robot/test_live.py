"""Live mode (firmware_emu.live): the robot served paced to the wall clock, bridged to a
python-can ``virtual`` channel or to a pty per board; its bookkeeping, its refusals, its clean
stop, and an error of the serving thread reported, never lost."""

import gc
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import can
import pytest

from firmware_emu.errors import EmulationError
from firmware_emu.live import LiveError, LiveServer
from firmware_emu.robot import EmulatedRobot
from firmware_emu.scheduler import PS_PER_S

ROOT = Path(__file__).resolve().parents[2]


def sdo_upload(bus, node, index, timeout=1.0):
    bus.send(can.Message(arbitration_id=0x600 + node, is_extended_id=False,
                         data=[0x40, index & 0xFF, index >> 8, 0, 0, 0, 0, 0]))
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        m = bus.recv(0.05)
        if m is not None:
            seen.append(m)
            if m.arbitration_id == 0x580 + node:
                return bytes(m.data), seen
    raise AssertionError(f"no SDO answer from node {node}")


@pytest.fixture(scope="module")
def can_robot():
    robot = EmulatedRobot(links=["can"], stepper_unit=False)
    yield robot
    robot.shutdown()


def test_a_virtual_client_gets_boot_up_heartbeats_and_sdo_answers(can_robot):
    robot = can_robot
    bus = can.Bus(interface="virtual", channel="live-basic")
    try:
        wall0 = time.time()
        with robot.serve("can", channel="live-basic", gil_switch_interval_s=0.0005) as server:
            assert server.running
            with pytest.raises(EmulationError, match="served live"):
                robot.run_for(0.01)
            answer, seen = sdo_upload(bus, 2, 0x1000)
            assert answer == bytes([0x43, 0x00, 0x10, 0, 0x92, 0x01, 0x02, 0x00])
            deadline = time.monotonic() + 1.5
            while time.monotonic() < deadline:
                m = bus.recv(0.05)
                if m is not None:
                    seen.append(m)
            # emulated time is served, never ahead of the wall clock
            now_s = server.call(lambda: robot.scheduler.now) / PS_PER_S
            assert now_s <= time.time() - wall0
            assert server.call(lambda: robot.boards[2].config.dip.node_id) == 2
        assert not server.running
        stopped_at = robot.scheduler.now
        time.sleep(0.05)
        assert robot.scheduler.now == stopped_at  # stopped: the emulation stands still
        robot.run_for(0.001)  # and belongs to the caller again
    finally:
        bus.shutdown()
    boot = [m for m in seen if m.arbitration_id == 0x701 and bytes(m.data) == b"\0"]
    beats = [m.timestamp for m in seen if m.arbitration_id == 0x701 and m.data[0] == 0x7F]
    assert len(boot) == 1 and len(beats) >= 10
    # timestamps are the emulated delivery times on the wall clock: the gaps are emulated
    gaps = [b - a for a, b in zip(beats, beats[1:], strict=False)]
    assert all(g == pytest.approx(0.100, abs=0.0015) for g in gaps), gaps
    assert wall0 - 0.5 < boot[0].timestamp < beats[0] < time.time()
    stats = server.stats
    assert stats.frames_in == len(server.inbound_log) == 1
    assert stats.frames_out >= len(seen) and stats.rejected_in == stats.send_errors == 0
    t_in, msg_in = server.inbound_log[0]
    assert msg_in.arbitration_id == 0x602 and 0 < t_in <= stopped_at


SYNC = can.Message(arbitration_id=0x080, is_extended_id=False)


def _stalled_session(robot, channel: str, client_gaps_s: list[float], until) -> LiveServer:
    """Serve ``robot``, hold the serving thread (in a call) while a client sends SYNCs
    ``client_gaps_s`` apart, let it go, wait (at most 2 s) until ``until(server, bus)``; the
    stopped server."""
    server = robot.serve("can", channel=channel, gil_switch_interval_s=0.0005)
    bus = can.Bus(interface="virtual", channel=channel)
    release = threading.Event()
    held = threading.Thread(target=server.call, args=(lambda: release.wait(5),))
    try:
        held.start()
        time.sleep(0.02)  # (the serving thread is in the call now)
        bus.send(SYNC)
        for gap in client_gaps_s:
            time.sleep(gap)
            bus.send(SYNC)
        release.set()
        held.join(5)
        deadline = time.monotonic() + 2
        while not until(server, bus) and time.monotonic() < deadline:
            time.sleep(0.005)
    finally:
        release.set()
        bus.shutdown()
        server.stop()
    return server


def test_frames_taken_together_after_a_stall_enter_spaced_as_the_client_sent_them(can_robot):
    """The serving thread stalls (here: held in a call) while the client sends three SYNCs
    20 ms apart; it then takes them together, and they enter the CAN link 20 ms apart (their
    timestamps' gaps, exactly), not in one burst -- and a frame after the backlog enters at
    once."""
    after = []

    def until(server, bus):
        if len(server.inbound_log) >= 3 and not after:
            time.sleep(0.05)
            bus.send(SYNC)  # no backlog now
            after.append(1)
        return len(server.inbound_log) >= 4

    server = _stalled_session(can_robot, "live-spacing", [0.02, 0.02], until)
    log = server.inbound_log
    assert [m.arbitration_id for _, m in log] == [0x080] * 4
    entered = [t / PS_PER_S for t, _ in log]
    sent = [m.timestamp for _, m in log]
    for k in (1, 2):
        assert sent[k] - sent[k - 1] > 0.015
        assert entered[k] - entered[k - 1] == pytest.approx(sent[k] - sent[k - 1], abs=1e-6)
    assert server.stats.spaced_in == 2 and server.stats.left_in == 0


def test_a_frame_still_held_back_when_the_server_stops_is_counted(can_robot):
    # the second SYNC is due 0.4 s of emulated time after the first; the server stops first
    server = _stalled_session(can_robot, "live-left", [0.4], lambda srv, bus: srv.inbound_log)
    stats = server.stats
    assert len(server.inbound_log) == 1 and stats.left_in == 1 and stats.spaced_in == 1


@pytest.mark.parametrize("freeze", [True, False])
def test_the_heap_is_frozen_while_serving_and_thawed_at_stop(can_robot, freeze):
    assert gc.get_freeze_count() == 0
    server = can_robot.serve("can", channel="live-gc", gc_freeze=freeze)
    try:
        frozen = gc.get_freeze_count()
    finally:
        server.stop()
    # the robot's objects are frozen (no full collection walks them while serving), or not
    assert (frozen > 10_000) if freeze else (frozen == 0)
    assert gc.get_freeze_count() == 0


def test_an_error_in_the_serving_thread_is_raised_by_stop(can_robot):
    server = can_robot.serve("can", channel="live-error", start=False, warmup_s=0)

    def broken(msg, timeout=None):
        raise RuntimeError("adapter on fire")

    bus = can.Bus(interface="virtual", channel="live-error")
    try:
        server.start()
        server._host.send = broken
        bus.send(can.Message(arbitration_id=0x601, is_extended_id=False, data=bytes(8)))
        deadline = time.monotonic() + 2
        while server.running and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not server.running
        with pytest.raises(LiveError, match="RuntimeError: adapter on fire"):
            server.stop()
    finally:
        del server._host.send
        bus.shutdown()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"link": "ethernet"}, "link 'ethernet' must be one of"),
    ({"link": "isa"}, "the boards do not serve it"),
    ({"link": "can", "pty": True, "interface": None}, "pty=True is the serial link's"),
    ({"link": "can", "interface": None}, "nothing to serve to"),
    ({"link": "can", "timestamps": "local"}, "timestamps 'local'"),
    ({"link": "can", "max_step_s": 0}, "max_step_s 0 must be"),
    ({"link": "can", "interface": "no-such-interface"}, "cannot open python-can interface"),
])
def test_bad_options_are_clear_errors(can_robot, kwargs, match):
    with pytest.raises(LiveError, match=match):
        can_robot.serve(**kwargs)
    assert can_robot._live is None


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a POSIX pty")
def test_serial_ptys_answer_a_python_can_client_in_another_process():
    robot = EmulatedRobot(links=["serial"], stepper_unit=False)
    try:
        with robot.serve("serial", interface=None, pty=True) as server:
            assert sorted(server.ptys) == [1, 2, 3]
            client = (
                "import sys, time, can\n"
                "bus = can.Bus(interface='serial', channel=sys.argv[1], timeout=0.05)\n"
                "deadline = time.monotonic() + 10\n"
                "while time.monotonic() < deadline:\n"
                "    bus.send(can.Message(arbitration_id=0x602, is_extended_id=False,\n"
                "                         data=[0x40, 0x18, 0x10, 4, 0, 0, 0, 0]))\n"
                "    end = time.monotonic() + 0.2\n"
                "    while time.monotonic() < end:\n"
                "        m = bus.recv(0.05)\n"
                "        if m is not None and m.arbitration_id == 0x582:\n"
                "            print(bytes(m.data).hex()); bus.shutdown(); sys.exit(0)\n"
                "sys.exit('no answer')\n")
            out = subprocess.run([sys.executable, "-c", client, server.ptys[2]], cwd=ROOT,
                                 capture_output=True, text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        # 0x1018.4, the serial number of node 2
        assert out.stdout.strip() == bytes([0x43, 0x18, 0x10, 4, 0x02, 0, 0x93, 0x19]).hex()
    finally:
        robot.shutdown()


# (under the live marker: in one CI run under load the CAN replay differed from the live
# session at its 25th frame -- not yet explained, see the issue 9 closing note)
@pytest.mark.live
@pytest.mark.parametrize("link", ["can", "serial"])
def test_a_live_session_replayed_in_co_simulation_gives_the_same_frames(link):
    from firmware_emu.live import replay

    robot = EmulatedRobot(links=[link], stepper_unit=False)
    channel = f"live-replay-{link}"
    bus = can.Bus(interface="virtual", channel=channel)
    seen = []
    try:
        with robot.serve(link, channel=channel, timestamps="emulated") as server:
            bus.send(can.Message(arbitration_id=0, data=[0x01, 0], is_extended_id=False))
            for node in (1, 2, 3, 1):
                _, got = sdo_upload(bus, node, 0x1018)
                seen += got
                bus.send(can.Message(arbitration_id=0x80, is_extended_id=False))  # SYNC
                time.sleep(0.02)
            end_ps = server.call(lambda: robot.scheduler.now)
        while (m := bus.recv(0.05)) is not None:
            seen.append(m)
    finally:
        bus.shutdown()
        robot.shutdown()
    assert len(server.inbound_log) == 9
    again = EmulatedRobot(links=[link], stepper_unit=False)
    replayed = replay(again, link, server.inbound_log, end_ps)
    again.shutdown()

    def key(m):
        return (m.timestamp, m.arbitration_id, bytes(m.data))

    live = [key(m) for m in seen if m.timestamp * PS_PER_S <= end_ps]
    assert len(live) > 20 and {m[1] for m in live} >= {0x181, 0x182, 0x183, 0x581}
    assert [key(m) for m in replayed] == live
