"""Maps the planner and mapper refuse (issue 25): a non-finite origin, a map off the domain.

Before, an OccupancyGrid with a NaN origin, or in another frame off the domain, was accepted
and turned every sample and pose into ``on_land``.
"""

from __future__ import annotations

import math

import pytest
from nav_msgs.msg import OccupancyGrid

from stipp_contract.errors import InvalidInputError
from stipp_contract.ros_io import occupancy_region

BOUNDS = (0.0, 100.0, 0.0, 100.0)


def grid(x0: float, y0: float, frame: str = "map") -> OccupancyGrid:
    msg = OccupancyGrid()
    msg.header.frame_id = frame
    msg.info.width, msg.info.height, msg.info.resolution = 10, 10, 10.0
    msg.info.origin.position.x, msg.info.origin.position.y = x0, y0
    msg.info.origin.orientation.w = 1.0
    msg.data = [0] * 100
    return msg


@pytest.mark.parametrize("x0,y0", [(math.nan, 0.0), (0.0, math.inf)])
def test_a_non_finite_origin_is_refused(x0: float, y0: float) -> None:
    with pytest.raises(InvalidInputError, match=r"map: origin .* is not finite"):
        occupancy_region(grid(x0, y0), 65, False, bounds=BOUNDS)


def test_a_map_off_the_domain_is_refused_with_its_extent_and_frame() -> None:
    with pytest.raises(InvalidInputError, match=r"map: it covers x \[5000, 5100\], y \[0, 100\] "
                                                r"\(frame 'odom'\), off the survey domain"):
        occupancy_region(grid(5000.0, 0.0, "odom"), 65, False, bounds=BOUNDS)


def test_a_map_on_the_domain_is_kept() -> None:
    region = occupancy_region(grid(-50.0, -50.0), 65, False, bounds=BOUNDS)
    assert region is not None
    occupancy_region(grid(5000.0, 0.0), 65, False)  # no bounds given: not judged
