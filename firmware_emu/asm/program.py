"""The result of an assembly: memory image, symbols, listing; Intel HEX in and out.

HEX files are read and written with the ``intelhex`` library.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from intelhex import HexReaderError, IntelHex


@dataclass(frozen=True)
class Record:
    """What one source line produced: its location and bytes (empty if none)."""

    file: str
    line: int
    address: int | None  # location counter at the line (None for lines without one)
    segment: str  # "CSEG", "DSEG" or "RSEG"
    data: bytes
    text: str


def blocks_from_bytes(memory: dict[int, int]) -> list[tuple[int, bytes]]:
    """Contiguous runs of a sparse ``address -> byte`` map, in address order."""
    blocks: list[tuple[int, bytes]] = []
    start = prev = None
    run = bytearray()
    for addr in sorted(memory):
        if prev is not None and addr == prev + 1:
            run.append(memory[addr])
        else:
            if start is not None:
                blocks.append((start, bytes(run)))
            start, run = addr, bytearray([memory[addr]])
        prev = addr
    if start is not None:
        blocks.append((start, bytes(run)))
    return blocks


class Program:
    """An assembled program.

    * ``image``: the emitted bytes as ``[(address, bytes), ...]`` contiguous blocks, sorted;
    * ``symbols``: ``{NAME: value}`` (names in upper case; a SET symbol has its last value);
    * ``listing``: the Intel-style listing text;
    * ``records``: per source line, its address and bytes (for tools that map back to source).
    """

    def __init__(self, image: list[tuple[int, bytes]], symbols: dict[str, int], listing: str,
                 records: list[Record]):
        self.image = image
        self.symbols = symbols
        self.listing = listing
        self.records = records

    def __repr__(self) -> str:
        size = sum(len(b) for _, b in self.image)
        return f"<Program {size} bytes in {len(self.image)} blocks, {len(self.symbols)} symbols>"

    @property
    def memory(self) -> dict[int, int]:
        """The image as a sparse ``{address: byte}`` map."""
        return {addr + i: b for addr, data in self.image for i, b in enumerate(data)}

    def bytes_at(self, address: int, length: int) -> bytes:
        """``length`` emitted bytes from ``address``; raises KeyError where nothing was emitted."""
        memory = self.memory
        missing = [a for a in range(address, address + length) if a not in memory]
        if missing:
            raise KeyError(f"nothing emitted at {missing[0]:04X}H")
        return bytes(memory[a] for a in range(address, address + length))

    def to_intelhex(self) -> IntelHex:
        ih = IntelHex()
        for addr, data in self.image:
            ih.puts(addr, data)
        return ih

    def to_hex(self, path: str | Path) -> None:
        """Write the image as an Intel HEX file."""
        self.to_intelhex().write_hex_file(str(path), write_start_addr=False)

    def load_into(self, cpu) -> None:
        """Program the image into ``cpu``'s code memory.

        The bytes go to the external memory bus whatever the address, as an EPROM programmer
        would put them: instruction fetches never come from the register file, so code placed
        below 100H must land in external memory too.
        """
        for addr, data in self.image:
            cpu.memory.load(addr, data)


def read_hex(path: str | Path) -> list[tuple[int, bytes]]:
    """The contiguous blocks of an Intel HEX file, in address order.

    A file that is not text (a raw binary image, say) raises ``intelhex``'s
    ``HexReaderError`` naming the offending byte, like every other malformed HEX file."""
    try:
        ih = IntelHex(str(path))
    except UnicodeDecodeError as exc:
        # (the exception's offset is within the chunk the text layer decoded: find the file's)
        data = Path(path).read_bytes()
        try:
            data.decode(exc.encoding)
            at = exc.start
        except UnicodeDecodeError as whole:
            at = whole.start
        raise HexReaderError(msg=f"not an Intel HEX text file: byte {data[at]:02X}H at offset "
                                 f"{at} is not {exc.encoding} text") from None
    return [(start, ih.gets(start, end - start)) for start, end in ih.segments()]


def write_hex(path: str | Path, blocks: Iterable[tuple[int, bytes]]) -> None:
    ih = IntelHex()
    for addr, data in blocks:
        ih.puts(addr, bytes(data))
    ih.write_hex_file(str(path), write_start_addr=False)
