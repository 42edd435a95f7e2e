"""A fleet's vehicle namespaces: one naming rule for the simulator, the planner and the launch.

Multi-robot extension (``docs/graph.md``, "Multi-robot surveys"): vehicle ``i`` of a fleet of
``N >= 2`` lives in the namespace ``robot_i`` under the graph's outer namespace.
``field_sim`` creates each vehicle's topics relative to its own namespace (:func:`robot_names`,
``robot_0/samples``; they also tag the vehicles' sensor ids); the planners' ``fleet`` parameter
and the launch name them absolutely (:func:`robot_namespaces`, ``/<outer>/robot_0``). Both
come from the one rule here.

No rclpy.
"""

from __future__ import annotations

from stipp_contract.errors import ConfigError

__all__ = ["robot_names", "robot_namespaces"]


def robot_names(robots: int) -> list[str]:
    """The vehicles' namespaces relative to the outer one: ``robot_i``, ``i = 0 .. robots-1``.

    Raises:
        ConfigError: If ``robots < 2`` (one vehicle keeps the single-vehicle layout).
    """
    if isinstance(robots, bool) or not isinstance(robots, int) or robots < 2:
        raise ConfigError(f"a fleet needs robots >= 2, got {robots!r}")
    return [f"robot_{i}" for i in range(robots)]


def robot_namespaces(outer: str, robots: int) -> list[str]:
    """Absolute namespaces of the vehicles: ``/<outer>/robot_i``, ``i = 0 .. robots-1``.

    Raises:
        ConfigError: If ``robots < 2`` (one vehicle keeps the single-vehicle layout).
    """
    base = outer.strip("/")
    return [f"/{base}/{name}" if base else f"/{name}" for name in robot_names(robots)]
