"""CiA 301 over every link: boot-up, NMT, heartbeat, the SDO server and its every abort path,
SYNC and the PDOs, identity and the object dictionary's defaults."""

import struct

import canopen
import pytest

from bus import canopen as co

NODES = (1, 2, 3)
EDS = "bus/joint.eds"


def test_every_node_sends_its_boot_up_then_heartbeats_pre_operational(client):
    boot = [m for m in client.frames if 0x701 <= m.arbitration_id <= 0x704]
    assert {(m.arbitration_id, bytes(m.data)) for m in boot} >= {
        (0x700 + n, b"\x00") for n in NODES}
    client.take()
    client.pump(0.25)
    for n in NODES:
        beats = client.take(lambda m, n=n: m.arbitration_id == 0x700 + n)
        assert [bytes(m.data) for m in beats] == [b"\x7f", b"\x7f"]  # 100 ms: two in 250 ms
        t = [m.timestamp for m in beats]
        assert t[1] - t[0] == pytest.approx(0.100, abs=0.0015)


def test_heartbeat_period_follows_0x1017_and_0_turns_it_off(client):
    client.write(1, 0x1017, 0, 30, 2)
    client.take()
    client.pump(0.2)
    beats = [m.timestamp for m in client.take(lambda m: m.arbitration_id == 0x701)]
    gaps = [b - a for a, b in zip(beats, beats[1:], strict=False)]
    assert len(beats) >= 6 and all(g == pytest.approx(0.030, abs=0.0015) for g in gaps)
    client.write(1, 0x1017, 0, 0, 2)
    client.pump(0.01)  # (one that was already due may still come)
    client.take()
    client.pump(0.2)
    assert not client.take(lambda m: m.arbitration_id == 0x701)


def test_nmt_states_and_what_each_allows(client):
    node = 2
    client.nmt(0x01, node)  # start: operational
    client.settle(2)
    assert client.take(lambda m: m.arbitration_id == 0x702)[-1].data == b"\x05"
    client.nmt(0x02, 0)  # stop all: only NMT and heartbeat
    client.settle(2)
    assert client.take(lambda m: m.arbitration_id == 0x702)[-1].data == b"\x04"
    assert client.sdo_raw(node, bytes([0x40, 0x00, 0x10, 0, 0, 0, 0, 0]), 0.02) is None
    client.sync()
    client.pump(0.01)
    assert not client.take(lambda m: m.arbitration_id in (0x182, 0x282))
    client.nmt(0x80, node)  # pre-operational: SDO, no PDO
    client.settle(2)
    assert client.u(node, 0x1000) == 0x00020192
    client.sync()
    client.pump(0.01)
    assert not client.take(lambda m: m.arbitration_id in (0x182, 0x282))
    client.nmt(0x01, node)
    client.settle(2)
    client.sync()
    client.settle(10)  # (serial: the SYNC and the two TPDOs take 10 ms of line time)
    assert {m.arbitration_id for m in client.take()} >= {0x182, 0x282}
    # a command for another node, or not a command, changes nothing
    client.nmt(0x02, 3)
    client.send(0, bytes([0x33, node]))
    client.send(0, bytes([0x02]))  # wrong length
    client.settle(5)
    assert client.u(node, 0x1000) == 0x00020192


def test_reset_communication_restores_communication_objects_and_boots_again(client):
    client.write(1, 0x1017, 0, 250, 2)
    client.write(1, 0x2001, 0, 77, 2)  # an application parameter: kept
    client.write(1, 0x1800, 2, 5, 1)
    client.take()
    client.nmt(0x82, 1)
    client.settle(5)
    assert [bytes(m.data) for m in client.take(lambda m: m.arbitration_id == 0x701)] == [b"\0"]
    assert client.u(1, 0x1017) == 100 and client.u(1, 0x1800, 2) == 1
    assert client.u(1, 0x2001) == 77


def test_reset_node_restores_everything_and_is_not_a_watchdog_fault(client):
    client.write(1, 0x2001, 0, 77, 2)
    client.take()
    client.nmt(0x81, 1)
    client.settle(10)  # (with the link's latency: the boot-up message comes back over it)
    assert client.take(lambda m: m.arbitration_id == 0x701)[0].data == b"\0"
    assert client.u(1, 0x2001) == 20
    assert not client.take(lambda m: m.arbitration_id == 0x81)  # no EMCY
    assert client.statusword(1) & 0x4F == 0x40  # switch on disabled, not fault


def test_identity_strings_and_device_type_by_name_through_the_eds(client):
    od = canopen.import_od(EDS, node_id=1)
    for n in NODES:
        assert client.u(n, 0x1000) == od["Device type"].default
        assert client.u(n, 0x1018, 4) == 0x19930000 + n
        for index in (0x1008, 0x1009, 0x100A):
            assert client.read(n, index).decode() == od[index].default
        for sub in (1, 2, 3):
            assert client.u(n, 0x1018, sub) == od[0x1018][sub].default


