"""The one MCAP reader: records of an MCAP file, read in a stream, every CRC the file has
checked (chunks, attachments, the data section, the summary section).

An edge that touches files, like the writer. Everything wrong with a file -- not a regular
file, empty, foreign, truncated, a flipped bit, a record longer than the file -- is one
:class:`~fastplan_cli.errors.UsageError` line naming the file and what is wrong.

Formats are those of the MCAP specification (mcap.dev/spec): the magic, then records of
``opcode u8, length u64, body``; strings ``u32 length + UTF-8``; maps ``u32 byte length +
entries``. Messages are parsed straight from each decompressed chunk; the mcap package's reader
costs about 30 us a message in pure Python.
"""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass

from .. import files
from ..errors import UsageError
from ..files import display

MAGIC = b"\x89MCAP0\r\n"
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
CHUNK_INDEX, ATTACHMENT, ATTACHMENT_INDEX, STATISTICS, METADATA, METADATA_INDEX, DATA_END = \
    0x08, 0x09, 0x0A, 0x0B, 0x0C, 0x0D, 0x0F
FOOTER_BYTES = 1 + 8 + 8 + 8 + 4
# A chunk's stated uncompressed size above this is refused before decompressing (the writer's
# chunks are 1 MiB): a corrupt size must not allocate gigabytes.
MAX_CHUNK_BYTES = 1 << 28
READ_BLOCK = 1 << 20

_REC = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQQ")


class McapFormatError(Exception):
    """What is wrong with the bytes (turned into a UsageError naming the file)."""


def path_text(path) -> str:
    return display(path)


def open_regular(path, what: str = "plan"):
    """Open ``path`` for binary reading if it is a regular file, else raise UsageError (a
    FIFO or a device is refused before anything is read)."""
    try:
        return files.open_regular(path)
    except files.Unreadable as exc:
        raise UsageError(f"{display(path)}: cannot read {what}: {exc}") from None


class Body:
    """A cursor over one record's body."""

    __slots__ = ("b", "pos")

    def __init__(self, b, pos: int = 0):
        self.b = b
        self.pos = pos

    def need(self, n: int):
        if self.pos + n > len(self.b):
            raise McapFormatError("a record is shorter than its fields")

    def u(self, fmt: str):
        s = struct.calcsize(fmt)
        self.need(s)
        v = struct.unpack_from(fmt, self.b, self.pos)
        self.pos += s
        return v[0] if len(v) == 1 else v

    def raw(self, n: int) -> bytes:
        self.need(n)
        v = bytes(self.b[self.pos:self.pos + n])
        self.pos += n
        return v

    def string(self) -> str:
        try:
            return self.raw(self.u("<I")).decode("utf-8")
        except UnicodeDecodeError:
            raise McapFormatError("a string is not UTF-8") from None

    def strings_map(self) -> dict:
        end = self.pos + 4 + self.u("<I")
        if end > len(self.b):
            raise McapFormatError("a map is longer than its record")
        out = {}
        while self.pos < end:
            k = self.string()
            out[k] = self.string()
        return out


@dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str


@dataclass(frozen=True)
class ChunkIndex:
    start_ns: int
    end_ns: int
    offset: int
    length: int


def schema_record(body) -> Schema:
    c = Body(body)
    return Schema(c.u("<H"), c.string(), c.string(), c.raw(c.u("<I")))


def channel_record(body) -> Channel:
    c = Body(body)
    cid, sid = c.u("<H"), c.u("<H")
    topic, enc = c.string(), c.string()
    c.strings_map()
    return Channel(cid, sid, topic, enc)


def header_library(body) -> str:
    c = Body(body)
    c.string()
    return c.string()


def attachment_record(body) -> tuple[str, bytes]:
    """(name, data) of an Attachment record, its CRC checked (of every field before it)."""
    c = Body(body)
    c.u("<QQ")
    name = c.string()
    c.string()
    data = c.raw(c.u("<Q"))
    end = c.pos
    crc = c.u("<I")
    if crc and zlib.crc32(body[:end]) != crc:
        raise McapFormatError(f"attachment {name!r} fails its CRC (the file is corrupt)")
    return name, data


