"""The Intel 82527 model at register level, driven as Linux's cc770 driver drives the chip:
reset values, Init/CCE, bit timing, bit pairs, transmit, acceptance filtering and masks,
object 15's double buffer, MsgLst, remote frames, the interrupt register, status and errors."""

import can
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from bus.can_frame import CanFrame
from bus.can_segment import CanSegment
from bus.emulated_can import EmulatedCanBus
from firmware_emu.board.i82527 import DECISIONS, I82527, bit_time_ps
from firmware_emu.scheduler import Scheduler

from ..bus.can_reference import frame_bits as ref_bits
from ..deep import fuzz_settings
from .can_driver import CONTROL, CPU_IF, INTERRUPT, STATUS, Driver

BIT = 2_000_000
US = 1_000_000


def setup(init=True, **kw):
    s = Scheduler()
    seg = CanSegment(s)
    dev = I82527(s, seg, **kw)
    host = EmulatedCanBus(seg, name="host")
    drv = Driver(dev)
    if init:
        drv.init()
        s.run_until(s.now + 50 * US)
    return s, seg, dev, drv, host


def msg(cid, data=b"", ext=False, remote=False, dlc=None):
    return can.Message(arbitration_id=cid, data=data, is_extended_id=ext,
                       is_remote_frame=remote, dlc=len(data) if dlc is None else dlc)


# --- reset and configuration ----------------------------------------------------------------
def test_power_on_and_reset_values():
    s, seg, dev, drv, host = setup(init=False)
    assert drv.r(CONTROL) == 0x01 and drv.r(STATUS) == 0x00 and drv.r(CPU_IF) == 0x61
    assert drv.r(INTERRUPT) == 0x00 and drv.r(0x03) == 0 and drv.r(0x04) == 0
    assert drv.r(0xFF) == 0xFF and drv.r(0xBF) == 0xFF  # serial reset address, P1IN
    for n in range(1, 16):
        assert drv.r(n << 4) == 0x55 and drv.r((n << 4) | 1) == 0x55
        assert all(drv.r((n << 4) | k) == 0 for k in range(2, 15))
    assert dev.int_pin.level == 1
    # a reset keeps bit timing, masks and objects, and restores Control and CPU interface
    drv.init(btr0=0x41, btr1=0x3A)
    drv.tx(3, 0x123, b"\x01\x02")
    drv.w(0x06, 0xFF)
    dev.hardware_reset()
    assert drv.r(CONTROL) == 0x01 and drv.r(CPU_IF) == 0x61
    assert (drv.r(0x3F), drv.r(0x4F), drv.r(0x06)) == (0x41, 0x3A, 0xFF)
    assert drv.get_id(3) == 0x123 and drv.flags(3)["TxRqst"]
    assert dev.port.tec == 0 and not dev.port.online


def test_control_reserved_bits_read_zero_like_an_82527_not_a_cc770():
    s, seg, dev, drv, host = setup(init=False)
    drv.w(CONTROL, 0xFF)
    assert drv.r(CONTROL) == 0x4F  # EAF (bit 5) reads 0
    drv.w(CPU_IF, 0xFF)
    assert drv.r(CPU_IF) == 0x7D  # RstST reads 0


def test_bit_timing_is_writable_only_with_cce_and_init():
    s, seg, dev, drv, host = setup(init=False)
    drv.w(0x3F, 0x12)  # Init alone
    assert drv.r(0x3F) == 0x00
    drv.w(CONTROL, 0x41)
    drv.w(0x3F, 0x12)
    drv.w(0x4F, 0x34)
    assert (drv.r(0x3F), drv.r(0x4F)) == (0x12, 0x34)
    drv.w(CONTROL, 0x40)  # CCE without Init
    drv.w(0x3F, 0x00)
    assert drv.r(0x3F) == 0x12


