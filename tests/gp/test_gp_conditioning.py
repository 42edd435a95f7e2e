"""The exact posterior's conditioning guard (gp.conditioning), without ROS (issue 25).

Two admissible near-duplicate samples with noise 1e-12 (values +-0.5) made the exact posterior
mean -623 a few units away and 998 at the spot, with nothing in the diagnostics. The property
test: whatever the samples (near-duplicates, tiny noise, any kernel), the posterior mean stays
within [min - 5 sigma, max + 5 sigma] of their values, sigma the prior standard deviation.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.posterior import SpatioTemporalGP

QUERY = np.array([[100.0 + dx, 100.0 + dy, 10.0 + dt] for dx in np.linspace(-60, 60, 25)
                  for dy in (-3.0, 0.0, 3.0) for dt in (-5.0, 0.0, 5.0)])


def test_the_issue_case_is_bounded_and_counted() -> None:
    gp = SpatioTemporalGP(GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0))
    gp.add_observations([[100.0, 100.0, 10.0], [100.0001, 100.0, 10.0]], [0.5, -0.5],
                        noise_variance=1e-12)
    mean, _ = gp.predict(QUERY)
    assert np.all(np.abs(mean) <= 0.5 + 5.0), mean.min()
    assert np.max(np.abs(mean)) < 2.0
    assert gp.conditioning_raised == 1 and gp.noise_variances[1] > 1e-12


def test_consistent_and_lone_readings_are_untouched() -> None:
    gp = SpatioTemporalGP(GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0))
    gp.add_observations([[0.0, 0.0, 0.0]], [15.0], noise_variance=1e-6)  # far from the prior
    gp.add_observations([[0.001, 0.0, 0.0], [200.0, 0.0, 0.0]], [15.0, -2.0],
                        noise_variance=1e-6)
    assert gp.conditioning_raised == 0
    assert np.all(gp.noise_variances == 1e-6)
    mean, _ = gp.predict([[0.0, 0.0, 0.0]])
    assert mean[0] == pytest.approx(15.0, abs=1e-3)


coord = st.floats(0.0, 1.0)
sample = st.tuples(
    st.floats(-1.0, 1.0),           # value [prior standard deviations]
    st.floats(-12.0, -1.0),         # log10 noise variance [prior variances]
    coord, coord, coord,            # position along a line of near-duplicates
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(samples=st.lists(sample, min_size=1, max_size=6),
       spread=st.sampled_from([1e-6, 1e-3, 0.1, 3.0, 30.0]),
       scale=st.sampled_from([1.0, 3.0]),
       kernel=st.sampled_from(["matern", "rbf"]), block=st.booleans())
def test_posterior_mean_stays_within_five_sigma_of_the_samples(
        samples: list, spread: float, scale: float, kernel: str, block: bool) -> None:
    outputscale = 2.0
    sigma = np.sqrt(outputscale)
    hyper = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0,
                              outputscale=outputscale, spatial_kernel=kernel)
    values = np.array([v for v, *_ in samples]) * scale * sigma
    noise = 10.0 ** np.array([n for _, n, *_ in samples]) * outputscale
    X = np.array([[100.0 + spread * a, 100.0 + spread * b, 10.0 + spread * c]  # noqa: N806
                  for _, _, a, b, c in samples])
    gp = SpatioTemporalGP(hyper)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # jitter warnings of exact duplicates
        if block:
            gp.add_observations(X, values, noise)
        else:
            for i in range(len(samples)):
                gp.add_observations(X[i:i + 1], values[i:i + 1], noise[i:i + 1])
    mean, _ = gp.predict(np.vstack([QUERY, X]))
    low, high = values.min() - 5.0 * sigma, values.max() + 5.0 * sigma
    assert np.all(mean >= low) and np.all(mean <= high), (mean.min(), mean.max(), low, high)


def test_hypothesis_example_where_rounding_left_a_judged_reading_unchanged() -> None:
    """Found by the property test: a judged reading whose raised noise rounded to its own."""
    hyper = GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0,
                              outputscale=2.0, spatial_kernel="rbf")
    X = np.array([[100.0, 100.0, 10.0], [101.5, 100.0, 10.0], [100.0, 103.0, 10.0]])  # noqa: N806
    values, noise = np.array([0.0, np.sqrt(2.0), 0.0]), np.array([0.2, 0.002, 0.02])
    gp = SpatioTemporalGP(hyper)
    for i in range(3):
        gp.add_observations(X[i:i + 1], values[i:i + 1], noise[i:i + 1])
    mean, _ = gp.predict(np.vstack([QUERY, X]))
    assert np.all(np.isfinite(mean)) and np.max(np.abs(mean)) < 5.0 * np.sqrt(2.0)
