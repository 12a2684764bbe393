"""Program: image, symbols, listing, Intel HEX, and running the result on the CPU."""

import pytest
from intelhex import IntelHex, IntelHexError

from firmware_emu.asm import assemble, read_hex, write_hex
from firmware_emu.mcs96 import Cpu

DEMO = """$INCLUDE(8x9xbh.inc)
        RSEG AT 1CH
AX:     DSW 1
BX:     DSW 1
PTR:    DSW 1
SUM:    DSW 1
PROD:   DSL 1           ; 24H: a long register
COUNT:  DSB 1

        CSEG AT 2080H
START:  LD SP,#STACK_TOP
        CLR SUM
        LD PTR,#TABLE
        LDB COUNT,#N            ; N is defined further down
LOOP:   ADD SUM,[PTR]+
        DJNZ COUNT,LOOP
        LD AX,SUM
        CALL DOUBLE             ; near: SCALL
        CALL FAR_AWAY           ; far: LCALL
        MULU PROD,AX,#1000
        DIVU PROD,#13           ; quotient low word, remainder high word
        LD BX,TABLE+2*5         ; bare address beyond the registers: long indexed
        LDB COUNT,LONG TABLE[ZERO_REG]
DONE:   BR DONE

DOUBLE: SHL AX,#1
        RET

TABLE:  DCW 1,2,3,4,5,100H
N       EQU ($-TABLE)/2
STACK_TOP EQU 0200H

        CSEG AT 4000H
FAR_AWAY:
        INC AX
        RET
"""


def run_to(cpu: Cpu, address: int, max_steps: int = 1000) -> None:
    for _ in range(max_steps):
        if cpu.pc == address:
            return
        cpu.step()
    raise AssertionError(f"did not reach {address:04X}H (PC={cpu.pc:04X}H)")


def test_demo_program_runs_on_the_cpu():
    p = assemble(DEMO, filename="demo.a96")
    cpu = Cpu()
    p.load_into(cpu)
    assert cpu.pc == 0x2080
    run_to(cpu, p.symbols["DONE"])
    s = p.symbols
    assert cpu.read16(s["SUM"]) == 1 + 2 + 3 + 4 + 5 + 0x100
    assert cpu.read16(s["AX"]) == 271 * 2 + 1
    product = 543 * 1000
    assert cpu.read16(s["PROD"]) == product // 13
    assert cpu.read16(s["PROD"] + 2) == product % 13
    assert cpu.read16(s["BX"]) == 0x100
    assert cpu.read8(s["COUNT"]) == 1
    assert cpu.read16(0x18) == 0x200  # the stack is balanced again
    # Generic calls took the short form where they reach and the long one where not.
    calls = {r.text.split(";")[0].strip(): r.data for r in p.records if "CALL" in r.text}
    assert calls["CALL DOUBLE"][0] & 0xF8 == 0x28 and len(calls["CALL DOUBLE"]) == 2  # SCALL
    assert calls["CALL FAR_AWAY"][0] == 0xEF and len(calls["CALL FAR_AWAY"]) == 3  # LCALL


def test_image_and_symbols():
    p = assemble(DEMO)
    assert [addr for addr, _ in p.image] == [0x2080, 0x4000]
    assert p.symbols["N"] == 6 and p.symbols["PROD"] == 0x24 and p.symbols["COUNT"] == 0x28
    assert p.image[1] == (0x4000, bytes([0x07, 0x1C, 0xF0]))
    assert p.memory[0x4000] == 0x07


def test_records_map_source_lines_to_addresses():
    p = assemble(" NOP\nL: RET\n")
    assert [(r.line, r.address, r.data) for r in p.records] == [
        (1, 0x2080, b"\xfd"), (2, 0x2081, b"\xf0")]


def test_listing_shows_address_bytes_line_and_source():
    p = assemble("X EQU 1234H\n        LD 1CH,#X\n        DCB 1,2,3,4,5,6,7,8,9,10\n",
                 filename="l.a96")
    lines = p.listing.splitlines()
    assert "SOURCE FILE: l.a96" in lines[0]
    assert any(line.startswith("      =1234") and line.endswith("X EQU 1234H") for line in lines)
    assert "2080  A134121C                2          LD 1CH,#X" in lines
    assert "2084  0102030405060708        3          DCB 1,2,3,4,5,6,7,8,9,10" in lines
    assert "208C  090A" in lines
    assert any(line.split() == ["X", "1234", "EQU"] for line in lines)
    assert lines[-1] == "ASSEMBLY COMPLETE, NO ERRORS FOUND"


def test_listing_marks_include_lines(tmp_path):
    (tmp_path / "k.inc").write_text("K EQU 7\n")
    p = assemble("$INCLUDE(k.inc)\n DCB K\n", base_dir=tmp_path)
    assert any("=1    1  K EQU 7" in line for line in p.listing.splitlines())


def test_intel_hex_round_trip(tmp_path):
    p = assemble(DEMO)
    path = tmp_path / "demo.hex"
    p.to_hex(path)
    assert read_hex(path) == p.image
    ih = IntelHex(str(path))
    assert ih.minaddr() == 0x2080 and ih.maxaddr() == 0x4002


def test_load_into_puts_low_code_in_external_memory():
    # Fetches never come from the register file, so code assembled below 100H must go to
    # the external memory the CPU fetches from.
    p = assemble(" CSEG AT 40H\n LDB 30H,#5AH\n")
    cpu = Cpu()
    p.load_into(cpu)
    cpu.pc = 0x40
    cpu.step()
    assert cpu.read8(0x30) == 0x5A


def test_write_hex_and_read_hex_keep_separate_blocks(tmp_path):
    blocks = [(0x0000, b"\x01\x02"), (0x2080, bytes(range(40))), (0xFFFF, b"\xaa")]
    write_hex(tmp_path / "b.hex", blocks)
    assert read_hex(tmp_path / "b.hex") == blocks


def test_read_hex_of_a_binary_file_names_the_byte_and_its_offset_in_the_file(tmp_path):
    good = tmp_path / "good.hex"
    write_hex(good, [(0, bytes(range(256)) * 100)])  # longer than one decoded chunk
    text = good.read_bytes()
    cut = text.index(b"\n", 50_000) + 1
    bad = tmp_path / "bad.hex"
    bad.write_bytes(text[:cut] + b"\xc3\x28" + text[cut:])
    with pytest.raises(IntelHexError, match=f"byte C3H at offset {cut} is not"):
        read_hex(bad)