@pytest.mark.parametrize("btr0, btr1, cpu_if, bitrate", [
    (0x01, 0x14, 0x40, 500_000), (0x40, 0x3A, 0x40, 500_000), (0x00, 0x14, 0x40, 1_000_000),
    (0x03, 0x14, 0x40, 250_000), (0x07, 0x14, 0x40, 125_000), (0x03, 0x14, 0x00, 500_000),
    (0x01, 0x94, 0x40, 500_000),  # SPL = 1 adds nothing
])
def test_bit_rate_from_the_sheet_formula(btr0, btr1, cpu_if, bitrate):
    assert bit_time_ps(16_000_000, cpu_if, btr0, btr1) == 10**12 // bitrate


@pytest.mark.parametrize("btr0, bitrate", [(0x01, 500_000), (0x00, 1_000_000),
                                           (0x03, 250_000)])
def test_a_transmitted_frame_lasts_its_bits_at_the_programmed_rate(btr0, bitrate):
    s = Scheduler()
    seg = CanSegment(s, bitrate=bitrate)
    dev = I82527(s, seg)
    host = EmulatedCanBus(seg)
    drv = Driver(dev)
    drv.init(btr0=btr0)
    s.run_until(s.now + 100 * US)
    t0 = s.now
    drv.tx(1, 0x181, b"\x10\x20\x30\x40\x50\x60")
    m = host.recv(0.01)
    assert (m.arbitration_id, bytes(m.data)) == (0x181, b"\x10\x20\x30\x40\x50\x60")
    bits = ref_bits(0x181, b"\x10\x20\x30\x40\x50\x60")
    assert s.now == t0 + bits * 10**12 // bitrate
    assert m.timestamp == pytest.approx(s.now / 1e12, abs=1e-12)


def test_a_node_at_the_wrong_bit_rate_gets_nothing():
    s, seg, dev, drv, host = setup(init=False)
    drv.init(btr0=0x03)  # 250 kbit/s against the host's 500
    s.run_until(s.now + 100 * US)
    host.send(msg(0x200, b"\x01"))
    drv.rx_object(1, 0x200)
    assert host.recv(0.001) is None
    assert not drv.flags(1)["NewDat"]


def test_init_off_the_bus_and_eleven_bits_of_integration():
    s, seg, dev, drv, host = setup(init=False)
    drv.init(control=0x41)  # still in Init
    drv.rx_object(1, 0x100)
    host.send(msg(0x100, b"\x01"))
    assert host.recv(0.001) is None and not drv.flags(1)["NewDat"]  # nobody acknowledged
    t = s.now
    drv.w(CONTROL, 0x00)
    assert dev.port.ready_ps == t + 11 * BIT
    s.run_until(s.now + 1000 * US)
    assert drv.flags(1)["NewDat"] and drv.data(1) == b"\x01"


# --- bit pairs ----------------------------------------------------------------------------
def test_bit_pairs_read_01_or_10_and_write_set_clear_or_leave():
    s, seg, dev, drv, host = setup()
    drv.w(0x20, 0xAA)  # set all four
    assert drv.r(0x20) == 0xAA
    drv.w(0x20, 0xFD)  # clear IntPnd only
    assert drv.r(0x20) == 0xA9
    drv.w(0x20, 0x00)  # 00 leaves everything
    assert drv.r(0x20) == 0xA9
    drv.w(0x20, 0x7F)  # clear MsgVal only
    assert drv.r(0x20) == 0x69
    drv.w(0xF1, 0xAA)  # object 15: TxRqst cannot be set
    assert drv.r(0xF1) == 0x9A


def test_clearing_xtd_clears_id17_to_0():
    s, seg, dev, drv, host = setup()
    drv.w(0x26, 0x04)
    drv.set_id(2, 0x1FFFFFFF, extended=True)
    drv.w(0x26, 0x00)
    assert [drv.r(0x20 | k) for k in (2, 3, 4, 5)] == [0xFF, 0xE0, 0x00, 0x00]


