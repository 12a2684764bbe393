"""Fuzz (issue 8 §5, issue 9 §4): random byte streams into a board's mailbox and serial line,
random frames at a node over every link.  The emulator never raises, the node still answers
an SDO request afterwards, and no object changes except through a valid frame.

"Valid frame" is decided by the host's own decoders (``bus.framing.FrameDecoder``,
``bus.serial_framing.SerialFrameDecoder``), which follow PROTOCOL.md: an example whose noise
happens to contain a well-formed frame that may change the node (NMT, an SDO download, an
RPDO) is not used.  The object dictionary is compared through the board's memory (every
writable object at its RAM address, from the assembled object table), and the node's NMT and
CiA 402 state, error register, fault flags and controlword with it.

The robot is shared by the examples of one test: noise may leave a parser mid-frame or
hunting, and what comes after must still work (the SDO request that ends every example).
"""

from __future__ import annotations

import can
import pytest
from hypothesis import HealthCheck, Phase, assume, event, example, given
from hypothesis import strategies as st

from bus import framing
from bus.serial_framing import SerialFrameDecoder, encode_frame
from firmware_emu.firmware import build_joint_firmware
from firmware_emu.robot import EmulatedRobot
from tests.firmware.test_od_agrees_with_eds import firmware_table

from ..deep import fuzz_settings
from .client import Client
from .test_cia402 import FAULT, state_of

