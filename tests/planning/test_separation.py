"""The fleet's minimum-separation rule on tree nodes."""

from __future__ import annotations

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.separation import SeparationRule


def test_rejects_only_nodes_close_at_the_same_time() -> None:
    rule = SeparationRule([[100.0, 100.0, 10.0], [300.0, 100.0, 15.0]], 50.0)
    assert not rule(120.0, 100.0, 10.0)  # 20 from the other at t = 10
    assert rule(120.0, 100.0, 15.0)  # the other is far at t = 15
    assert rule(151.0, 100.0, 10.0)
    assert rule(120.0, 100.0, 20.0)  # no plan of the others at t = 20
    assert rule.rejected == 1


def test_zero_separation_or_no_plans_admit_everything() -> None:
    assert SeparationRule([[0.0, 0.0, 5.0]], 0.0)(0.0, 0.0, 5.0)
    assert SeparationRule(np.zeros((0, 3)), 10.0)(0.0, 0.0, 5.0)


def test_bad_rule_inputs() -> None:
    with pytest.raises(InvalidInputError, match="min_separation >= 0"):
        SeparationRule([[0.0, 0.0, 5.0]], -1.0)
    with pytest.raises(InvalidInputError, match="finite"):
        SeparationRule([[0.0, np.inf, 5.0]], 1.0)