# --- transmit -----------------------------------------------------------------------------
def test_linux_transmit_sequence_std_and_ext_and_the_completion_flags():
    s, seg, dev, drv, host = setup()
    drv.tx(1, 0x181, b"\x01\x02\x03")
    m = host.recv(0.01)
    assert (m.arbitration_id, m.is_extended_id, bytes(m.data)) == (0x181, False, b"\x01\x02\x03")
    f = drv.flags(1)
    assert not f["TxRqst"] and f["IntPnd"] and f["MsgVal"]
    assert drv.r(STATUS) & 0x1F == 0x08  # TXOK, LEC 0
    assert drv.r(INTERRUPT) == 0x03 and dev.int_pin.level == 0  # IE set by init
    drv.w(0x10, 0xFD)  # clear IntPnd
    assert drv.r(INTERRUPT) == 0 and dev.int_pin.level == 1
    drv.tx(2, 0x1ABCDEF0 & 0x1FFFFFFF, bytes(range(8)), extended=True)
    m = host.recv(0.01)
    assert (m.arbitration_id, m.is_extended_id, bytes(m.data)) == (0x1ABCDEF0, True,
                                                                   bytes(range(8)))


def test_lowest_numbered_pending_object_goes_first_whatever_its_id():
    s, seg, dev, drv, host = setup()
    drv.w(CONTROL, 0x41)  # prepare both while off the bus
    drv.tx(5, 0x050, b"\x05")
    drv.tx(2, 0x100, b"\x02")
    drv.w(CONTROL, 0x0A)
    got = [host.recv(0.01).arbitration_id for _ in range(2)]
    assert got == [0x100, 0x050]


def test_cpuupd_holds_a_transmission_back():
    s, seg, dev, drv, host = setup()
    drv.tx(1, 0x181, b"\x01")
    host.recv(0.01)
    drv.w(0x11, 0xEB)  # TxRqst set and CPUUpd set in one write (11 10 10 11)
    assert host.recv(0.001) is None
    drv.w(0x11, 0xF7)  # CPUUpd clear
    assert host.recv(0.01).arbitration_id == 0x181


def test_newdat_set_again_during_the_transmission_sends_the_object_again():
    s, seg, dev, drv, host = setup()
    drv.tx(1, 0x181, b"\x01")
    s.run_until(s.now + 20 * BIT)  # the frame is on the bus
    drv.w(0x17, 0x02)
    drv.w(0x11, 0xFE)  # NewDat set
    assert bytes(host.recv(0.01).data) == b"\x01"
    assert bytes(host.recv(0.01).data) == b"\x02"
    assert host.recv(0.001) is None and not drv.flags(1)["TxRqst"]


def test_alone_on_the_bus_the_error_interrupt_reports_warn_and_lec_is_ack():
    s = Scheduler()
    seg = CanSegment(s)
    dev = I82527(s, seg)
    drv = Driver(dev)
    drv.init()
    s.run_until(s.now + 50 * US)
    drv.tx(1, 0x181, b"\x01")
    s.run_until(s.now + 12 * 100 * BIT)  # 12 ACK errors: TEC = 96
    st = drv.r(STATUS)
    assert st & 0x07 == 3 and st & 0x40 and not st & 0x80  # LEC ACK, Warn, not BOff
    assert drv.flags(1)["TxRqst"]  # still trying
    assert not drv.r(STATUS) & 0x08


# --- receive and filtering ------------------------------------------------------------------
def test_masks_and_lowest_object_wins_and_the_real_id_is_stored():
    s, seg, dev, drv, host = setup()
    drv.w(0x06, 0xFF)
    drv.w(0x07, 0x00)  # standard mask 7F8H: ID2-0 don't care
    drv.rx_object(2, 0x200)
    drv.rx_object(4, 0x200)  # also matches, but 2 is lower
    drv.rx_object(3, 0x1FF << 18 & 0x1FFFFFFF, extended=True)
    host.send(msg(0x205, b"\xAA"))
    host.send(msg(0x210, b"\xBB"))  # outside the mask: nobody (object 15 not valid)
    s.run_until(s.now + 500 * US)
    assert drv.flags(2)["NewDat"] and not drv.flags(4)["NewDat"]
    assert drv.get_id(2) == 0x205 and drv.data(2) == b"\xAA" and drv.r(0x26) >> 4 == 1
    assert not drv.flags(3)["NewDat"]  # an extended object takes no standard frame
    assert drv.r(STATUS) & 0x10  # RXOK for every good frame


