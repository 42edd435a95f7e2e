"""The duplicate memory of :class:`stipp_planner.nodes.common.SampleGate` (packed keys)."""

from __future__ import annotations

from stipp_planner.nodes.common import SampleGate


def gate() -> SampleGate:
    return SampleGate(bounds=(-10.0, 10.0, -10.0, 10.0), frame_id="map", mission_start=100.0)


def test_a_resent_sample_is_a_duplicate_and_a_moved_one_is_not() -> None:
    g = gate()
    assert g.admit(1.0, 2.0, 150.0, 0.5, 0.01, "map", 200.0) is None
    again = g.admit(1.0, 2.0, 150.0, 9.9, 0.02, "map", 200.0)
    assert again is not None and again[0] == "duplicate"
    assert again[1] == "a sample at (1, 2, t=150.000) was already accepted"
    assert g.admit(1.0, 2.0 + 1e-12, 150.0, 0.5, 0.01, "map", 200.0) is None
    assert g.admit(1.0, 2.0, 150.000000001, 0.5, 0.01, "map", 200.0) is None
    assert g.admit(0.0, 0.0, 150.0, 0.5, 0.01, "map", 200.0) is None
    assert g.admit(-0.0, 0.0, 150.0, 0.5, 0.01, "map", 200.0)[0] == "duplicate"
    assert (g.counts["accepted"], g.counts["duplicate"]) == (4, 2)


def test_forget_before_forgets_only_older_keys() -> None:
    g = gate()
    for t in (110.0, 120.0, 130.0):
        assert g.admit(1.0, 1.0, t, 0.5, 0.01, "map", 200.0) is None
    g.forget_before(120.0)
    assert g.admit(1.0, 1.0, 110.0, 0.5, 0.01, "map", 200.0) is None  # forgotten: admitted
    assert g.admit(1.0, 1.0, 120.0, 0.5, 0.01, "map", 200.0)[0] == "duplicate"
    assert g.admit(1.0, 1.0, 130.0, 0.5, 0.01, "map", 200.0)[0] == "duplicate"
