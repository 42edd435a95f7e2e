"""Stopping rules: RIC arithmetic, rule order and error paths."""

from __future__ import annotations

import math

import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.planning.stopping import (
    STOP_REASONS,
    RICRule,
    StoppingCriteria,
    TreeProgress,
)


def _progress(**kw: float) -> TreeProgress:
    base = dict(iterations=1, n_nodes=2, open_nodes=1, wall_time=0.0, best_mean_variance=0.9)
    base.update(kw)
    return TreeProgress(**base)  # type: ignore[arg-type]


def test_ric_value_is_windowed_mean_of_relative_gain_per_sample() -> None:
    rule = RICRule(threshold=0.05, window=3)
    rule.record(0.0, 1.0, 1)  # from the root: no relative contribution, not recorded
    assert math.isinf(rule.value) and not rule.fired()
    rule.record(1.0, 1.5, 1)  # 0.5
    rule.record(2.0, 2.2, 2)  # (1.1 - 1) / 2 = 0.05
    assert math.isinf(rule.value)  # window not full yet
    rule.record(4.0, 4.4, 4)  # 0.025
    assert rule.value == pytest.approx((0.5 + 0.05 + 0.025) / 3)
    assert not rule.fired()
    rule.record(5.0, 5.05, 1)  # 0.01 ; window now [0.05, 0.025, 0.01]
    assert rule.value == pytest.approx((0.05 + 0.025 + 0.01) / 3)
    assert rule.fired()


def test_criteria_order_and_each_rule_fires() -> None:
    ric = RICRule(0.1, window=1)
    crit = StoppingCriteria(10, 1.0, variance_threshold=0.15, ric=ric)
    assert crit.reason(_progress()) is None
    assert crit.reason(_progress(best_mean_variance=0.15)) == "variance_threshold"
    assert crit.reason(_progress(open_nodes=0)) == "budget"
    assert crit.reason(_progress(iterations=10)) == "max_iterations"
    assert crit.reason(_progress(wall_time=1.0)) == "max_wall_time"
    ric.record(1.0, 1.05, 1)
    assert crit.reason(_progress()) == "ric"
    # The variance rule is checked first.
    assert crit.reason(_progress(best_mean_variance=0.1, iterations=10)) == "variance_threshold"
    assert set(STOP_REASONS) == {"variance_threshold", "ric", "budget", "max_nodes",
                                 "max_iterations", "max_wall_time"}
    capped = StoppingCriteria(10, 1.0, max_nodes=5)
    assert capped.reason(_progress(n_nodes=4)) is None
    assert capped.reason(_progress(n_nodes=5, iterations=10)) == "max_nodes"
    with pytest.raises(InvalidInputError, match="max_nodes must be >= 1, got 0"):
        StoppingCriteria(10, 1.0, max_nodes=0)


def test_information_rules_wait_for_the_minimum_depth() -> None:
    ric = RICRule(0.1, window=1)
    ric.record(1.0, 1.0, 1)
    crit = StoppingCriteria(10, 1.0, variance_threshold=0.15, ric=ric, min_depth=2)
    assert crit.reason(_progress(best_mean_variance=0.0, max_depth=1)) is None
    assert crit.reason(_progress(best_mean_variance=0.9, max_depth=2)) == "ric"
    assert crit.reason(_progress(best_mean_variance=0.0, max_depth=2)) == "variance_threshold"
    # The caps do not wait.
    assert crit.reason(_progress(max_depth=0, iterations=10)) == "max_iterations"
    with pytest.raises(InvalidInputError, match="min_depth must be >= 0, got -1"):
        StoppingCriteria(10, 1.0, min_depth=-1)


def test_disabled_rules_do_not_fire() -> None:
    crit = StoppingCriteria(10, 1.0)
    assert crit.reason(_progress(best_mean_variance=0.0)) is None


def test_errors() -> None:
    with pytest.raises(InvalidInputError, match="RIC threshold must be >= 0, got -1"):
        RICRule(-1)
    with pytest.raises(InvalidInputError, match="RIC window must be >= 1, got 0"):
        RICRule(0.1, 0)
    with pytest.raises(InvalidInputError, match="max_iterations must be >= 1, got 0"):
        StoppingCriteria(0, 1.0)
    with pytest.raises(InvalidInputError, match=r"max_wall_time must be > 0 \[s\], got 0"):
        StoppingCriteria(1, 0)
    with pytest.raises(InvalidInputError, match="variance_threshold must be >= 0 or None"):
        StoppingCriteria(1, 1.0, variance_threshold=-0.5)