def test_extended_mask_and_object_15_under_global_and_msg15_mask():
    s, seg, dev, drv, host = setup()
    for off, v in zip(range(0x08, 0x0C), (0xFF, 0xFF, 0xFF, 0xF8), strict=True):
        drv.w(off, v)  # extended global mask: all 29 bits
    for off, v in zip(range(0x0C, 0x10), (0xFF, 0xFF, 0xFF, 0x00), strict=True):
        drv.w(off, v)  # message-15 mask: ID4-0 don't care
    drv.rx_object(1, 0x1234567, extended=True)
    drv.rx_object(15, 0x1234560, extended=True)
    host.send(msg(0x1234567, b"\x01", ext=True))  # object 1 (exact)
    host.send(msg(0x1234561, b"\x02", ext=True))  # only object 15 (ID4-0 masked off there)
    host.send(msg(0x1234580, b"\x03", ext=True))  # nobody
    s.run_until(s.now + 800 * US)
    assert drv.data(1) == b"\x01" and drv.data(15) == b"\x02"
    assert drv.get_id(15, extended=True) == 0x1234561
    assert drv.r(INTERRUPT) == 0x02  # object 15 ranks above object 1


def test_message_lost_when_a_receive_object_is_overwritten():
    s, seg, dev, drv, host = setup()
    drv.rx_object(1, 0x300)
    host.send(msg(0x300, b"\x01"))
    host.send(msg(0x300, b"\x02"))
    s.run_until(s.now + 500 * US)
    f = drv.flags(1)
    assert f["NewDat"] and f["MsgLst"] and drv.data(1) == b"\x02"
    # the read protocol: clear NewDat (and MsgLst), read, NewDat still clear: consistent
    drv.w(0x11, 0xF5)
    assert drv.data(1) == b"\x02" and not drv.flags(1)["NewDat"]


def test_data_frames_skip_a_lower_transmit_object_with_the_same_id():
    s, seg, dev, drv, host = setup()
    drv.w(0x16, 0x18)  # object 1: DIR = transmit, DLC 1, ID 0x400, valid, no TxRqst
    drv.set_id(1, 0x400)
    drv.w(0x10, 0x95)
    drv.rx_object(2, 0x400)
    host.send(msg(0x400, b"\x07"))
    s.run_until(s.now + 300 * US)
    assert drv.data(2) == b"\x07" and not drv.flags(1)["NewDat"]


def test_object_15_double_buffer_shadow_overwrite_and_release():
    s, seg, dev, drv, host = setup()
    drv.rx_object(15, 0x000)  # all masks 0: object 15 takes everything else
    for k in (1, 2, 3):
        host.send(msg(0x500 + k, bytes([k])))
    s.run_until(s.now + 1000 * US)
    f = drv.flags(15)
    assert drv.data(15) == b"\x01" and f["NewDat"] and f["IntPnd"] and f["MsgLst"]
    assert drv.r(INTERRUPT) == 0x02
    # release after reading (Linux order): IntPnd, then NewDat/MsgLst; the 3rd frame moves in
    drv.w(0xF0, 0xFD)
    drv.w(0xF1, 0x55)
    assert drv.data(15) == b"\x03" and drv.get_id(15) == 0x503
    assert drv.flags(15)["NewDat"] and drv.r(INTERRUPT) == 0x02
    drv.w(0xF0, 0xFD)
    drv.w(0xF1, 0x55)
    assert not drv.flags(15)["NewDat"] and drv.r(INTERRUPT) == 0
    host.send(msg(0x504, b"\x04"))  # the buffer is free: straight in
    s.run_until(s.now + 300 * US)
    assert drv.data(15) == b"\x04" and not drv.flags(15)["MsgLst"]