NODE = 1
#: objects that change by themselves (worst-case figures kept by the tick)
VOLATILE = {(0x2010, 0), (0x2016, 0)}
STATE = ("DS", "NMTST", "ERRREG", "FAULTS", "FAULTS+1", "CW", "CW+1")
# (no "explain" phase: its tracing makes a failing example of the emulator ~100x slower)
FUZZ = fuzz_settings(100, deadline=None,
                phases=(Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink),
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def _ram_objects():
    entries, sym = firmware_table()
    cells = {key: (e["addr"], e["size"]) for key, e in entries.items()
             if e["writable"] and e["size"] and e["addr"] < 0x2000 and key not in VOLATILE}
    state = {}
    for name in STATE:
        base, _, off = name.partition("+")
        state[name] = sym[base] + int(off or 0)
    return cells, state


CELLS, STATE_ADDR = _ram_objects()


def snapshot(board) -> dict:
    peek = board.chip.peek8
    snap = {key: bytes(peek(a + i) for i in range(n)) for key, (a, n) in CELLS.items()}
    snap.update({name: peek(a) for name, a in STATE_ADDR.items()})
    return snap


def changes_node(cob: int, data: bytes, rtr: bool = False) -> bool:
    """Could this well-formed frame legitimately change node NODE?"""
    if rtr:
        return False
    if cob == 0x000:
        return True  # NMT (any command, any length: be generous)
    if cob == 0x600 + NODE:
        return bool(data) and data[0] >> 5 not in (2, 3, 4)  # not an upload request or abort
    return cob == 0x200 + NODE  # RPDO1


def still_answers(client: Client) -> None:
    assert client.u(NODE, 0x1000) == 0x00020192


def snapshots(robot) -> dict:
    return {n: snapshot(b) for n, b in robot.boards.items()}


# --- strategies ------------------------------------------------------------------------------
def _frames(max_cob: int = 0x7FF):
    return st.builds(lambda cob, data, rtr: (cob, data, rtr),
                     st.integers(0, max_cob), st.binary(max_size=8), st.booleans())


def _damaged(encode):
    """A well-formed frame, then cut short, a byte flipped or bytes spliced in."""
    def damage(frame, how, pos, junk):
        cob, data, rtr = frame
        raw = bytearray(encode(cob, data, rtr))
        pos %= len(raw)
        if how == 0:
            del raw[pos:]
        elif how == 1:
            raw[pos] ^= 1 << (junk[0] % 8) if junk else 0x01
        else:
            raw[pos:pos] = junk
        return bytes(raw)
    return st.builds(damage, _frames(), st.integers(0, 2), st.integers(0, 20),
                     st.binary(max_size=6))


def _streams(encode, special: bytes):
    piece = st.one_of(st.binary(min_size=1, max_size=40),
                      st.lists(st.sampled_from(special), max_size=12).map(bytes),
                      _damaged(encode))
    return st.lists(piece, min_size=1, max_size=8).map(b"".join)


def _mbx_encode(cob, data, rtr):
    return framing.encode(cob, data, rtr)


def _ser_encode(cob, data, rtr):
    return encode_frame(cob, b"" if rtr else data, remote=rtr, dlc=len(data))


# --- fixtures ----------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=["isa", "can", "serial"])
def rig(request):
    link = request.param
    robot = EmulatedRobot(links=[link])
    bus = robot.bus(link) if link != "serial" else robot.bus("serial", NODE)
    client = Client(robot, bus, latency_s={"serial": 0.012, "can": 0.002}.get(link, 0.0))
    client.pump(0.01 + client.latency_s)
    yield link, robot, client
    robot.shutdown()


# --- byte streams ------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def isa_robot():
    robot = EmulatedRobot(links=["isa"])
    client = Client(robot, robot.bus("isa"))
    client.pump(0.01)
    yield robot, client
    robot.shutdown()


@FUZZ
@given(stream=_streams(_mbx_encode, bytes([0x7E, 0x7D, 0x7C, 0x01, 0x06])))
def test_mailbox_byte_streams(isa_robot, stream):
    robot, client = isa_robot
    decoded = framing.FrameDecoder().feed(stream)
    if any(changes_node(f.can_id, f.data, f.rtr) for f in decoded):
        assume(False)  # the noise holds a valid command: not a fuzz case
    event(f"{len(decoded)} well-formed frames")
    before = snapshots(robot)
    board = robot.boards[NODE]
    for byte in stream:  # straight into the mailbox, as fast as its flow control allows
        while board.mailbox.host_status() & board.mailbox.HOST_TX_HALF:
            robot.run_for(20e-6)
        board.mailbox.host_write(byte)
        robot.run_for(2e-6)
    client.settle(3)
    still_answers(client)
    client.take()
    assert snapshots(robot) == before


@pytest.fixture(scope="module")
def serial_robot():
    robot = EmulatedRobot(links=["serial"])
    bus = robot.bus("serial", NODE)
    client = Client(robot, bus, latency_s=0.012)
    client.pump(0.02)
    yield robot, bus, client
    robot.shutdown()


@FUZZ
@given(stream=_streams(_ser_encode, bytes([0xAA, 0xBB, 0x00, 0x08, 0x09])))
def test_serial_byte_streams(serial_robot, stream):
    robot, bus, client = serial_robot
    decoder = SerialFrameDecoder()
    decoded = [f for byte in stream for f in decoder.feed(byte)]
    if any(changes_node(f.arbitration_id, f.data, f.remote) for f in decoded):
        assume(False)
    before = snapshot(robot.boards[NODE])
    bus.send_bytes(stream)
    client.settle(20)  # a frame cut short is dropped at the watchdog service, 8-16 ms later
    still_answers(client)
    client.take()
    assert snapshot(robot.boards[NODE]) == before


# --- frames at a node --------------------------------------------------------------------------
def _node_frames():
    near = st.sampled_from([0x000, 0x080, 0x180 + NODE, 0x200 + NODE, 0x280 + NODE,
                            0x580 + NODE, 0x600 + NODE, 0x700 + NODE, 0x600 + NODE + 1])
    cob = st.one_of(near, st.integers(0, 0x7FF))
    frame = st.builds(lambda c, d, r: (c, d, r), cob, st.binary(max_size=8), st.booleans())
    return st.lists(frame, min_size=1, max_size=10)


@FUZZ
@given(frames=_node_frames())
@example(frames=[(0x600 + NODE, b"", False), (0x600 + NODE, b"", False)])  # (CAN: an overrun)
def test_random_frames_at_a_node(rig, frames):
    link, robot, client = rig
    frames = [f for f in frames if not changes_node(*f)]
    before = snapshots(robot)
    for cob, data, rtr in frames:
        msg = can.Message(arbitration_id=cob, data=b"" if rtr else data, dlc=len(data),
                          is_remote_frame=rtr, is_extended_id=False)
        try:
            client.bus.send(msg)
        except can.CanOperationError:  # documented: a frame the link cannot carry (the
            event("refused by the host's link")  # mailbox's RTR frames have DLC 0)
            assert link == "isa" and rtr and data
    # every answer must be in before the check's own SDO request: a board parses its frames
    # one by one in its main loop (about 0.7 ms for a frame of 8 data bytes, so six of them
    # take 4 ms before the answer to the last one goes out), and a serial frame of 8 data
    # bytes is 18 bytes = 3.8 ms of line time each way
    client.settle(3 + (8 if link == "serial" else 1) * len(frames))
    still_answers(client)
    overran = sorted({m.arbitration_id - 0x80 for m in client.take()
                      if 0x81 <= m.arbitration_id <= 0xFF and bytes(m.data[:2]) == b"\x10\x81"})
    if overran:
        after = snapshots(robot)
        for node in overran:
            _check_overrun_and_recover(client, node, before[node], after[node])
    after = snapshots(robot)
    if link == "serial":  # the serial line reaches node 1 only
        before, after = before[NODE], after[NODE]
    assert after == before


def _check_overrun_and_recover(client: Client, node: int, before: dict, after: dict) -> None:
    """A burst of short frames can overrun a receive buffer (over CAN: two frames of 0-1 data
    bytes for one 82527 object, less than a servo tick apart): PROTOCOL.md's link overrun, the
    documented reaction and nothing else; then a fault reset puts the node back."""
    event("a burst overran a receive buffer (EMCY 8110H)")
    changed = {k for k in after if after[k] != before[k]}
    assert changed <= {"DS", "ERRREG", "FAULTS", "FAULTS+1"}, changed
    assert state_of(client.statusword(node)) == FAULT
    assert after["ERRREG"] == 0x11 and after["FAULTS"] & 0x08
    cw = before["CW"] | before["CW+1"] << 8
    assert not cw & 0x80
    client.write(node, 0x6040, 0, 0x80, 2)  # fault reset, then the controlword as it was
    client.write(node, 0x6040, 0, cw, 2)
    client.take()  # the EMCY 0000H


def test_the_fuzz_compares_what_a_valid_frame_changes(isa_robot):
    """The snapshot sees a write: an SDO download of Kp shows, and is undone."""
    robot, client = isa_robot
    before = snapshot(robot.boards[NODE])
    kp = client.u(NODE, 0x2001)
    client.write(NODE, 0x2001, 0, kp + 1, 2)
    assert snapshot(robot.boards[NODE]) != before
    client.write(NODE, 0x2001, 0, kp, 2)
    assert snapshot(robot.boards[NODE]) == before
    assert build_joint_firmware().symbols["DS"] == STATE_ADDR["DS"]
