"""Where a fleet's nodes run and what they are told: one rule for every orchestrator.

``survey.launch.py robots:=N``, ``tools/survey_demo.py --robots N`` and the node tests build a
fleet's graph from these functions (``docs/graph.md``, "Multi-robot surveys"; multi-robot
extension of Booth & Carpin, Sec. "Conclusions"):

* ``field_sim`` (``robots: N``) and the one ``mapper`` run in the outer namespace (``""`` or
  the launch's ``namespace``); vehicle ``i``'s topics are ``<outer>/robot_i/...``
  (:mod:`stipp_contract.fleet_names`);
* planner ``i`` runs in ``<outer>/robot_i`` with ``fleet`` = every vehicle's namespace in
  replanning order and the seed of the headless fleet's vehicle ``i``
  (:func:`~stipp_planner.planning.fleet_rules.vehicle_seed`);
* mapper and planners get our simulated graph's QoS overrides (reliable, durable samples and
  poses, :func:`stipp_contract.ros_io.graph_qos_overrides`) for every vehicle's topics.

No rclpy here: the functions return parameter dictionaries.
"""

from __future__ import annotations

from typing import Any

from stipp_contract import ros_io
from stipp_contract.fleet_names import robot_namespaces  # re-exported: the launch uses it
from stipp_planner.errors import ConfigError
from stipp_planner.planning.fleet_rules import COORDINATIONS, vehicle_seed

__all__ = ["fleet_mapper_parameters", "fleet_planner_parameters", "robot_namespaces"]


def _graph_qos(namespaces: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for ns in namespaces:
        out.update(ros_io.graph_qos_overrides(ns))
    return out


def fleet_planner_parameters(outer: str, robots: int, i: int, seed: int,
                             coordination: str = "sequential") -> dict[str, Any]:
    """Parameters of vehicle ``i``'s planner (in ``robot_namespaces(outer, robots)[i]``).

    Raises:
        ConfigError: On ``robots < 2``, ``i`` outside the fleet or an unknown coordination.
    """
    names = robot_namespaces(outer, robots)
    if not 0 <= i < robots:
        raise ConfigError(f"vehicle {i} is not in a fleet of {robots}")
    if coordination not in COORDINATIONS:
        raise ConfigError(f"coordination must be one of {list(COORDINATIONS)}, got "
                          f"{coordination!r}")
    return {"fleet": " ".join(names), "fleet_coordination": coordination,
            "seed": vehicle_seed(seed, i), **_graph_qos(names)}


def fleet_mapper_parameters(outer: str, robots: int) -> dict[str, Any]:
    """Parameters of the fleet's one mapper (in the outer namespace)."""
    names = robot_namespaces(outer, robots)
    return {"fleet": " ".join(names), **_graph_qos(names)}
