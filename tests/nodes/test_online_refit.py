"""The mapper's refit schedule and outcome (nodes.online_refit), with a real fit, no DDS."""

from __future__ import annotations

import numpy as np
from stipp_testing import LogLines

from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.nodes.online_refit import OnlineRefit

HYPER = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0)


def test_a_refit_is_due_every_period_once_there_are_enough_samples() -> None:
    refit = OnlineRefit()
    assert not refit.due(0.0, 100, 5, 50.0)  # refit_period 0: off
    assert not refit.due(10.0, 4, 5, 50.0)  # fewer than refit_min_samples
    assert refit.due(10.0, 5, 5, 50.0) and refit.last_t == 50.0
    assert not refit.due(10.0, 5, 5, 59.0)
    assert refit.due(10.0, 5, 5, 60.0) and refit.last_t == 60.0


def test_a_refit_fits_and_rebuilds_and_a_failed_one_keeps_the_previous() -> None:
    refit, log = OnlineRefit(), LogLines()
    fit = refit.fitter(log)
    assert fit is not None and log.lines == []
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(0, 100, 30), rng.uniform(0, 100, 30), np.zeros(30)])  # noqa: N806
    y = np.sin(X[:, 0] / 20.0)
    rebuilt: list[GPHyperparameters] = []
    hyper = refit.run(fit, X, y, HYPER, 5, rebuilt.append, log)
    assert hyper is not None and rebuilt == [hyper] and refit.failures == 0

    def refused(_hyper: GPHyperparameters) -> None:
        raise np.linalg.LinAlgError("not positive definite")

    assert refit.run(fit, X, y, HYPER, 5, refused, log) is None
    assert refit.failures == 1
    assert log.lines == [("warn", "hyperparameter refit failed, keeping the previous ones: "
                                  "LinAlgError: not positive definite")]
