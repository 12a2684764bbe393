"""A real client no one here wrote: the ``canopen`` library drives wheel node 1 of the robot
served live, over python-can's ``virtual`` interface, exactly as it would drive a real drive:
NMT, SDO reads by name through the EDS, the CiA 402 enable sequence by SDO, SYNC from the
library's own thread, target velocity by RPDO and position from TPDO1.

It runs with ``-m live`` (a few seconds of wall time per link): it is a wall-clock test, and on
a loaded machine the emulation falls behind the library's 10 ms threads.  The frames that pile
up meanwhile enter spaced as the library sent them (firmware_emu.live); they used to enter in
one burst and overwrite the 82527's RPDO object, which the firmware rightly reports as a link
overrun (EMCY 8110H).  Still, the default run must not depend on the machine's load."""

import threading
import time

import can
import canopen
import pytest

from firmware_emu.robot import EmulatedRobot

EDS = "bus/joint.eds"
VELOCITY = 20_000  # counts/s, well inside what the wheel drive makes


@pytest.mark.live
@pytest.mark.parametrize("link", ["can", "isa", "serial"])
def test_the_canopen_library_drives_a_wheel(link):
    channel = f"canopen-{link}-{threading.get_ident()}"
    robot = EmulatedRobot(links=[link], stepper_unit=False)
    network = canopen.Network()
    network.connect(interface="virtual", channel=channel)  # before the boards boot
    node = network.add_node(1, EDS)
    # (the library's 0.3 s SDO time-out is wall time: a machine busy elsewhere can slow the
    # emulation that much, which live mode reports as lag; the drive's answers are not late)
    node.sdo.RESPONSE_TIMEOUT = 2.0
    server = robot.serve(link, interface="virtual", channel=channel, start=False,
                         gil_switch_interval_s=0.0005)
    try:
        server.start(wait=False)  # power on: the library waits for the boot-up itself
        node.nmt.wait_for_bootup(5.0)
        node.nmt.state = "OPERATIONAL"
        node.nmt.wait_for_heartbeat(1.0)
        assert node.nmt.state == "OPERATIONAL"

        od = node.object_dictionary
        assert node.sdo["Device type"].raw == od["Device type"].default == 0x00020192
        identity = node.sdo["Identity object"]
        assert identity["Vendor-ID"].raw == od[0x1018][1].default
        assert identity["Serial number"].raw == 0x19930001
        assert node.sdo["Manufacturer device name"].raw == od[0x1008].default

        # no command time-out: the library's RPDO thread runs on wall time, and on a loaded
        # machine (CI's other test worker) its 10 ms can stretch past the 50 ms default
        node.sdo[0x2007].raw = 0
        # the CiA 402 power state machine by SDO: shutdown, switch on, enable operation
        for controlword, state in ((0x06, 0x21), (0x07, 0x23), (0x0F, 0x27)):
            node.sdo["Controlword"].raw = controlword
            assert node.sdo["Statusword"].raw & 0x6F == state, hex(controlword)

        node.tpdo.read(from_od=True)
        node.rpdo.read(from_od=True)
        network.sync.start(0.01)
        node.rpdo[1]["Controlword"].raw = 0x0F
        node.rpdo[1]["Target velocity"].raw = VELOCITY
        node.rpdo[1].start(0.01)

        tpdo = node.tpdo[1]
        samples = []

        def sample():
            assert tpdo.wait_for_reception(1.0) is not None, "no TPDO1"
            samples.append((tpdo.timestamp, tpdo["Position actual value"].raw,
                            tpdo["Statusword"].raw))

        sample()
        time.sleep(0.3)  # the velocity ramp and the loop settle
        sample()
        time.sleep(0.5)
        sample()
        (_, p0, _), (t1, p1, s1), (t2, p2, s2) = samples
        assert s1 & 0x6F == s2 & 0x6F == 0x27, (  # still Operation enabled
            f"statusword {s1:04X}h, {s2:04X}h; error code {node.sdo[0x603F].raw:04X}h, lag "
            f"{server.stats.max_lag_s * 1e3:.0f} ms, {server.stats.spaced_in} frames spaced")
        assert p1 > p0
        rate = (p2 - p1) / (t2 - t1)  # timestamps: the boards' emulated send times
        assert rate == pytest.approx(VELOCITY, rel=0.05)
        stats = server.stats
        assert stats.frames_in > 50 and stats.frames_out > 50 and stats.rejected_in == 0
    finally:
        network.sync.stop()
        for pdo in node.rpdo.values():
            pdo.stop()
        network.disconnect()
        server.stop()
        robot.shutdown()


def test_a_client_frame_the_link_cannot_carry_is_rejected_and_counted():
    robot = EmulatedRobot(links=["can"], stepper_unit=False)
    bus = can.Bus(interface="virtual", channel="reject-test")
    try:
        with robot.serve("can", channel="reject-test") as server:
            bus.send(can.Message(arbitration_id=0x601, is_fd=True, data=bytes(12)))
            deadline = time.monotonic() + 2
            while server.stats.rejected_in == 0 and time.monotonic() < deadline:
                time.sleep(0.01)
        assert server.stats.rejected_in == 1 and server.stats.frames_in == 0
    finally:
        bus.shutdown()
        robot.shutdown()
