"""tools/asm96.py and tools/dis96.py, run as a user runs them."""

import subprocess
import sys
from pathlib import Path

from intelhex import IntelHex

ROOT = Path(__file__).resolve().parents[2]


def run(tool: str, *args, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "tools" / tool), *map(str, args)],
                          cwd=cwd, capture_output=True, text=True, timeout=120)


GOOD = """$INCLUDE(8x9xbh.inc)
        CSEG AT 2080H
START:  LD SP,#0100H
        LDB AD_COMMAND,#8
LOOP:   JBS IOS1,IOS1_T1_OVF,LOOP
        BR LOOP
"""


def test_asm96_writes_hex_and_listing(tmp_path):
    (tmp_path / "prog.a96").write_text(GOOD)
    r = run("asm96.py", "prog.a96", "-o", "out.hex", "--list", "out.lst", cwd=tmp_path)
    assert (r.returncode, r.stderr) == (0, "")
    ih = IntelHex(str(tmp_path / "out.hex"))
    assert ih.segments() == [(0x2080, 0x208C)]
    assert ih.tobinstr(0x2080, 0x208B) == bytes.fromhex("A1000118 B10802 3D16FD 27FB")
    listing = (tmp_path / "out.lst").read_text()
    assert "2080  A1000118" in listing and "START:  LD SP,#0100H" in listing


def test_asm96_default_output_name(tmp_path):
    (tmp_path / "prog.a96").write_text(" NOP\n")
    assert run("asm96.py", "prog.a96", cwd=tmp_path).returncode == 0
    assert (tmp_path / "prog.hex").is_file()


def test_asm96_reports_every_error_and_writes_nothing(tmp_path):
    (tmp_path / "bad.a96").write_text(" NOP\n LD 1DH,#1\n FROB\n JE 3000H\n")
    r = run("asm96.py", "bad.a96", "-o", "bad.hex", "--list", "bad.lst", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stdout == ""
    assert r.stderr.splitlines() == [
        "bad.a96:2:5: error: misaligned word register 1DH (word registers are even)",
        "bad.a96:3:2: error: unknown mnemonic or directive 'FROB'",
        "bad.a96:4:5: error: branch out of range: JE to 3000H needs displacement +3961, "
        "beyond -128..+127",
    ]
    assert "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.a96"]


def test_asm96_error_in_an_include_names_the_include(tmp_path):
    (tmp_path / "defs.inc").write_text("X EQU\n")
    (tmp_path / "m.a96").write_text("$INCLUDE(defs.inc)\n")
    r = run("asm96.py", "m.a96", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr.strip().endswith("defs.inc:1:6: error: EQU needs a value")
    assert not (tmp_path / "m.hex").exists()


def test_asm96_include_path_option(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "k.inc").write_text("K EQU 7\n")
    (tmp_path / "m.a96").write_text("$INCLUDE(k.inc)\n DCB K\n")
    assert run("asm96.py", "m.a96", cwd=tmp_path).returncode == 1
    assert run("asm96.py", "m.a96", "-I", "lib", cwd=tmp_path).returncode == 0
    assert IntelHex(str(tmp_path / "m.hex"))[0x2080] == 7


def test_asm96_missing_source_is_a_clean_error(tmp_path):
    r = run("asm96.py", "nothere.a96", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr.startswith("nothere.a96:0:0: error: cannot read source")
    assert "Traceback" not in r.stderr


def test_dis96_output_reassembles_to_the_same_hex(tmp_path):
    (tmp_path / "prog.a96").write_text(GOOD + "        CSEG AT 3000H\n        DCB 0FEH,4,1\n")
    assert run("asm96.py", "prog.a96", cwd=tmp_path).returncode == 0
    r = run("dis96.py", "prog.hex", cwd=tmp_path)
    assert r.returncode == 0
    assert "JBS 16H,5,2087H" in r.stdout and "DCB 0FEH" in r.stdout
    (tmp_path / "again.a96").write_text(r.stdout)
    assert run("asm96.py", "again.a96", cwd=tmp_path).returncode == 0
    assert (tmp_path / "again.hex").read_text() == (tmp_path / "prog.hex").read_text()


def test_dis96_bad_file_is_a_clean_error(tmp_path):
    (tmp_path / "junk.hex").write_text("this is not intel hex\n")
    r = run("dis96.py", "junk.hex", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr.startswith("dis96: error: cannot read junk.hex")
    assert "Traceback" not in r.stderr


def test_dis96_given_a_binary_image_names_the_first_byte_that_is_not_text(tmp_path):
    (tmp_path / "image.bin").write_bytes(b":0400\n" + bytes([0xFF, 0xFE, 0x00]))
    r = run("dis96.py", "image.bin", cwd=tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "not an Intel HEX text file: byte FFH at offset 6" in r.stderr
