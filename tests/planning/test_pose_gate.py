"""The planner's pose admission (planning.pose_gate), without DDS."""

from __future__ import annotations

import pytest

from stipp_planner.planning.pose_gate import POSE_REJECT_REASONS, PoseGate

BOUNDS = (0.0, 100.0, 0.0, 100.0)


def gate(**kw: object) -> PoseGate:
    settings = dict(bounds=BOUNDS, frame_id="map", max_speed=10.0, jump_tolerance=5.0)
    settings.update(kw)
    return PoseGate(**settings)  # type: ignore[arg-type]


def test_every_reason_is_counted_from_zero() -> None:
    g = gate()
    assert g.counts == {f"pose_rejected_{r}": 0 for r in POSE_REJECT_REASONS}


@pytest.mark.parametrize("pose,reason,detail", [
    ((10.0, 10.0, 1.0, "odom"), "wrong_frame_id", "frame_id 'odom', expected 'map'"),
    ((float("nan"), 10.0, 1.0, "map"), "non_finite", "pose (nan, 10.0)"),
    ((150.0, 10.0, 1.0, "map"), "out_of_domain", "outside the domain"),
    ((60.0, 60.0, 1.0, "map"), "on_land", "pose (60, 60) is on land"),
])
def test_static_rules(pose: tuple, reason: str, detail: str) -> None:
    g = gate(is_valid=lambda x, y: x < 50.0)
    verdict = g.admit(*pose)
    assert verdict is not None and verdict[0] == reason and detail in verdict[1]
    assert g.counts[f"pose_rejected_{reason}"] == 1 and g.last is None


def test_time_reversed_and_jump_and_distance() -> None:
    g = gate()
    assert g.admit(10.0, 10.0, 100.0, "map") is None
    assert g.admit(10.0, 20.0, 101.0, "map") is None          # 10 <= 10 * 1 + 5
    assert g.travelled == pytest.approx(10.0)
    verdict = g.admit(10.0, 20.0, 100.5, "map")
    assert verdict is not None and verdict[0] == "time_reversed"
    verdict = g.admit(90.0, 90.0, 102.0, "map")                # 106 > 10 * 1 + 5
    assert verdict == ("jump", "pose (90, 90) is 106.3 map units from the last one, "
                               "1.000 s after it")
    assert g.last is not None and (g.last.x, g.last.y) == (10.0, 20.0)


def test_three_consistent_jumps_are_a_relocalisation() -> None:
    g = gate()
    assert g.admit(10.0, 10.0, 0.0, "map") is None
    assert g.admit(90.0, 90.0, 1.0, "map") is not None
    assert g.admit(91.0, 90.0, 1.1, "map") is not None
    assert g.admit(92.0, 90.0, 1.2, "map") is None
    assert g.relocalised and (g.last.x, g.last.y) == (92.0, 90.0)  # type: ignore[union-attr]
    assert g.travelled == 0.0                                  # the jump is not travel
    assert g.counts["pose_rejected_jump"] == 2
    assert g.admit(93.0, 90.0, 1.3, "map") is None and not g.relocalised


def test_rebuilt_keeps_the_track_and_counts() -> None:
    g = gate()
    g.admit(10.0, 10.0, 5.0, "map")
    g.admit(10.0, 10.0, 6.0, "odom")
    g2 = g.rebuilt(frame_id="odom", bounds=(0.0, 10.0, 0.0, 10.0))
    assert g2.last == g.last and g2.counts["pose_rejected_wrong_frame_id"] == 1
    assert g2.admit(10.0, 10.0, 7.0, "odom") is None           # the new frame and bounds
    assert g2.admit(20.0, 10.0, 8.0, "odom")[0] == "out_of_domain"  # type: ignore[index]
