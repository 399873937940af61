"""record.wire: records between the run loop and its log process, and their replay."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest

from kinteach.record import wire
from kinteach.record.wire import Replayer, StreamError


class Recorder:
    """A stand-in for the synchronous writer: keeps every call the replay makes."""

    def __init__(self, init: dict) -> None:
        self.init = init
        self.calls: list[tuple] = []

    def joint_state(self, t, names, q, qd, tau) -> None:
        self.calls.append(("joint_state", t, names, q, qd, tau))

    def frames(self, t, poses) -> None:
        self.calls.append(("frames", t, poses))

    def ttc(self, t, definition, w) -> None:
        self.calls.append(("ttc", t, definition, w))

    def tube(self, t, frame, dev_t, rad_t, dev_r, rad_r) -> None:
        self.calls.append(("tube", t, frame, dev_t, rad_t, dev_r, rad_r))

    def _write_json(self, topic, ns, data) -> None:
        self.calls.append(("raw", topic, ns, data))

    def _set_summary_json(self, data) -> None:
        self.calls.append(("summary", data))

    def close(self, status) -> None:
        self.calls.append(("close", status))


INIT = {"metadata": {"robot": "x"}, "urdf_text": None, "urdf_name": "robot.urdf"}


def define(sid: int, key: tuple) -> bytes:
    return wire.record(wire.DEFINE, wire.SID.pack(sid) + wire.key_json(key))


def floats(sid: int, *values: float) -> bytes:
    return wire.float_record(len(values)).pack(sid, 8 * len(values), *values)


def stream() -> bytes:
    """An INIT, two structures and their calls, a RAW message, a summary and a CLOSE."""
    sid_js, sid_fr = wire.FIRST_STRUCTURE, wire.FIRST_STRUCTURE + 1
    raw_head = wire.RAW_HEAD.pack(7_000_000, 5)
    return b"".join([
        wire.record(wire.INIT, json.dumps(INIT).encode()),
        define(sid_js, ("joint_state", ("a", "b"), 2, 2, 1)),
        floats(sid_js, 0.01, 1.0, 2.0, 3.0, 4.0, 5.0),
        define(sid_fr, ("frames", (("ee", 3, 4, 3, -1),))),
        floats(sid_fr, 0.02, *range(10)),
        wire.record(wire.RAW, raw_head + b"/note" + b'{"k":1}'),
        wire.record(wire.SUMMARY, b'{"steps":2}'),
        wire.record(wire.CLOSE, b"ok"),
    ])  # fmt: skip


def test_a_stream_replays_as_the_calls_that_made_it() -> None:
    """Each structure's floats come back as the call of its key; RAW, SUMMARY and CLOSE reach
    the writer as they were sent; feed returns the CLOSE status."""
    r = Replayer(Recorder)
    assert r.feed(stream()) == "ok"
    assert r.writer.init == INIT
    assert r.writer.calls == [
        ("joint_state", 0.01, ("a", "b"), (1.0, 2.0), (3.0, 4.0), (5.0,)),
        ("frames", 0.02, {"ee": ((0.0, 1.0, 2.0), (3.0, 4.0, 5.0, 6.0), (7.0, 8.0, 9.0), None)}),
        ("raw", "/note", 7_000_000, b'{"k":1}'),
        ("summary", b'{"steps":2}'),
        ("close", "ok"),
    ]


def test_records_split_anywhere_between_feeds_give_the_same_calls() -> None:
    """Bytes may arrive in any pieces (the ring hands over whatever was published)."""
    data = stream()
    whole = Replayer(Recorder)
    whole.feed(data)
    for cut in range(1, len(data), 7):
        r = Replayer(Recorder)
        assert r.feed(data[:cut]) is None or cut == len(data)
        assert r.feed(data[cut:]) == "ok"
        assert r.writer.calls == whole.writer.calls
    r = Replayer(Recorder)  # one byte at a time
    results = [r.feed(data[i : i + 1]) for i in range(len(data))]
    assert results[-1] == "ok" and results[:-1] == [None] * (len(data) - 1)
    assert r.writer.calls == whole.writer.calls


def test_floats_round_trip_bit_for_bit() -> None:
    """float64 values, -0.0, subnormals, inf and NaN come back with the same bits."""
    values = (-0.0, 5e-324, 1.0 / 3.0, -1.7976931348623157e308, math.inf, math.nan, 0.1)
    sid = wire.FIRST_STRUCTURE
    data = (wire.record(wire.INIT, json.dumps(INIT).encode())
            + define(sid, ("ttc", "T1", len(values))) + floats(sid, 2.5, *values))  # fmt: skip
    r = Replayer(Recorder)
    r.feed(data)
    (_, t, definition, w), = r.writer.calls  # fmt: skip
    assert (t, definition) == (2.5, "T1")
    assert np.array(w).tobytes() == np.array(values).tobytes()


def test_optional_parts_of_a_tube_key_select_the_values() -> None:
    """A tube key says which of deviation_r and radius_r were sent."""
    sid = wire.FIRST_STRUCTURE
    data = wire.record(wire.INIT, json.dumps(INIT).encode())
    data += define(sid, ("tube", "ee", False, True)) + floats(sid, 0.0, 0.01, 0.05, 0.3)
    data += define(sid + 1, ("tube", "ee", True, False)) + floats(sid + 1, 0.0, 0.01, 0.05, 0.2)
    r = Replayer(Recorder)
    r.feed(data)
    assert r.writer.calls == [
        ("tube", 0.0, "ee", 0.01, 0.05, None, 0.3),
        ("tube", 0.0, "ee", 0.01, 0.05, 0.2, None),
    ]


def test_an_abort_stops_the_replay_and_keeps_the_rest() -> None:
    r = Replayer(Recorder)
    data = wire.record(wire.INIT, json.dumps(INIT).encode()) + wire.record(wire.ABORT, b"")
    assert r.feed(data + wire.record(wire.CLOSE, b"ok")) == "<abort>"
    assert r.writer.calls == []


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (wire.record(wire.CLOSE, b"ok"), "record before INIT"),
        (wire.record(wire.INIT, b"{}") * 2, "second INIT"),
        (wire.record(wire.INIT, b"{}") + wire.record(9, b""), "unknown record code 9"),
        (wire.record(wire.INIT, b"{}") + floats(99, 1.0), "unknown structure 99"),
        (
            wire.record(wire.INIT, b"{}")
            + define(16, ("ttc", "T1", 1))
            + struct.pack("<II", 16, 12)
            + b"\0" * 12,
            "unknown structure 16",
        ),
        (wire.record(wire.INIT, b"{}") + define(16, ("mystery", 1)), "unknown structure kind"),
    ],
    ids=["before-init", "second-init", "bad-code", "undefined-id", "torn-floats", "bad-kind"],
)
def test_a_stream_the_producer_never_sends_is_an_error(data: bytes, message: str) -> None:
    """Bad input raises StreamError naming what was wrong (never a silent skip)."""
    with pytest.raises(StreamError, match=message):
        Replayer(Recorder).feed(data)


def test_structure_keys_are_ascii_json_of_any_string() -> None:
    """Keys round-trip through JSON whatever their strings hold."""
    key = ("frames", (('é\n"x', 3, 4, -1, -1),))
    raw = wire.key_json(key)
    raw.decode("ascii")
    assert json.loads(raw) == [["frames"][0], [['é\n"x', 3, 4, -1, -1]]]