def metadata_record(body) -> tuple[str, dict]:
    c = Body(body)
    return c.string(), c.strings_map()


def chunk_records(body, max_bytes: int = MAX_CHUNK_BYTES):
    """The decompressed records of a Chunk record, its CRC checked."""
    c = Body(body)
    _start, _end, size, crc = c.u("<QQQI")
    compression = c.string()
    data = c.raw(c.u("<Q"))
    if size > max_bytes:
        raise McapFormatError(f"a chunk claims {size} bytes uncompressed, over the "
                              f"{max_bytes} byte limit")
    try:
        if compression == "zstd":
            import zstandard
            data = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == "lz4":
            import lz4.frame
            data = lz4.frame.decompress(data)
        elif compression:
            raise McapFormatError(f"a chunk uses compression {compression!r}, not zstd, lz4 or "
                                  "none")
    except McapFormatError:
        raise
    except Exception as exc:  # noqa: BLE001 - any decompressor failure is a corrupt chunk
        raise McapFormatError(f"a chunk does not decompress ({type(exc).__name__}: "
                              f"{str(exc)[:80]})") from None
    if len(data) != size:
        raise McapFormatError(f"a chunk holds {len(data)} bytes, not the {size} it states")
    if crc and zlib.crc32(data) != crc:
        raise McapFormatError("a chunk fails its CRC (the file is corrupt)")
    return data


def inner_records(data):
    """(opcode, body) of the records in decompressed chunk bytes."""
    pos, end = 0, len(data)
    mv = memoryview(data)
    while pos < end:
        if pos + 9 > end:
            raise McapFormatError("a chunk ends inside a record")
        op, length = _REC.unpack_from(data, pos)
        pos += 9
        if pos + length > end:
            raise McapFormatError("a record inside a chunk is longer than the chunk")
        yield op, mv[pos:pos + length]
        pos += length


def message_fields(body) -> tuple[int, int, bytes]:
    """(channel id, log_time, data) of a Message record."""
    if len(body) < 22:
        raise McapFormatError("a message record is shorter than its fields")
    cid, _seq, log_time, _pub = _MSG.unpack_from(body, 0)
    return cid, log_time, bytes(body[22:])


class Records:
    """The records of an MCAP file in order: data section, then summary; chunks opened
    (:func:`chunk_records`) so that their inner records come in place of the chunk. The data
    section's CRC (when the file has one) is checked on reaching DataEnd, the summary's on
    reaching the footer."""

    def __init__(self, f, size: int):
        self.f = f
        self.size = size
        self.library = ""

    def _read(self, n: int) -> bytes:
        b = self.f.read(n)
        if len(b) != n:
            raise McapFormatError("the file is truncated (it ends inside a record)")
        return b

    def __iter__(self):
        f = self.f
        magic = f.read(8)
        if len(magic) < 8 and MAGIC.startswith(magic):
            raise McapFormatError("the file is empty or truncated (no MCAP magic)" if magic
                                  else "the file is empty")
        if magic != MAGIC:
            raise McapFormatError("not an MCAP file (no MCAP magic at its start)")
        crc = zlib.crc32(magic)
        summary_crc = None
        pos = 8
        while True:
            head = f.read(9)
            if len(head) < 9:
                raise McapFormatError("the file is truncated (no footer)")
            op, length = _REC.unpack(head)
            if length > self.size - pos - 9:
                raise McapFormatError(f"a record (opcode 0x{op:02x}) claims {length} bytes, "
                                      "more than the file holds (truncated or corrupt)")
            body = self._read(length)
            pos += 9 + length
            if op == DATA_END:
                stated = Body(body).u("<I")
                if stated and stated != crc:
                    raise McapFormatError("the data section fails its CRC (the file is "
                                          "corrupt)")
                summary_crc = zlib.crc32(b"")
                continue
            if op == FOOTER:
                if summary_crc is None:
                    raise McapFormatError("the file has no DataEnd record (truncated or "
                                          "corrupt)")
                self._footer(body, head, summary_crc)
                return
            if summary_crc is None:
                crc = zlib.crc32(body, zlib.crc32(head, crc))
            else:
                summary_crc = zlib.crc32(body, zlib.crc32(head, summary_crc))
                continue          # the summary repeats what the data section held
            if op == HEADER:
                self.library = header_library(body)
            elif op == CHUNK:
                yield from inner_records(chunk_records(body))
            else:
                yield op, memoryview(body)

    def _footer(self, body, head, summary_crc):
        c = Body(body)
        summary_start, _offsets, stated = c.u("<QQI")
        if stated and summary_start:
            if zlib.crc32(bytes(body[:16]), zlib.crc32(head, summary_crc)) != stated:
                raise McapFormatError("the summary section fails its CRC (the file is "
                                      "corrupt)")
        if self.f.read(8) != MAGIC:
            raise McapFormatError("the file is truncated or corrupt (no MCAP magic at its "
                                  "end)")


