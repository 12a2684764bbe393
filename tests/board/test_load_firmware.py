"""JointBoard.load_firmware never guesses: a str is source text, a file is a Path or file=."""

from pathlib import Path

import pytest

from firmware_emu.asm import AsmError, assemble
from firmware_emu.board import FirmwareError, JointBoard

LD_30H_1 = bytes([0xA1, 0x01, 0x00, 0x30])  # LD 30H, #1


def code_at_reset(board: JointBoard, n: int = 4) -> bytes:
    return bytes(board.chip.memory.data[0x2080:0x2080 + n])


def test_a_one_line_str_is_source_text():
    board = JointBoard()
    program = board.load_firmware("LD 30H, #1")
    assert code_at_reset(board) == LD_30H_1
    assert program.symbols == {}
    board.run_for(1e-5)
    assert board.chip.read16(0x30) == 1


def test_a_str_naming_a_file_is_still_source_and_the_error_says_how_to_load_a_file(tmp_path):
    fw = tmp_path / "fw.a96"
    fw.write_text("        LD 30H, #1\n")
    board = JointBoard()
    with pytest.raises(FirmwareError) as info:
        board.load_firmware(str(fw))
    text = str(info.value)
    assert "<joint firmware>:1:" in text  # the assembler's message, located
    assert f"pass Path({str(fw)!r}) or file={str(fw)!r}" in text
    assert isinstance(info.value.__cause__, AsmError)


@pytest.mark.parametrize("how", ["path", "file_str", "file_path"])
def test_files_are_loaded_by_path_or_file_keyword(tmp_path, how):
    fw = tmp_path / "fw.a96"
    fw.write_text("        LD 30H, #1\n")
    board = JointBoard()
    args = {"path": ((fw,), {}), "file_str": ((), {"file": str(fw)}),
            "file_path": ((), {"file": fw})}[how]
    program = board.load_firmware(*args[0], **args[1])
    assert code_at_reset(board) == LD_30H_1
    assert program.records[0].file == str(fw)


def test_a_hex_file_by_path(tmp_path):
    hexfile = tmp_path / "fw.HEX"
    assemble("        LD 30H, #1\n").to_hex(hexfile)
    board = JointBoard()
    assert board.load_firmware(hexfile) is None
    assert code_at_reset(board) == LD_30H_1


@pytest.mark.parametrize(("args", "kwargs", "message"), [
    ((), {}, "load_firmware takes one firmware"),
    (("NOP",), {"file": "x.a96"}, "load_firmware takes one firmware"),
    ((b"\xa1\x01\x00\x30",), {}, "firmware must be a Program, a Path or ASM-96 source text "
                                 "(str), not bytes"),
    ((), {"file": 3}, "file= must be a path (str or Path), not int"),
    ((Path("no-such-file.hex"),), {}, "firmware file no-such-file.hex does not exist"),
])
def test_wrong_arguments_are_clear_errors(args, kwargs, message):
    with pytest.raises(FirmwareError, match=message.replace("(", r"\(").replace(")", r"\)")):
        JointBoard().load_firmware(*args, **kwargs)


def test_a_folder_and_a_broken_hex_file_are_clear_errors(tmp_path):
    board = JointBoard()
    with pytest.raises(FirmwareError, match="is not a file"):
        board.load_firmware(tmp_path)
    bad = tmp_path / "bad.hex"
    bad.write_text(":00000001FE\nrubbish\n")
    with pytest.raises(FirmwareError, match=f"cannot read Intel HEX file {bad}"):
        board.load_firmware(bad)


def test_an_odd_word_address_reaches_the_board_user_with_its_location():
    with pytest.raises(AsmError) as info:
        JointBoard().load_firmware("        CSEG AT 2080H\n        LD 30H, 1C01H\n")
    assert str(info.value).startswith("<joint firmware>:2:17: error: word operand at odd "
                                      "address 1C01H: the chip ignores bit 0")


def test_a_binary_image_given_as_a_hex_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "image.hex"
    bad.write_bytes(bytes(range(0x80, 0x100)))
    with pytest.raises(FirmwareError, match="not an Intel HEX text file: byte 80H at offset 0"):
        JointBoard().load_firmware(bad)