# --- remote frames --------------------------------------------------------------------------
def test_remote_frame_is_answered_automatically_unless_cpuupd():
    s, seg, dev, drv, host = setup()
    drv.tx(1, 0x281, b"\x11\x22")
    host.recv(0.01)
    drv.w(0x10, 0xFD)
    host.send(msg(0x281, remote=True, dlc=2))
    m = host.recv(0.01)
    assert (m.arbitration_id, bytes(m.data), m.is_remote_frame) == (0x281, b"\x11\x22", False)
    f = drv.flags(1)
    assert not f["RmtPnd"] and not f["TxRqst"] and f["IntPnd"]
    drv.w(0x11, 0xFB)  # CPUUpd set (11 11 10 11)
    host.send(msg(0x281, remote=True, dlc=2))
    assert host.recv(0.002) is None
    f = drv.flags(1)
    assert f["RmtPnd"] and f["TxRqst"]
    drv.w(0x17, 0x33)
    drv.w(0x11, 0xF7)  # CPUUpd clear: the answer goes out with the new data
    assert bytes(host.recv(0.01).data) == b"\x33\x22"


def test_a_receive_object_requests_with_a_remote_frame_and_takes_the_answer():
    s, seg, dev, drv, host = setup()
    drv.rx_object(3, 0x381, dlc=4)
    drv.w(0x31, 0xEF)  # TxRqst set
    m = host.recv(0.01)
    assert (m.arbitration_id, m.is_remote_frame, m.dlc) == (0x381, True, 4)
    assert not drv.flags(3)["TxRqst"]
    host.send(msg(0x381, b"\x01\x02\x03\x04"))
    s.run_until(s.now + 300 * US)
    f = drv.flags(3)
    assert f["NewDat"] and f["IntPnd"] and drv.data(3) == b"\x01\x02\x03\x04"


# --- interrupt register -----------------------------------------------------------------------
def test_interrupt_register_priority_and_int_pin():
    s, seg, dev, drv, host = setup(init=False)
    drv.init(control=0x06)  # IE + SIE
    s.run_until(s.now + 50 * US)
    drv.rx_object(1, 0x100)
    drv.w(0x30, 0xFE)  # object 3 IntPnd set by the CPU
    drv.w(0xF0, 0xFE)  # object 15
    drv.w(0x10, 0xFE)  # object 1
    assert drv.r(INTERRUPT) == 0x02
    host.send(msg(0x7FF))  # RXOK with SIE: status interrupt
    s.run_until(s.now + 200 * US)
    seq = []
    while (v := drv.r(INTERRUPT)) != 0:
        seq.append(v)
        if v == 1:
            drv.r(STATUS)
        elif v == 2:
            drv.w(0xF0, 0xFD)
        else:
            drv.w((v - 2) << 4, 0xFD)
        assert dev.int_pin.level == 0 or drv.r(INTERRUPT) == 0
    assert seq == [0x01, 0x02, 0x03, 0x05]
    assert dev.int_pin.level == 1
    drv.w(0x20, 0xFE)
    assert dev.int_pin.level == 0
    drv.w(CONTROL, 0x04)  # IE off: the pin goes inactive, the register still shows it
    assert dev.int_pin.level == 1 and drv.r(INTERRUPT) == 0x04