def file_size(f) -> int:
    return os.fstat(f.fileno()).st_size


def summary_records(f, size: int):
    """(opcode, body) of the summary section's records, the summary CRC checked; empty when
    the file has no summary."""
    if size < 8 + FOOTER_BYTES + 8:
        raise McapFormatError("the file is too short for an MCAP file" if size else
                              "the file is empty")
    f.seek(0)
    if f.read(8) != MAGIC:
        raise McapFormatError("not an MCAP file (no MCAP magic at its start)")
    f.seek(size - 8 - FOOTER_BYTES)
    footer = f.read(FOOTER_BYTES + 8)
    if footer[-8:] != MAGIC:
        raise McapFormatError("the file is truncated or corrupt (no MCAP magic at its end)")
    op, length, start, _offsets, stated = struct.unpack("<BQQQI", footer[:-8])
    if op != FOOTER or length != FOOTER_BYTES - 9:
        raise McapFormatError("the file has no MCAP footer (truncated or corrupt)")
    end = size - 8 - FOOTER_BYTES
    if start == 0:
        return []
    if not 8 <= start <= end:
        raise McapFormatError("the footer points outside the file (corrupt)")
    f.seek(start)
    data = f.read(end - start)
    if stated and zlib.crc32(footer[:FOOTER_BYTES - 4], zlib.crc32(data)) != stated:
        raise McapFormatError("the summary section fails its CRC (the file is corrupt)")
    out = []
    pos = 0
    while pos < len(data):
        if pos + 9 > len(data):
            raise McapFormatError("the summary section ends inside a record")
        op, length = _REC.unpack_from(data, pos)
        if pos + 9 + length > len(data):
            raise McapFormatError("a summary record is longer than the summary")
        out.append((op, memoryview(data)[pos + 9:pos + 9 + length]))
        pos += 9 + length
    return out


def chunk_index(body) -> ChunkIndex:
    c = Body(body)
    start, end, offset, length = c.u("<QQQQ")
    return ChunkIndex(start, end, offset, length)


def read_record_at(f, size: int, offset: int, length: int, opcode: int):
    """The body of the record of ``opcode`` at ``offset`` (from an index in the summary)."""
    if offset + length > size or length < 9:
        raise McapFormatError("an index in the summary points outside the file (corrupt)")
    f.seek(offset)
    data = f.read(length)
    op, n = _REC.unpack_from(data, 0)
    if op != opcode or n != length - 9:
        raise McapFormatError("an index in the summary points at the wrong record (corrupt)")
    return memoryview(data)[9:]


def fail(path, exc: Exception) -> UsageError:
    """The one-line error for an unreadable plan."""
    if isinstance(exc, McapFormatError):
        return UsageError(f"{path_text(path)}: {exc}")
    if isinstance(exc, OSError):
        return UsageError(f"{path_text(path)}: cannot read plan: {exc.strerror or exc}")
    return UsageError(f"{path_text(path)}: not a readable MCAP plan ({type(exc).__name__})")
