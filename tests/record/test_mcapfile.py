"""McapFile: channels and schemas once per topic, the end time, a finished or dropped file."""

from __future__ import annotations

from pathlib import Path

from kinteach.record.mcapfile import McapFile


def _records(path: Path):
    from mcap.reader import make_reader

    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        msgs = [(ch.topic, m.log_time) for _s, ch, m in reader.iter_messages(log_time_order=False)]
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return summary, msgs, meta


def test_topics_share_one_schema_and_the_end_time_is_the_latest(tmp_path: Path) -> None:
    """Two unknown topics register one kinteach.Generic schema and a channel each; the status
    record carries the latest message time, however the messages were ordered."""
    path = tmp_path / "f.mcap"
    f = McapFile(path, False, {"robot": "lwr4"})
    f.add("/a", 5_000_000, b'{"x":1}')
    f.add("/b", 2_000_000, b'{"x":2}')
    f.add("/a", 3_000_000, b'{"x":3}')
    f.finish("ok", b"{}")
    summary, msgs, meta = _records(path)
    assert [s.name for s in summary.schemas.values()] == ["kinteach.Generic"]
    assert sorted(c.topic for c in summary.channels.values()) == ["/a", "/b"]
    assert msgs == [("/a", 5_000_000), ("/b", 2_000_000), ("/a", 3_000_000)]
    assert meta["kinteach.status"] == {"status": "ok", "end_time_ns": "5000000"}
    assert meta["kinteach"]["robot"] == "lwr4"


def test_a_dropped_file_leaves_nothing(tmp_path: Path) -> None:
    """``drop`` removes the temp file: no output, nothing beside the target."""
    path = tmp_path / "g.mcap"
    f = McapFile(path, False, {})
    f.add("/a", 0, b"{}")
    f.drop(RuntimeError("bad input"))
    assert list(tmp_path.iterdir()) == []