def test_every_object_reads_its_eds_default_and_with_its_exact_size(client):
    od = canopen.import_od(EDS, node_id=3)
    for obj in od.values():
        variables = [obj] if isinstance(obj, canopen.objectdictionary.ODVariable) else \
            list(obj.values())
        for var in variables:
            data = client.read(3, var.index, var.subindex)
            if var.data_type == co.DataType.VISIBLE_STRING:
                assert data.decode() == var.default
                continue
            size = {2: 1, 3: 2, 4: 4, 5: 1, 6: 2, 7: 4}[var.data_type]
            assert len(data) == size, (hex(var.index), var.subindex)
            value = var.decode_raw(data)
            if var.index in (0x6041, 0x2010, 0x2011, 0x2013, 0x2016, 0x1001, 0x606C, 0x6064,
                             0x60F4, 0x60FC, 0x2012, 0x2014):
                continue  # live values
            assert value == var.default, (hex(var.index), var.subindex, value, var.default)


@pytest.mark.parametrize(("index", "sub", "code"), [
    (0x1234, 0, 0x06020000),  # no object
    (0x1018, 9, 0x06090011),  # no subindex
    (0x1800, 4, 0x06090011),  # the gap in TPDO1's record
])
def test_missing_objects_abort_on_upload_and_download(client, index, sub, code):
    assert client.abort_of(client.read, 1, index, sub) == code
    assert client.abort_of(client.write, 1, index, sub, 1, 1) == code


@pytest.mark.parametrize(("index", "sub", "size"), [
    (0x1000, 0, 4), (0x1001, 0, 1), (0x1018, 1, 4), (0x6041, 0, 2), (0x6064, 0, 4),
    (0x1600, 1, 4), (0x1A00, 0, 1), (0x2011, 0, 4), (0x1008, 0, 4)])
def test_writing_a_read_only_object_aborts_and_changes_nothing(client, index, sub, size):
    before = client.read(1, index, sub)
    assert client.abort_of(client.write, 1, index, sub, 0x5A, size) == 0x06010002
    if index not in (0x6064, 0x2011, 0x6041):
        assert client.read(1, index, sub) == before


@pytest.mark.parametrize(("cs", "code"), [(0x2F, 0x06070013), (0x27, 0x06070013),
                                          (0x23, 0x06070012)])
def test_a_download_of_the_wrong_size_aborts(client, cs, code):
    # 0x2001 (Kp) is UNSIGNED16: 1 byte is too short, 3 too short? no: 3 is too long
    r = client.sdo_raw(1, bytes([cs, 0x01, 0x20, 0, 5, 0, 0, 0]))
    expected = {0x2F: 0x06070013, 0x27: 0x06070012, 0x23: 0x06070012}[cs]
    assert r[0] == 0x80 and struct.unpack_from("<I", r, 4)[0] == expected
    assert r[1:4] == bytes([0x01, 0x20, 0])
    assert client.u(1, 0x2001) == 20
    del code


@pytest.mark.parametrize(("index", "value", "size", "code"), [
    (0x2001, 40000, 2, 0x06090031), (0x2003, 16, 1, 0x06090031),
    (0x2005, 100, 2, 0x06090032), (0x2005, 600, 2, 0x06090030), (0x2005, 2001, 2, 0x06090031),
    (0x2006, 8_000_001, 4, 0x06090031), (0x2008, 512, 2, 0x06090031),
    (0x605A, 3, 2, 0x06090030), (0x605A, 7, 2, 0x06090031), (0x605A, -1, 2, 0x06090032),
    (0x6060, 1, 1, 0x06090030), (0x6060, -2, 1, 0x06090030), (0x2010, 5, 2, 0x06090030),
    (0x6083, 8_000_001, 4, 0x06090031)])
def test_a_value_out_of_range_aborts_and_changes_nothing(client, index, value, size, code):
    before = client.read(1, index)
    assert client.abort_of(client.write, 1, index, 0, value, size) == code
    if index != 0x2010:  # (a live value: the worst tick so far)
        assert client.read(1, index) == before


def test_bad_command_specifiers_block_transfers_and_stray_segments_abort(client):
    for cs in (0xA0, 0xC0, 0xE0, 0x00, 0x60):
        r = client.sdo_raw(1, bytes([cs, 0x00, 0x10, 0, 0, 0, 0, 0]))
        assert r[0] == 0x80 and struct.unpack_from("<I", r, 4)[0] == 0x05040001, hex(cs)
    # a segmented download is not supported: every writable object is <= 4 bytes
    r = client.sdo_raw(1, bytes([0x21, 0x01, 0x20, 0, 2, 0, 0, 0]))
    assert r[0] == 0x80 and struct.unpack_from("<I", r, 4)[0] == 0x05040001
    # not 8 bytes: ignored
    client.send(0x601, bytes([0x40, 0x00, 0x10, 0]))
    client.settle(5)
    assert not client.take(lambda m: m.arbitration_id == 0x581)


