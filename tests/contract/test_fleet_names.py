"""A fleet's vehicle namespaces (stipp_contract.fleet_names): one rule, two forms."""

from __future__ import annotations

import pytest

from stipp_contract.errors import ConfigError
from stipp_contract.fleet_names import robot_names, robot_namespaces


def test_the_relative_and_the_absolute_names_are_one_rule() -> None:
    assert robot_names(3) == ["robot_0", "robot_1", "robot_2"]
    assert robot_namespaces("", 2) == ["/robot_0", "/robot_1"]
    assert robot_namespaces("/site_a/", 2) == ["/site_a/robot_0", "/site_a/robot_1"]
    for outer in ("", "site_a", "/a/b"):
        assert [ns.rsplit("/", 1)[1] for ns in robot_namespaces(outer, 4)] == robot_names(4)


@pytest.mark.parametrize("robots", [1, 0, -2, True, 2.0])
def test_a_fleet_needs_two_vehicles_or_more(robots: object) -> None:
    with pytest.raises(ConfigError, match=f"a fleet needs robots >= 2, got {robots!r}"):
        robot_names(robots)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="robots >= 2"):
        robot_namespaces("", robots)  # type: ignore[arg-type]
