"""The compressed temporal factor (gp/information/time_basis.py) as the model uses it."""

from __future__ import annotations

import numpy as np
from information_cases import GRID, HYPERS, points

from stipp_planner.gp.information import InformationModel


def test_time_basis_is_used_and_full_rank_for_matern_time() -> None:
    past = points(np.random.default_rng(21), 30, (0.0, 30.0))
    assert InformationModel(HYPERS["m32-rbf-long"], past, GRID).time_rank < GRID.nt
    assert InformationModel(HYPERS["iig"], past, GRID).time_rank == 1
    assert InformationModel(HYPERS["m12-mat"], past, GRID).time_rank == GRID.nt