# --- bus-off ------------------------------------------------------------------------------
def test_bus_off_sets_init_and_clearing_init_recovers_after_128x11_bits():
    s, seg, dev, drv, host = setup()
    seg.corrupt_next(dev, count=32)
    drv.tx(1, 0x181, b"\x01")
    s.run_until(s.now + 32 * 100 * BIT)
    assert drv.r(INTERRUPT) == 0x01  # EIE status interrupt (Warn, then BOff)
    st = drv.r(STATUS)  # (clears it)
    assert st & 0x80 and st & 0x40  # BOff, Warn
    assert drv.r(CONTROL) & 0x01  # Init
    assert drv.r(INTERRUPT) == 0x00  # the frame never went out: no object interrupt
    s.run_until(s.now + 5000 * BIT)
    assert drv.r(STATUS) & 0x80  # stays bus-off until Init is cleared
    drv.w(STATUS, 0x07)
    t = s.now
    drv.w(CONTROL, 0x0A)
    s.run_until(t + 11 * BIT)
    assert drv.r(STATUS) & 0x07 == 5  # LEC = 5 after the first 11 recessive bits
    s.run_until(t + 128 * 11 * BIT - 1)
    assert drv.r(STATUS) & 0x80
    s.run_until(t + 128 * 11 * BIT)
    assert drv.r(INTERRUPT) == 0x01  # EIE: BOff and Warn changed
    assert not drv.r(STATUS) & 0xC0
    m = host.recv(0.01)  # the pending object goes out after recovery
    assert m.arbitration_id == 0x181


def test_decisions_are_documented():
    for key in ("reset-values", "obj15-release", "int-pin", "filter-direction", "btr-write"):
        assert key in DECISIONS and len(DECISIONS[key]) > 20


def test_peek_has_no_side_effects():
    s, seg, dev, drv, host = setup(init=False)
    drv.init(control=0x06)
    s.run_until(s.now + 50 * US)
    host.send(msg(0x10))
    s.run_until(s.now + 200 * US)
    assert dev.peek8(dev.base + INTERRUPT) == 1
    dev.peek8(dev.base + STATUS)
    assert dev.interrupt_register == 1
    drv.r(STATUS)
    assert dev.interrupt_register == 0


def test_frames_from_the_model_are_can_frames():
    s, seg, dev, drv, host = setup()
    seen = []
    seg.add_listener(lambda t, f: seen.append(f))
    drv.tx(1, 0x181, b"\x01")
    host.recv(0.01)
    assert seen == [CanFrame(0x181, b"\x01")]


def test_bit_time_is_latched_when_init_is_cleared():
    s, seg, dev, drv, host = setup()
    drv.w(CPU_IF, 0x00)  # DSC off while on the bus: SCLK would double
    assert dev.port.bit_ps == BIT
    drv.tx(1, 0x181, b"\x01")
    assert host.recv(0.01) is not None  # still 500 kbit/s
    drv.w(CONTROL, 0x01)
    drv.w(CONTROL, 0x00)
    assert dev.port.bit_ps == BIT // 2


def test_data_bytes_beyond_the_received_dlc_keep_their_contents():
    s, seg, dev, drv, host = setup()
    drv.rx_object(1, 0x100)
    for k in range(8):
        drv.w(0x17 + k, 0xC0 + k)
    host.send(msg(0x100, b"\x01\x02"))
    s.run_until(s.now + 300 * US)
    assert [drv.r(0x17 + k) for k in range(8)] == [1, 2, 0xC2, 0xC3, 0xC4, 0xC5, 0xC6, 0xC7]


def test_a_data_frame_satisfies_a_pending_remote_request():
    s, seg, dev, drv, host = setup()
    drv.w(CONTROL, 0x41)
    drv.rx_object(3, 0x381, dlc=2)
    drv.w(0x31, 0xEF)  # remote request pending, but off the bus for now
    host.send(msg(0x381, b"\x0A\x0B"))
    drv.w(CONTROL, 0x00)  # both at the next idle instant: the data frame wins arbitration
    s.run_until(s.now + 1000 * US)
    f = drv.flags(3)
    assert f["NewDat"] and not f["TxRqst"] and drv.data(3) == b"\x0A\x0B"
    assert seg.frames == 1  # the remote frame never went out


