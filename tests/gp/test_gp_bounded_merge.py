"""Cell merging of the bounded GP (``stipp_planner.gp.bounded``) against a slow reference.

Oracle: :func:`reference_merge` is the merge as it was computed before the merge was made
incremental (issue 19), kept verbatim as a per-cell recomputation from the members: the
precision-weighted centroid and mean, and the noise ``1 / sum(w) + Var[merge error]`` with the
displacement variance on at most 256 evenly strided members. The incremental implementation must
give the same merged observations (to rounding) whatever the batch sizes the samples come in.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_planner.gp.bounded import BoundedPolicy, BoundedSpatioTemporalGP
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.kernels import SeparableKernel

HYPERS = {
    "matern_rbf": GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0),
    "rbf_matern": GPHyperparameters(spatial_lengthscale=30.0, temporal_lengthscale=20.0,
                                    spatial_kernel="rbf", temporal_kernel="matern",
                                    temporal_nu=2.5, outputscale=2.0),
}


def reference_merge(pts: np.ndarray, y: np.ndarray, w: np.ndarray, kernel: SeparableKernel,
                    outputscale: float) -> tuple[np.ndarray, float, float]:
    """One cell's merged observation, recomputed from its members (the pre-issue-19 code)."""
    if w.size == 1:
        return pts[0], float(y[0]), float(1.0 / w[0])
    wn = w / w.sum()
    xc = wn @ pts
    stride = max(1, math.ceil(w.size / 256))
    sub, ws = pts[::stride], wn[::stride] / wn[::stride].sum()
    disp = float(ws @ kernel(sub, sub) @ ws - 2.0 * ws @ kernel(sub, xc[None, :])[:, 0]
                 + outputscale)
    return xc, float(wn @ y), float(1.0 / w.sum() + max(disp, 0.0))


def reference_observations(X: np.ndarray, y: np.ndarray, noise: np.ndarray,  # noqa: N803
                           hyper: GPHyperparameters, fraction: float
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merged observations of a time-ordered stream: cells by first appearance, bins in order."""
    ds, dt = fraction * hyper.spatial_lengthscale, fraction * hyper.temporal_lengthscale
    groups: dict[tuple[int, int, int], list[int]] = {}
    for i, (xi, yi, ti) in enumerate(X):
        key = (math.floor(ti / dt), math.floor(xi / ds), math.floor(yi / ds))
        groups.setdefault(key, []).append(i)
    kernel = SeparableKernel(hyper)
    rows = [reference_merge(X[idx], y[idx], 1.0 / noise[idx], kernel, hyper.outputscale)
            for idx in (np.array(v) for v in groups.values())]
    return (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
            np.array([r[2] for r in rows]))


def slow_stream(rng: np.random.Generator, n: int, rate: float, speed: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` samples at ``rate`` Hz from a vehicle moving diagonally at ``speed``, noisy noise."""
    t = np.arange(n) / rate
    X = np.column_stack([100.0 + 0.8 * speed * t + rng.normal(0.0, 0.2, n),  # noqa: N806
                         200.0 + 0.6 * speed * t + rng.normal(0.0, 0.2, n), t])
    y = np.sin(X[:, 0] / 60.0) + rng.normal(0.0, 0.1, n)
    return X, y, rng.uniform(0.005, 0.05, n)


@pytest.mark.parametrize("name", sorted(HYPERS))
def test_merged_observations_match_the_reference_for_any_batching(name: str) -> None:
    hyper = HYPERS[name]
    rng = np.random.default_rng(19)
    # 2 units/s at 1 kHz: cells of 3 units x 2 s collect up to ~1,500 members, so the strided
    # subset (256 members) is re-chosen many times; batch sizes 1 to 400.
    X, y, noise = slow_stream(rng, 5000, 1000.0, 2.0)  # noqa: N806
    gp = BoundedSpatioTemporalGP(hyper, BoundedPolicy(max_observations=100_000))
    start, checks = 0, 0
    while start < X.shape[0]:
        stop = min(X.shape[0], start + int(rng.choice([1, 2, 7, 50, 256, 400])))
        gp.add_observations(X[start:stop], y[start:stop], noise[start:stop])
        start = stop
        if checks < 40 or start == X.shape[0]:
            checks += 1
            ex, ey, en = reference_observations(X[:start], y[:start], noise[:start], hyper, 0.1)
            np.testing.assert_allclose(gp.X, ex, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(gp.y, ey, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(gp.noise_variances, en, rtol=1e-9, atol=1e-13)
    assert gp.stats["absorbed"] == X.shape[0]
    assert gp.stats["merged"] == X.shape[0] - gp.n_observations
    # Large cells were exercised (the strided path), and their merge error is not negligible.
    assert X.shape[0] / gp.n_observations > 300
    assert np.any(gp.noise_variances > 1.0 / np.sum(1.0 / noise[:300]) * 1.5)


def test_posterior_after_incremental_merges_equals_one_batch() -> None:
    rng = np.random.default_rng(7)
    X, y, noise = slow_stream(rng, 3000, 1000.0, 5.0)  # noqa: N806
    one = BoundedSpatioTemporalGP(HYPERS["matern_rbf"])
    one.add_observations(X, y, noise)
    many = BoundedSpatioTemporalGP(HYPERS["matern_rbf"])
    for chunk in np.array_split(np.arange(X.shape[0]), 97):
        many.add_observations(X[chunk], y[chunk], noise[chunk])
    q = np.column_stack([rng.uniform(90, 130, 50), rng.uniform(190, 230, 50),
                         rng.uniform(0, 4, 50)])
    m1, v1 = one.predict(q)
    m2, v2 = many.predict(q)
    np.testing.assert_allclose(m2, m1, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(v2, v1, rtol=1e-8, atol=1e-12)
