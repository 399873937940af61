"""Validated, bounded reading of an MCAP file's records: every CRC checked, every size capped.

``scan_records(f, size, path)`` yields the file's records in order (chunks opened into their
schemas, channels and messages) and checks, as it goes:

- every record's length against ``MAX_RECORD_BYTES`` and the bytes left in the file;
- each chunk: compression ``zstd`` or none; its claimed uncompressed size against
  ``MAX_CHUNK_BYTES`` and ``MAX_CHUNK_RATIO`` times its compressed size (a decompression bomb is
  refused before a byte is inflated); decompression is streaming and stops at the claimed size
  (a frame that inflates further is refused); the uncompressed CRC; the records inside must be
  schemas, channels or messages that end exactly at the chunk's end (anything else is corrupt,
  so garbage is never walked 9 bytes at a time);
- each attachment's CRC, the data section's CRC (``DataEnd``) and the summary's (``Footer``).

kinteach's writer (mcap's, ``enable_crcs``) always computes the chunk, attachment and summary
CRCs, so these must match even when they read 0 (the MCAP spec's "not computed", which here
is a damaged CRC unless the bytes' CRC really is 0); mcap's writer leaves the data-section CRC
at 0, which is accepted as "not computed" (metadata records have no other protection).
The first failure raises ``InputError`` naming the file, the record (its index and byte
offset) and what is wrong.

A file that does not end with the MCAP magic is a truncated (interrupted) write: its records are
read up to the first one that does not fit, which is not an error; ``ScanResult.truncated`` says
so. In a file that ends with the magic the same shortfall is corruption.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, BinaryIO

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    DataEnd,
    Footer,
    Header,
    Message,
    Metadata,
    Schema,
)

from kinteach.errors import InputError

MAGIC = b"\x89MCAP0\r\n"
MAX_RECORD_BYTES = 256 << 20  # one top-level record (a chunk or an attachment), bytes
MAX_CHUNK_BYTES = 32 << 20  # a chunk's uncompressed records; kinteach writes ~256 KiB chunks
MAX_CHUNK_RATIO = 500  # uncompressed / compressed; kinteach's logs measure 3-8
RATIO_SLACK_BYTES = 64 << 10  # tiny chunks may compress above the ratio
# opcodes (MCAP spec)
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
ATTACHMENT, METADATA, DATA_END = 0x09, 0x0C, 0x0F
_IN_CHUNK = (SCHEMA, CHANNEL, MESSAGE)
_U32, _U64 = struct.Struct("<I"), struct.Struct("<Q")
# OverflowError: a length field beyond the address space (a flipped high byte)
_PARSE_ERRORS = (
    struct.error,
    EOFError,
    ValueError,
    OverflowError,
    UnicodeDecodeError,
    IndexError,
    McapError,
)


@dataclass(slots=True)
class ScanResult:
    """What a finished scan found: ``truncated`` when the file has no end (see module)."""

    truncated: bool = False


def _corrupt(path: str, where: str, what: str) -> InputError:
    return InputError(f"corrupt run log: {where}: {what}", path=path)


def scan_records(f: BinaryIO, size: int, path: str, result: ScanResult) -> Iterator[Any]:
    """The records of the MCAP file ``f`` of ``size`` bytes, validated (module docstring);
    ``result.truncated`` is set when the file ends early. InputError on corruption."""

    if f.read(len(MAGIC)) != MAGIC:
        raise InputError("is not an MCAP file (no MCAP magic)", path=path)
    complete = _ends_with_magic(f, size)
    pos = len(MAGIC)
    data_crc = zlib.crc32(MAGIC)
    summary_crc: int | None = None  # running CRC once the summary section starts
    summary_start = 0
    index = 0
    while True:
        where = f"record {index} at byte {pos}"
        head = f.read(9)
        if len(head) < 9:
            if complete:
                raise _corrupt(path, where, "the file ends inside a record header")
            result.truncated = True
            return
        opcode, length = head[0], _U64.unpack_from(head, 1)[0]
        if length > MAX_RECORD_BYTES:
            raise _corrupt(path, where, f"record length {length} exceeds {MAX_RECORD_BYTES}")
        if pos + 9 + length > size - (len(MAGIC) if complete else 0):
            if complete:
                raise _corrupt(path, where, f"record length {length} runs past the end")
            result.truncated = True
            return
        body = f.read(length)
        if len(body) < length:  # the file shrank while being read
            result.truncated = True
            return
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == DATA_END:
            rec = _parse(DataEnd, stream, path, where)
            if rec.data_section_crc not in (0, data_crc):
                raise _corrupt(
                    path,
                    where,
                    f"data section CRC mismatch (stored {rec.data_section_crc:#010x}, "
                    f"computed {data_crc:#010x}): a byte of the log was changed",
                )
            summary_crc = 0
            summary_start = pos + 9 + length
        elif opcode == FOOTER:
            rec = _parse(Footer, stream, path, where)
            if rec.summary_start not in (0, summary_start):
                raise _corrupt(path, where, f"footer summary_start {rec.summary_start} is wrong")
            if rec.summary_start and summary_crc is not None:
                crc = zlib.crc32(body[:16], zlib.crc32(head, summary_crc))
                if crc != rec.summary_crc:
                    raise _corrupt(path, where, "summary section CRC mismatch")
            yield rec
            return
        if opcode == DATA_END:
            pass
        elif summary_crc is None:
            data_crc = zlib.crc32(body, zlib.crc32(head, data_crc))
        else:
            summary_crc = zlib.crc32(body, zlib.crc32(head, summary_crc))
        if opcode == CHUNK:
            try:
                chunk = Chunk.read(stream)
            except _PARSE_ERRORS as e:
                raise _corrupt(path, where, f"unreadable chunk ({e})") from None
            yield from _chunk_records(chunk, path, where)
        elif opcode == ATTACHMENT:
            crc = _U32.unpack_from(body, length - 4)[0] if length >= 4 else 0
            if length < 4 or zlib.crc32(body[:-4]) != crc:
                raise _corrupt(path, where, "attachment CRC mismatch")
            yield _parse(Attachment, stream, path, where)
        elif opcode != DATA_END:
            rec = _read_other(opcode, stream, length, path, where)
            if rec is not None:
                yield rec
        pos += 9 + length
        index += 1


def _ends_with_magic(f: BinaryIO, size: int) -> bool:
    if size < 2 * len(MAGIC):
        return False
    here = f.tell()
    f.seek(size - len(MAGIC))
    tail = f.read(len(MAGIC))
    f.seek(here)
    return tail == MAGIC


def _parse(cls: Any, stream: Any, path: str, where: str) -> Any:
    try:
        return cls.read(stream)
    except _PARSE_ERRORS as e:
        raise _corrupt(path, where, f"unreadable {cls.__name__} ({e})") from None


def _read_other(opcode: int, stream: Any, length: int, path: str, where: str) -> Any:
    cls = {HEADER: Header, SCHEMA: Schema, CHANNEL: Channel, METADATA: Metadata}.get(opcode)
    if opcode == MESSAGE:
        try:
            return Message.read(stream, length)
        except _PARSE_ERRORS as e:
            raise _corrupt(path, where, f"unreadable Message ({e})") from None
    return None if cls is None else _parse(cls, stream, path, where)


def _inflate(chunk: Any, path: str, where: str) -> bytes:
    """The chunk's uncompressed records, bounded (module docstring)."""
    n, m = chunk.uncompressed_size, len(chunk.data)
    if n > MAX_CHUNK_BYTES:
        raise _corrupt(
            path, where, f"chunk claims {n} uncompressed bytes; at most {MAX_CHUNK_BYTES} are read"
        )
    if chunk.compression == "":
        data = chunk.data
    elif chunk.compression == "zstd":
        if n > MAX_CHUNK_RATIO * m + RATIO_SLACK_BYTES:
            raise _corrupt(
                path,
                where,
                f"chunk claims {n} bytes from {m} compressed (ratio above "
                f"{MAX_CHUNK_RATIO}): refused as a decompression bomb",
            )
        try:
            with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data)) as r:
                data = r.read(n + 1)
        except zstandard.ZstdError as e:
            raise _corrupt(path, where, f"chunk does not decompress ({e})") from None
    else:
        raise _corrupt(
            path,
            where,
            f"chunk compression {chunk.compression!r}; kinteach reads zstd or uncompressed chunks",
        )
    if len(data) != n:
        raise _corrupt(
            path, where, f"chunk holds {len(data)}{'+' if len(data) > n else ''} bytes, claims {n}"
        )
    if zlib.crc32(data) != chunk.uncompressed_crc:
        raise _corrupt(
            path,
            where,
            f"chunk CRC mismatch (stored {chunk.uncompressed_crc:#010x}, "
            f"computed {zlib.crc32(data):#010x})",
        )
    return data


def _chunk_records(chunk: Any, path: str, where: str) -> Iterator[Any]:
    data = _inflate(chunk, path, where)
    off, k, n = 0, 0, len(data)
    while off < n:
        at = f"{where}, chunk record {k} at byte {off}"
        if n - off < 9:
            raise _corrupt(path, at, "a partial record header")
        opcode, length = data[off], _U64.unpack_from(data, off + 1)[0]
        if opcode not in _IN_CHUNK:
            raise _corrupt(path, at, f"opcode {opcode:#04x} is not a schema, channel or message")
        if length > n - off - 9:
            raise _corrupt(path, at, f"record length {length} runs past the chunk's end")
        stream = ReadDataStream(io.BytesIO(data[off + 9 : off + 9 + length]))
        if opcode == MESSAGE:
            try:
                yield Message.read(stream, length)
            except _PARSE_ERRORS as e:
                raise _corrupt(path, at, f"unreadable Message ({e})") from None
        else:
            yield _parse(Channel if opcode == CHANNEL else Schema, stream, path, at)
        off += 9 + length
        k += 1
