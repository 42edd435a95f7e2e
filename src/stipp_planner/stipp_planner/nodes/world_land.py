"""Land masks of the simulator's worlds, named by the ``land_mask`` parameter.

``land_mask: ocean`` is the land of the simulated ocean scenario and ``land_mask:
netcdf:PATH#VARIABLE[@bbox]`` that of a raster ``field_sim`` reads (``scenario:=netcdf``); the
planner, mapper and coverage nodes of a simulated graph use them so that they plan and admit
samples against exactly the land field_sim drives on (the headless runner's check, so a lockstep
survey repeats the headless one). Both build the world with the simulator's one world factory
(:func:`stipp_field_sim.worlds.make_world`), which the robot side does not depend on: it is
imported here, inside functions and only for these two names, and without it they fail with a
:class:`~stipp_planner.errors.ConfigError` that says so (``tests/lint/test_robot_side_imports.py``
holds the nodes to imports of the simulator inside functions). On a robot, land and obstacles
come as a latched ``nav_msgs/OccupancyGrid`` on ``map`` (``use_map``), and ``land_mask`` stays
``""``.
"""

from __future__ import annotations

from importlib.util import find_spec
from typing import Any

from stipp_planner.errors import ConfigError, InvalidInputError
from stipp_planner.planning.safe_water import water_predicate

__all__ = ["RasterWater", "land_mask", "planning_water"]


def _require_simulator(name: str) -> None:
    """Refuse a land mask of a simulated world when the simulator is not installed."""
    if find_spec("stipp_field_sim") is None:
        raise ConfigError(
            f"land_mask {name!r} is the land of a simulated world and needs the "
            "stipp_field_sim package, which is not installed; on a robot leave land_mask '' "
            "and publish land and obstacles as a latched nav_msgs/OccupancyGrid on 'map'")


class RasterWater:
    """Water of a user's raster as a point predicate; ``field`` is kept for the planner's buffer.

    The planner plans on :func:`~stipp_planner.planning.safe_water.water_predicate` of
    ``field`` (a quarter step clear of land, as ``survey --netcdf`` does), while samples and
    poses are checked against the land itself.
    """

    def __init__(self, field: Any) -> None:
        self.field = field

    def __call__(self, x: float, y: float) -> bool:
        """Whether ``(x, y)`` is inside the raster's domain and on water."""
        return bool(self.field.is_valid(float(x), float(y)))


def planning_water(is_valid: Any, step_length: float) -> Any:
    """The tree's predicate: a raster's buffered water for :class:`RasterWater`, else as given."""
    if isinstance(is_valid, RasterWater):
        return water_predicate(is_valid.field, step_length)
    return is_valid


def land_mask(name: str, clearance: float = 0.0) -> Any:
    """The free space a ``land_mask`` parameter names.

    Args:
        name: ``""`` (no land), ``"ocean"`` (the default ocean scenario's land cells) or
            ``"netcdf:PATH#VARIABLE[@LON0,LON1,LAT0,LAT1]"`` (the cells of a user's raster
            that are NaN at every time step, on the map of ``field_sim``'s ``scenario:=netcdf``
            with the same file, variable and bbox). A latched ``map`` (nav_msgs/OccupancyGrid)
            is intersected with it by the planner and the mapper.
        clearance: Distance plan legs keep from land [map units] (``"ocean"``).

    Returns:
        ``None`` for no mask; for ``"ocean"`` a :class:`stipp_contract.segments.Region` (an
        ``(x, y) -> bool`` predicate whose legs are checked as field_sim checks them); for a
        raster a :class:`RasterWater`.

    Raises:
        InvalidInputError: If the name is unknown or the netcdf spec malformed.
        ConfigError: If the name needs the simulator and ``stipp_field_sim`` is not installed.
        StippError: If the raster cannot be read.
    """
    if name == "":
        return None
    if name == "ocean":
        _require_simulator(name)
        from stipp_field_sim.field import field_region
        from stipp_field_sim.worlds import WorldSpec, make_world

        return field_region(make_world(WorldSpec("ocean")), clearance)
    if name.startswith("netcdf:"):
        _require_simulator(name)
        from stipp_field_sim.worlds import WorldSpec, land_mask_source, make_world

        return RasterWater(make_world(WorldSpec("netcdf", raster=land_mask_source(name))))
    raise InvalidInputError(
        f"land_mask must be '', 'ocean' or 'netcdf:PATH#VARIABLE[@lon0,lon1,lat0,lat1]', "
        f"got {name!r}")