def test_the_command_specifier_is_bits_7_to_5_and_an_abort_is_never_answered(client):
    # an upload initiate with its unused bits set is an upload initiate
    r = client.sdo_raw(1, bytes([0x5F, 0x00, 0x10, 0, 0xAA, 0xBB, 0xCC, 0xDD]))
    assert r == bytes([0x43, 0x00, 0x10, 0]) + (0x00020192).to_bytes(4, "little")
    # an abort, whatever its unused bits, ends the transfer in progress and gets no answer
    for first in (0x80, 0x8B, 0x9F):
        r = client.sdo_raw(1, bytes([0x40, 0x08, 0x10, 0, 0, 0, 0, 0]))  # segmented upload
        assert r[0] == 0x41
        client.send(0x601, bytes([first, 0x08, 0x10, 0, 0, 0, 0, 0x08]))
        client.settle(5)
        assert not client.take(lambda m: m.arbitration_id == 0x581), hex(first)
        r = client.sdo_raw(1, bytes([0x60, 0, 0, 0, 0, 0, 0, 0]))  # no transfer any more
        assert r[0] == 0x80 and struct.unpack_from("<I", r, 4)[0] == 0x05040001, hex(first)


def test_segmented_upload_toggle_error_and_time_out(client):
    r = client.sdo_raw(1, bytes([0x40, 0x08, 0x10, 0, 0, 0, 0, 0]))
    assert r[0] == 0x41 and struct.unpack_from("<I", r, 4)[0] == 28
    r = client.sdo_raw(1, bytes([0x70, 0, 0, 0, 0, 0, 0, 0]))  # toggle 1 first: wrong
    assert r[0] == 0x80 and struct.unpack_from("<I", r, 4)[0] == 0x05030000
    assert r[1:4] == bytes([0x08, 0x10, 0])
    # a client that goes silent in the middle gets 0x05040000 after 1 s
    r = client.sdo_raw(1, bytes([0x40, 0x08, 0x10, 0, 0, 0, 0, 0]))
    r = client.sdo_raw(1, bytes([0x60, 0, 0, 0, 0, 0, 0, 0]))
    assert r[0] == 0x00 and r[1:8] == b"MTR joi"
    client.take()
    client.pump(1.05)
    aborts = client.take(lambda m: m.arbitration_id == 0x581)
    assert len(aborts) == 1 and bytes(aborts[0].data) == bytes(
        [0x80, 0x08, 0x10, 0, 0x00, 0x00, 0x04, 0x05])
    # a client abort ends a transfer quietly
    client.sdo_raw(1, bytes([0x40, 0x09, 0x10, 0, 0, 0, 0, 0]))
    client.send(0x601, bytes([0x80, 0x09, 0x10, 0, 0, 0, 4, 5]))
    client.pump(1.1)
    assert not client.take(lambda m: m.arbitration_id == 0x581)


def test_sdo_round_trip_time(client):
    t0 = client.robot.clock.now()
    client.read(1, 0x1000)
    rtt = client.robot.clock.now() - t0
    assert rtt < 0.004 + client.latency_s  # (the figure is reported by the bench)


def test_pdo_communication_parameters_are_writable_mappings_static(client):
    assert client.abort_of(client.write, 1, 0x1A00, 1, 0x60410010, 4) == 0x06010002
    # the CAN-ID of a valid PDO cannot change; invalidate it first
    assert client.abort_of(client.write, 1, 0x1800, 1, 0x191, 4) == 0x06090030
    client.write(1, 0x1800, 1, 0x80000181, 4)
    client.write(1, 0x1800, 1, 0x80000191, 4)
    client.write(1, 0x1800, 1, 0x00000191, 4)
    assert client.abort_of(client.write, 1, 0x1800, 1, 0x20000191, 4) == 0x06090030
    assert client.abort_of(client.write, 1, 0x1800, 2, 0xFE, 1) == 0x06090030
    assert client.abort_of(client.write, 1, 0x1400, 2, 0xF1, 1) == 0x06090030
    client.write(1, 0x1400, 2, 0xFF, 1)
    client.nmt(0x01, 1)
    client.settle(2)  # (a SYNC token overtakes a frame still being parsed)
    client.take()
    client.sync()
    client.settle(10)
    ids = {m.arbitration_id for m in client.take()}
    assert 0x191 in ids and 0x181 not in ids and 0x281 in ids


def test_tpdo_transmission_types(client):
    client.nmt(0x01, 0)
    client.write(1, 0x1800, 2, 3, 1)  # every 3rd SYNC
    client.write(1, 0x1801, 2, 0, 1)  # at a SYNC when the data changed
    client.settle(5)
    client.take()
    for _ in range(9):
        client.sync()
        client.settle(5)
    got = client.take()
    assert sum(m.arbitration_id == 0x181 for m in got) == 3
    assert sum(m.arbitration_id == 0x182 for m in got) == 9
    assert sum(m.arbitration_id == 0x281 for m in got) <= 1  # the shaft stands still


def test_sync_cob_id_is_writable(client):
    client.write(1, 0x1005, 0, 0x99, 4)
    assert client.abort_of(client.write, 1, 0x1005, 0, 0x40000080, 4) == 0x06090030
    client.nmt(0x01, 1)
    client.settle(2)
    client.take()
    client.sync()
    client.settle(5)
    assert 0x181 not in {m.arbitration_id for m in client.take()}
    client.send(0x99)
    client.settle(5)
    assert 0x181 in {m.arbitration_id for m in client.take()}
