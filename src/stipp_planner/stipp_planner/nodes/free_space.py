"""Free space of a node: the land mask, cut by the latched ``map`` (nav_msgs/OccupancyGrid).

One rule for the planner (the water its tree may enter) and the mapper (where a sample may
lie), ``docs/graph.md``: without a map, or with ``use_map`` false, the free space is the land
mask (``None``: everywhere); with one, it is the map's free cells intersected with the mask.
Both nodes pass ``land_first``: a simulated world's own mask, when one is set, is the free
space and the map is not read, so planner, mapper and field_sim judge every point of the domain
by one land model (field_sim's ``is_valid``), and a graph survey repeats the headless one. The
map field_sim publishes is square cells resampled from the world's land, which cannot match a
raster's own (often not square) cells everywhere, so intersecting it with the mask made the
mapper reject water the planner took (issue 25). A robot (``land_mask ''``) judges by the map
alone, a point by the cell that contains it. A map that cannot be read is no free space of its
own: the mask stays and the problem is returned for the node to count and log.

Pure: the node passes the map message and the function that reads it
(:func:`stipp_contract.ros_io.occupancy_region`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from stipp_planner.errors import InvalidInputError

__all__ = ["free_space"]


def free_space(land: Any, map_msg: Any, read_map: Callable[..., Any], *, use_map: bool,
               occupied_threshold: int, unknown_is_free: bool, bounds: Sequence[float],
               clearance: float = 0.0,
               land_first: bool = False) -> tuple[Any, InvalidInputError | None]:
    """The region a node treats as free, and the map's problem if it was refused.

    Args:
        land: The land mask's region (``None``: no land).
        map_msg: The latched map, or ``None`` before one arrived.
        read_map: ``(map_msg, occupied_threshold, unknown_is_free, clearance, bounds=...) ->
            Region``; raises :class:`InvalidInputError` on a map it cannot use.
        use_map: Whether the map counts at all.
        occupied_threshold: Map cells above it are blocked [0..100].
        unknown_is_free: Whether unknown cells (-1) and points off the map are free.
        bounds: The survey domain ``(xmin, xmax, ymin, ymax)`` [map units].
        clearance: Distance kept from blocked cells [map units].
        land_first: A land mask, when set, is the free space and the map is not read.

    Returns:
        ``(region, None)``, or ``(land, error)`` when the map was refused.
    """
    if map_msg is None or not use_map or (land_first and land is not None):
        return land, None
    try:
        region = read_map(map_msg, occupied_threshold, unknown_is_free, clearance,
                          bounds=bounds)
    except InvalidInputError as exc:
        return land, exc
    return region.intersect(land), None
