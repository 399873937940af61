"""The MCAP container of a run log: output, schemas and channels, records, the file's end.

``McapFile`` owns the output (a path written atomically: a temp file beside it, moved into
place by ``finish``; or a stream), the MCAP writer (zstd chunks of ``CHUNK_SIZE`` bytes), the
schema and channel of each topic (registered at its first message, from
``record.schemas.TOPIC_SCHEMAS``; other topics get ``kinteach.Generic``) and the end time. It
knows nothing of the topics' content.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Mapping
from typing import IO, BinaryIO, cast

from kinteach.fileio import CountingWriter, atomic_output
from kinteach.record.format import META_RUN, META_STATUS, SUMMARY_NAME, run_metadata
from kinteach.record.schemas import GENERIC, TOPIC_SCHEMAS, schema_bytes
from kinteach.version import __version__

#: Bytes of uncompressed messages per chunk. Fixed: the chunking is part of the bytes a run
#: gives (determinism); small enough that closing a log compresses and indexes little.
CHUNK_SIZE = 256 << 10


class McapFile:
    """One MCAP run-log file being written.

    Args:
        target: a path (atomic), ``"-"`` (stdout) or a binary stream (not closed).
        force: overwrite an existing file.
        metadata: the writer's string metadata (``record.format.run_metadata`` adds the
            format's own keys and checks them).
    """

    def __init__(
        self, target: str | os.PathLike[str] | BinaryIO, force: bool, metadata: Mapping[str, str]
    ) -> None:
        from mcap.writer import CompressionType, Writer

        self._stack = contextlib.ExitStack()
        if isinstance(target, str | os.PathLike):
            stream = self._stack.enter_context(atomic_output(target, force=force, mode="wb"))
        else:
            stream = target
        self._out = CountingWriter(stream)
        out = cast(IO[bytes], self._out)  # duck-typed: mcap calls write, tell and flush
        self._mcap = Writer(out, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library=f"kinteach {__version__}")
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.end_ns = 0  # the latest message time
        self._mcap.add_metadata(META_RUN, run_metadata(metadata))

    def attach(self, name: str, media_type: str, data: bytes, ns: int) -> None:
        """An attachment with log time ``ns``."""
        self._mcap.add_attachment(0, ns, name, media_type, data)

    def _channel(self, topic: str) -> int:
        """The topic's channel id, registered (with its schema) on first use."""
        name, schema = TOPIC_SCHEMAS.get(topic, ("kinteach.Generic", GENERIC))
        sid = self._schemas.get(name)
        if sid is None:
            sid = self._mcap.register_schema(name, "jsonschema", schema_bytes(schema))
            self._schemas[name] = sid
        cid = self._mcap.register_channel(topic, "json", sid)
        self._channels[topic] = cid
        return cid

    def add(self, topic: str, ns: int, data: bytes) -> None:
        """One JSON message ``data`` on ``topic`` at log time ``ns``."""
        if ns > self.end_ns:
            self.end_ns = ns
        cid = self._channels.get(topic)
        if cid is None:
            cid = self._channel(topic)
        self._mcap.add_message(cid, ns, data, ns)

    def finish(self, status: str, summary_json: bytes | None) -> None:
        """The summary attachment (if any), the status record, the indexes; the file moved
        into place. On failure the temp file is removed and the error raised."""
        try:
            if summary_json is not None:
                self.attach(SUMMARY_NAME, "application/json", summary_json, self.end_ns)
            self._mcap.add_metadata(
                META_STATUS, {"status": status, "end_time_ns": str(self.end_ns)}
            )
            self._mcap.finish()
            self._out.flush()
        except BaseException:
            self._stack.__exit__(*sys.exc_info())  # removes the temp file
            raise
        self._stack.close()

    def drop(self, error: BaseException) -> None:
        """Leave nothing at a path target (the temp file is removed; a stream gets no end)."""
        self._stack.__exit__(type(error), error, error.__traceback__)
