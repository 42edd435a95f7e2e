"""The LOVE backend (gp/information/love.py) against the exact one."""

from __future__ import annotations

import numpy as np
import pytest
from information_cases import GRID, HYPERS, points

from stipp_planner.gp.information import InformationModel


@pytest.mark.parametrize("dtype,rtol", [("float64", 1e-8), ("float32", 2e-3)])
def test_love_backend_matches_exact(dtype: str, rtol: float) -> None:
    rng = np.random.default_rng(26)
    past = points(rng, 20, (0.0, 30.0))
    cand = points(rng, 4, (30.0, 60.0))
    for hyper in (HYPERS["m32-rbf"], HYPERS["iig"]):
        exact = InformationModel(hyper, past, GRID)
        love = InformationModel(hyper, past, GRID, backend="love", love_dtype=dtype)
        assert love.backend == "love"
        np.testing.assert_allclose(love.variance(love.root()), exact.variance(exact.root()),
                                   rtol=rtol, atol=1e-6 if dtype == "float32" else 0)
        np.testing.assert_allclose(love.gains(love.root(), cand), exact.gains(exact.root(), cand),
                                   rtol=rtol)
        lc = love.extend(love.root(), cand[:2])[1]
        ec = exact.extend(exact.root(), cand[:2])[1]
        assert lc.gain == pytest.approx(ec.gain, rel=rtol)
        assert love.predicted_mean_variance(cand[1:2]) == pytest.approx(ec.mean_variance,
                                                                         rel=rtol)
