"""record.ring: the shared-memory byte ring between the run loop and its log process."""

from __future__ import annotations

import os

import pytest

from kinteach.record import ring
from kinteach.record.ring import DONE, FAIL_INPUT, FAILED, HEADER, MESSAGE_AT, RUNNING, Ring

pytestmark = pytest.mark.skipif(not ring.usable(), reason="the ring needs x86 and POSIX")


@pytest.fixture
def pair():
    """A producer and a consumer side over one small backing (64 ring bytes), as the writer and
    its log process hold them, but both in this process."""
    backing = ring.create_backing(64)
    p2c_r, p2c_w = os.pipe()
    c2p_r, c2p_w = os.pipe()
    producer = Ring(backing, p2c_w, c2p_r)
    consumer = Ring(backing, c2p_w, p2c_r)
    os.close(backing)
    yield producer, consumer
    producer.close()
    consumer.close()


def test_bytes_come_out_in_order_across_the_wraparound(pair) -> None:
    """Pieces that straddle the end of the ring come out whole and in order, and head - tail
    never exceeds the capacity."""
    producer, consumer = pair
    assert producer.capacity == 64
    sent, got = bytearray(), bytearray()
    for k in range(40):  # 40 pieces of 1..30 bytes: the ring wraps many times
        piece = bytes((k * 7 + i) % 256 for i in range(1 + k % 30))
        producer.publish(piece)
        assert producer.head - producer.tail <= producer.capacity
        sent += piece
        got += consumer.take()
    assert got == sent
    assert consumer.take() == b""  # nothing is taken twice
    assert producer.head == producer.tail == len(sent)


def test_a_publish_larger_than_the_ring_waits_for_the_consumer(pair) -> None:
    """Back-pressure: 1000 bytes through a 64-byte ring arrive in order, taken while the
    producer waits (its ``alive`` callback runs the consumer here)."""
    producer, consumer = pair
    data = bytes(range(256)) * 4
    got = bytearray()
    waits = []

    def alive() -> None:
        waits.append(1)
        got.extend(consumer.take())

    producer.publish(data, alive)
    got += consumer.take()
    assert got == data
    assert len(waits) >= len(data) // 64 - 1  # it did wait for space, repeatedly


def test_alive_may_stop_a_waiting_producer(pair) -> None:
    """A dead consumer (``alive`` raises) stops the publish; what was committed stays."""
    producer, consumer = pair

    def dead() -> None:
        raise RuntimeError("consumer gone")

    with pytest.raises(RuntimeError, match="consumer gone"):
        producer.publish(b"x" * 200, dead)
    assert producer.head == 64  # pieces of half the ring: two fitted before the wait
    assert consumer.take() == b"x" * 64


def test_state_round_trips_and_long_messages_are_cut(pair) -> None:
    """The status area carries state, failure kind and a UTF-8 message, cut to its room."""
    producer, consumer = pair
    assert producer.state() == (RUNNING, 0, "")
    consumer.set_state(FAILED, FAIL_INPUT, "no such folder: /x/é")
    assert producer.state() == (FAILED, FAIL_INPUT, "no such folder: /x/é")
    consumer.set_state(DONE, 0, "y" * 10_000)
    st = producer.state()
    assert st.state == DONE and st.message == "y" * (HEADER - MESSAGE_AT)


def test_a_closed_peer_is_seen_as_gone(pair) -> None:
    """End of file on the doorbell sets ``peer_gone``; a rung doorbell alone does not."""
    producer, consumer = pair
    producer.ring()
    consumer.wait(1.0)
    assert not consumer.peer_gone
    os.close(producer.bell_out)
    producer.bell_out = -1
    consumer.wait(1.0)
    assert consumer.peer_gone
    consumer.close()
    consumer.close()  # idempotent
