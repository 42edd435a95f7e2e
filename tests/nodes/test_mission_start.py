"""The planner's mission start (nodes.mission_start), without DDS."""

from __future__ import annotations

from stipp_planner.nodes.mission_start import MissionStart


def test_a_set_parameter_is_the_mission_start_and_a_pose_does_not_move_it() -> None:
    ms = MissionStart(100.0, sim_time=False)
    assert ms.value == 100.0 and ms.survey_time(130.0) == 30.0
    assert not ms.first_pose(500.0)
    assert ms.value == 100.0


def test_on_simulated_time_survey_time_is_ros_time() -> None:
    ms = MissionStart(-1.0, sim_time=True)
    assert ms.value == 0.0 and ms.survey_time(42.0) == 42.0
    assert not ms.first_pose(5.0)


def test_on_a_wall_clock_robot_the_first_pose_starts_the_mission() -> None:
    ms = MissionStart(-1.0, sim_time=False)
    assert ms.value is None and ms.start == 0.0 and ms.survey_time(7.0) == 7.0
    assert ms.first_pose(1000.0)
    assert ms.value == 1000.0 and ms.survey_time(1010.0) == 10.0
    assert not ms.first_pose(2000.0)
    assert ms.value == 1000.0


def test_setting_the_parameter_negative_again_re_arms_it() -> None:
    ms = MissionStart(-1.0, sim_time=False)
    ms.first_pose(1000.0)
    assert not ms.update(50.0, False)
    assert ms.value == 50.0
    assert ms.update(-1.0, False)  # re-armed: the next pose starts the mission
    assert ms.value is None
    assert ms.first_pose(3000.0) and ms.value == 3000.0
    assert not ms.update(-1.0, False)  # still negative: the first pose stays
    assert ms.value == 3000.0
    assert not ms.update(-1.0, True) and ms.value == 0.0  # simulated time: never re-armed
