"""The run-log format's names: format id and version, metadata records, statuses, log time.

A run log starts with the metadata record ``META_RUN`` (``run_metadata``) and ends with
``META_STATUS`` (``status`` in ``STATUSES``, ``end_time_ns``); the run summary is the attachment
``SUMMARY_NAME``. Log time is sim time in integer nanoseconds (``time_ns``). See
``kinteach.record``'s package docstring for the topics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from kinteach.version import __version__

FORMAT = "kinteach.runlog"
FORMAT_VERSION = "1.0"
STATUSES = ("ok", "interrupted", "diverged", "failed")
META_RUN = "kinteach"  # metadata record written at the start: format, version, user metadata
META_STATUS = "kinteach.status"  # metadata record written at close: status, end time
SUMMARY_NAME = "summary.json"


def run_metadata(metadata: Mapping[str, str]) -> dict[str, str]:
    """The ``kinteach`` metadata record: format fields, then the user's keys sorted.

    Raises ValueError for a key or value that is not a string and for a reserved key."""
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "kinteach_version": __version__}
    for k, v in metadata.items():
        if not isinstance(k, str) or not isinstance(v, str):
            raise ValueError(f"run-log metadata must map str to str; {k!r}: {v!r}")
        if k in meta:
            raise ValueError(f"run-log metadata key {k!r} is reserved")
    return {**meta, **dict(sorted(metadata.items()))}


def time_ns(t: float) -> int:
    """Sim time t (s, finite, >= 0) as integer nanoseconds."""
    if not (t >= 0.0 and math.isfinite(t)):
        raise ValueError(f"log time must be a finite number of seconds >= 0, got {t}")
    return round(t * 1e9)
