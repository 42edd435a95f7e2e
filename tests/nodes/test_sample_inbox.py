"""The mapper's inbox (nodes.sample_inbox), with real CDR batches and no DDS."""

from __future__ import annotations

from rclpy.serialization import serialize_message

from stipp_msgs.msg import Sample as SampleMsg
from stipp_msgs.msg import SampleArray
from stipp_planner.errors import InvalidInputError
from stipp_planner.nodes.sample_cdr import decode_sample_array
from stipp_planner.nodes.sample_inbox import SampleInbox


def sample(x: float) -> SampleMsg:
    return SampleMsg(x=x, y=0.0, value=1.0, noise_variance=0.1)


def test_samples_come_out_in_order_with_their_arrival_and_at_most_limit_at_once() -> None:
    inbox = SampleInbox()
    inbox.put([sample(1.0), sample(2.0)], 10.0)
    inbox.put([sample(3.0)], 11.0)
    assert len(inbox) == 3 and inbox.received == 3
    first = inbox.take(2)
    assert [(m.x, t) for m, t in first] == [(1.0, 10.0), (2.0, 10.0)]
    assert [(m.x, t) for m, t in inbox.take(5)] == [(3.0, 11.0)]
    assert len(inbox) == 0 and inbox.take(5) == [] and inbox.received == 3


def test_batches_are_decoded_in_order_and_a_malformed_one_is_counted() -> None:
    inbox = SampleInbox()
    good = serialize_message(SampleArray(samples=[sample(5.0), sample(6.0)]))
    inbox.put_batch(good, 1.0)
    inbox.put_batch(b"\x00\x01", 2.0)
    inbox.put_batch(good, 3.0)
    assert inbox.batches_queued == 3 and len(inbox) == 0
    problems = inbox.unpack(decode_sample_array)
    assert len(problems) == 1 and isinstance(problems[0], InvalidInputError)
    assert inbox.bad_batches == 1 and inbox.batches_queued == 0
    assert inbox.received == 4
    assert [(m.x, t) for m, t in inbox.take(10)] == [(5.0, 1.0), (6.0, 1.0), (5.0, 3.0),
                                                     (6.0, 3.0)]


def test_a_spent_budget_leaves_later_batches_queued_for_the_next_update() -> None:
    inbox = SampleInbox()
    for k in range(3):
        inbox.put_batch(serialize_message(SampleArray(samples=[sample(float(k))])), float(k))
    # A zero budget still decodes one batch per call, so a queue always drains.
    assert inbox.unpack(decode_sample_array, budget_s=0.0) == []
    assert inbox.batches_queued == 2 and inbox.received == 1 and inbox.unpack_seconds >= 0.0
    inbox.unpack(decode_sample_array, budget_s=0.0)
    inbox.unpack(decode_sample_array)
    assert inbox.batches_queued == 0
    assert [(m.x, t) for m, t in inbox.take(10)] == [(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)]
