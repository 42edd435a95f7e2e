"""The workspace's fallback ``nav2_msgs`` is Nav2's Jazzy definitions, unchanged, and builds.

The expected ids are the git blob ids of the files on ros-navigation/navigation2 branch
``jazzy`` (``git ls-tree jazzy nav2_msgs/action nav2_msgs/msg`` at commit f4108e5b): a byte
changed in the copy, or a copy taken from Kilted (whose NavigateThroughPoses goal is
``nav_msgs/Goals``), fails here.
"""

from __future__ import annotations

import hashlib

import pytest
from stipp_testing import ROOT

NAV2 = ROOT / "src" / "nav2_msgs"
JAZZY_BLOBS = {
    "action/NavigateThroughPoses.action": "898e4540ef797d2e48e6a28fd1df9d4328b7aa2d",
    "action/FollowWaypoints.action": "9b5d8af05f4a76e13ea6bb0ca5c2660c3b477555",
    "msg/MissedWaypoint.msg": "44b2dc3b9ccaecb9e64cf51243160425d49587e8",
}


def git_blob_id(data: bytes) -> str:
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()  # noqa: S324 - git's id


@pytest.mark.parametrize("name", sorted(JAZZY_BLOBS))
def test_definitions_are_nav2_jazzy_byte_for_byte(name: str) -> None:
    assert git_blob_id((NAV2 / name).read_bytes()) == JAZZY_BLOBS[name]


def test_only_those_definitions() -> None:
    files = {p.relative_to(NAV2).as_posix() for p in NAV2.rglob("*") if p.suffix in
             (".msg", ".action", ".srv")}
    assert files == set(JAZZY_BLOBS)


@pytest.mark.ros
def test_the_generated_types_have_the_jazzy_fields() -> None:
    from builtin_interfaces.msg import Duration

    from nav2_msgs.action import FollowWaypoints, NavigateThroughPoses

    goal = NavigateThroughPoses.Goal()
    assert list(goal.get_fields_and_field_types()) == ["poses", "behavior_tree"]
    assert goal.get_fields_and_field_types()["poses"] == "sequence<geometry_msgs/PoseStamped>"
    fb = NavigateThroughPoses.Feedback()
    assert isinstance(fb.estimated_time_remaining, Duration)
    assert {"distance_remaining", "number_of_poses_remaining"} <= set(
        fb.get_fields_and_field_types())
    assert list(FollowWaypoints.Goal.get_fields_and_field_types()) == [
        "number_of_loops", "goal_index", "poses"]
    assert FollowWaypoints.Result.UNKNOWN == 600