class _Uncached(I82527):
    """The same model with the acceptance cache rebuilt for every frame."""

    def can_received(self, time_ps, frame):
        self._filters = None
        super().can_received(time_ps, frame)


# few objects and IDs, and frames often, so that objects, masks and frames meet
_STD_IDS = (0x100, 0x123)
_EXT_IDS = (0x1234567,)
_KINDS = ("frame",) * 4 + ("id", "rx") * 2 + ("tx", "valid", "cfg", "mask")


@st.composite
def _action(draw):
    kind = draw(st.sampled_from(_KINDS))
    obj = draw(st.sampled_from((1, 2, 15)))
    can_id = draw(st.sampled_from(_STD_IDS + _EXT_IDS))
    flag = draw(st.booleans())
    if kind == "frame":
        return kind, can_id, can_id > 0x7FF, flag  # (an extended ID as such; remote or not)
    if kind == "tx":
        return kind, min(obj, 2), can_id & 0x7FF, flag
    if kind == "cfg":
        return kind, obj, draw(st.integers(0, 255)), flag
    if kind == "mask":
        return kind, draw(st.sampled_from((0x06, 0x08, 0x0C))), draw(
            st.sampled_from((0x00, 0xF0, 0xFF))), flag
    if kind == "valid":
        return kind, obj, flag, False
    return kind, obj, can_id, can_id > 0x7FF  # rx, id


def _registers(model, actions) -> list:
    s = Scheduler()
    seg = CanSegment(s)
    dev = model(s, seg)
    host = EmulatedCanBus(seg, name="host")
    drv = Driver(dev)
    drv.init()
    for off in range(0x06, 0x10):
        drv.w(off, 0xFF)  # every ID bit counts (the driver's init leaves them don't-care)
    s.run_until(s.now + 50 * US)
    seen = []
    for kind, x, y, z in actions:
        if kind == "rx":
            drv.rx_object(x, y & (0x1FFFFFFF if z else 0x7FF), extended=z)
        elif kind == "tx":
            drv.tx(x, y, b"\x11\x22", rxie=z)
        elif kind == "id":
            drv.set_id(x, y & (0x1FFFFFFF if z else 0x7FF), extended=z)
        elif kind == "valid":
            drv.w(x << 4, 0xBF if y else 0x7F)  # MsgVal set or cleared, the rest left
        elif kind == "cfg":
            drv.w(x << 4 | 6, y)
        elif kind == "mask":
            n = 2 if x == 0x06 else 4
            for k in range(n):
                drv.w(x + k, y if z or k < n - 1 else 0x00)
        else:
            cid = x & (0x1FFFFFFF if y else 0x7FF)
            host.send(msg(cid, b"" if z else b"\x5A", ext=y, remote=z, dlc=1))
            s.run_until(s.now + 300 * US)
        seen.append((bytes(dev.regs), dev.interrupt_register))
    return seen


@fuzz_settings(150, deadline=None)
@given(actions=st.lists(_action(), min_size=4, max_size=40))
# each of the writes that must drop the cache, after a frame that built it
@example(actions=[("valid", 1, True, False), ("frame", 0x100, False, False),
                  ("id", 1, 0x100, False), ("frame", 0x100, False, False)])
@example(actions=[("rx", 1, 0x100, False), ("frame", 0x123, False, False),
                  ("mask", 0x06, 0x00, True), ("frame", 0x123, False, False)])
@example(actions=[("rx", 1, 0x100, False), ("frame", 0x100, False, False),
                  ("valid", 1, False, False), ("frame", 0x100, False, False)])
def test_the_acceptance_cache_never_changes_what_is_received(actions):
    # objects' control, arbitration and configuration, the masks and frames in any order: the
    # cached filters accept exactly what filters rebuilt from the registers for each frame do
    # (a masked reception stores the real ID, which differs only in bits the mask ignores)
    assert _registers(I82527, actions) == _registers(_Uncached, actions)
