"""Duplication measure: mean distance between simultaneous samples of different vehicles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.evaluation.duplication import mean_simultaneous_distance


def test_closed_form_pairs() -> None:
    X = np.array([[0, 0, 0], [3, 4, 0], [0, 0, 5], [0, 10, 5], [6, 8, 5], [1, 1, 9]], float)  # noqa: N806
    v = np.array([0, 1, 0, 1, 2, 0])
    # t=0: 5; t=5: pairs (0,1)=10, (0,2)=10, (1,2)=hypot(6,2); t=9: single vehicle.
    want = (5.0 + 10.0 + 10.0 + math.hypot(6.0, 2.0)) / 4
    assert mean_simultaneous_distance(X, v) == pytest.approx(want)


def test_same_vehicle_pairs_and_one_vehicle() -> None:
    X = np.array([[0, 0, 0], [3, 4, 0]], float)  # noqa: N806
    assert math.isnan(mean_simultaneous_distance(X, [0, 0]))
    with pytest.raises(InvalidInputError, match="2 samples but 1 vehicle ids"):
        mean_simultaneous_distance(X, [0])
