"""Bag I/O for recorded surveys: rosbag2 with MCAP storage, ROS-free.

* :mod:`~stipp_planner.bag.writer`: :class:`BagWriter`, raw CDR in, small chunks flushed at
  least every second so a crash loses little.
* :mod:`~stipp_planner.bag.reader`: :class:`BagReader`, our bags and ``ros2 bag record -s
  mcap`` ones, truncated files (every complete chunk), bags without ``metadata.yaml``, and
  several splits or folders of one survey merged.
* :mod:`~stipp_planner.bag.survey`: a recording's samples, ground truth, kernel and path as
  arrays (for ``stipp_planner evaluate`` and ``replay``).
* :mod:`~stipp_planner.bag.typestore`: ROS 2 Jazzy types plus ``stipp_msgs``.

Reference: the survey of Booth & Carpin, Section V, recorded through the node graph (issue 7).
"""

from __future__ import annotations

from typing import Any

from stipp_planner.bag.reader import BagMessage, BagReader, BagTopic, FileReport
from stipp_planner.bag.typestore import stipp_typestore
from stipp_planner.bag.writer import BagWriter, QosSpec, next_split_path

_SURVEY_NAMES = ("SurveyRecording", "load_survey", "survey_hyperparameters")


def __getattr__(name: str) -> Any:
    # The survey helpers need stipp_planner.gp (and so torch, ~3 s to import); the recorder
    # does not, so they load on first use.
    if name in _SURVEY_NAMES:
        from stipp_planner.bag import survey

        return getattr(survey, name)
    raise AttributeError(f"module 'stipp_planner.bag' has no attribute {name!r}")

__all__ = [
    "BagMessage",
    "BagReader",
    "BagTopic",
    "BagWriter",
    "FileReport",
    "QosSpec",
    "SurveyRecording",
    "load_survey",
    "next_split_path",
    "stipp_typestore",
    "survey_hyperparameters",
]
