"""Paired statistics against hand-computed values (t interval, Wilcoxon exact p, bootstrap)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_planner.errors import InvalidInputError
from stipp_planner.experiments.statistics import (
    compare_planners,
    holm_adjust,
    paired_test,
    write_statistics,
)


def test_paired_t_interval_and_exact_wilcoxon_by_hand() -> None:
    # d = [1, 2, 3, 4]: mean 2.5, s = sqrt(5/3), t_{0.975, 3} = 3.182446305...
    r = paired_test([2.0, 3.0, 4.0, 5.0], [1.0, 1.0, 1.0, 1.0], rng=np.random.default_rng(0))
    half = 3.182446305284263 * math.sqrt(5.0 / 3.0) / 2.0
    assert r.n == 4 and r.mean_diff == pytest.approx(2.5) and r.mean_a == pytest.approx(3.5)
    assert r.std_diff == pytest.approx(math.sqrt(5.0 / 3.0))
    assert (r.t_low, r.t_high) == pytest.approx((2.5 - half, 2.5 + half))
    # All four ranks positive: W- = 0, exact two-sided p = 2 / 2^4.
    assert r.statistic == 0.0 and r.p_value == pytest.approx(0.125)
    assert r.a_better == 0


def test_wilcoxon_with_one_negative_difference() -> None:
    # d = [-1, 2, 3, 4, 5]: W- = 1; subsets of {1..5} with rank sum <= 1: {} and {1};
    # exact two-sided p = 2 * 2 / 32.
    r = paired_test([-1.0, 2.0, 3.0, 4.0, 5.0], [0.0] * 5, rng=np.random.default_rng(0))
    assert r.statistic == 1.0 and r.p_value == pytest.approx(0.125) and r.a_better == 1


def test_bootstrap_interval_of_two_values_is_their_range() -> None:
    # Resampled means of {0, 1} are 0, 1/2, 1 with probabilities 1/4, 1/2, 1/4: the 2.5 % and
    # 97.5 % quantiles are 0 and 1.
    r = paired_test([0.0, 1.0], [0.0, 0.0], rng=np.random.default_rng(3))
    assert (r.boot_low, r.boot_high) == (0.0, 1.0)


def test_one_sample_against_a_deterministic_baseline() -> None:
    r = paired_test([1.0, 2.0, 3.0], 0.0, rng=np.random.default_rng(0))
    half = 4.302652729911275 / math.sqrt(3.0)
    assert r.mean_b == 0.0 and r.mean_diff == pytest.approx(2.0)
    assert (r.t_low, r.t_high) == pytest.approx((2.0 - half, 2.0 + half))


def test_identical_samples_give_p_one_and_a_point_interval() -> None:
    r = paired_test([0.3, 0.4, 0.5], [0.3, 0.4, 0.5], rng=np.random.default_rng(0))
    assert r.p_value == 1.0 and r.statistic == 0.0
    assert (r.t_low, r.t_high, r.boot_low, r.boot_high) == (0.0, 0.0, 0.0, 0.0)


def test_single_pair_has_no_interval() -> None:
    r = paired_test([1.0], [0.5], rng=np.random.default_rng(0))
    assert r.mean_diff == 0.5 and math.isnan(r.t_low) and math.isnan(r.p_value)


def test_paired_test_errors() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(InvalidInputError, match="expected samples of equal length, received 3 "
                                                "and 2"):
        paired_test([1.0, 2.0, 3.0], [1.0, 2.0], rng=rng)
    with pytest.raises(InvalidInputError, match="expected non-empty finite samples"):
        paired_test([1.0, math.nan], [1.0, 2.0], rng=rng)
    with pytest.raises(InvalidInputError, match=r"expected confidence in \(0, 1\), received 1.5"):
        paired_test([1.0, 2.0], [1.0, 2.0], rng=rng, confidence=1.5)


def _row(planner: str, episode: int, rmse: float) -> dict[str, str]:
    return {"scenario": "advection", "setting": "ls30-lt20", "spatial_lengthscale": "30",
            "temporal_lengthscale": "20", "planner": planner, "episode": str(episode),
            "rmse_t_max": str(rmse)}


def test_compare_planners_pairs_by_episode_and_uses_coverage_as_reference() -> None:
    rows = [_row("IIG-ST", 0, 9.0), _row("IIG-ST", 1, 1.0), _row("IIG-ST", 2, 2.0),
            _row("IIG", 1, 1.5), _row("IIG", 2, 3.0), _row("IIG", 3, 9.0),
            _row("coverage", 0, 1.0)]
    (c,) = compare_planners(rows, "IIG-ST", "IIG", metrics=("rmse_t_max",))
    # Only episodes 1 and 2 are paired: d = [-0.5, -1.0].
    assert c.result.n == 2 and c.result.mean_diff == pytest.approx(-0.75)
    assert c.result.a_better == 2 and (c.spatial_lengthscale, c.temporal_lengthscale) == (30, 20)
    (v,) = compare_planners(rows, "IIG-ST", "coverage", metrics=("rmse_t_max",))
    # Against coverage every IIG-ST episode counts: d = [8, 0, 1].
    assert v.result.n == 3 and v.result.mean_diff == pytest.approx(3.0)


def test_over_seeded_worlds_each_episode_meets_the_coverage_run_of_its_own_world() -> None:
    rows = [{**_row("IIG-ST", e, v), "world_seed": w}
            for e, (v, w) in enumerate([(1.0, "1"), (5.0, "2"), (2.0, "1"), (6.0, "2")])]
    rows += [{**_row("coverage", 0, 1.5), "world_seed": "1"},
             {**_row("coverage", 1, 5.5), "world_seed": "2"}]
    (v,) = compare_planners(rows, "IIG-ST", "coverage", metrics=("rmse_t_max",))
    # d = [1 - 1.5, 5 - 5.5, 2 - 1.5, 6 - 5.5]; against the mean 3.5 it would be -2.5 / +2.5.
    assert v.result.n == 4 and v.result.mean_diff == pytest.approx(0.0)
    assert v.result.std_diff == pytest.approx(np.std([-0.5, -0.5, 0.5, 0.5], ddof=1))


def test_holm_adjusts_in_step_down_order_and_keeps_the_input_order() -> None:
    # Sorted 0.005, 0.01, 0.03, 0.04 -> 4x, 3x, 2x, 1x -> 0.02, 0.03, 0.06, max(0.04, 0.06).
    got = holm_adjust([0.01, 0.04, 0.03, 0.005])
    np.testing.assert_allclose(got, [0.03, 0.06, 0.06, 0.02])
    # A NaN (too few pairs) stays NaN and is not counted in m; nothing exceeds 1.
    got = holm_adjust([0.5, math.nan, 0.4])
    assert math.isnan(got[1]) and got[0] == got[2] == pytest.approx(0.8)
    assert holm_adjust([0.9, 0.8]) == [1.0, 1.0]  # 2 x 0.8 capped at 1
    assert holm_adjust([]) == []


def test_the_statistics_files_carry_the_holm_p_of_each_family(tmp_path) -> None:
    rng = np.random.default_rng(3)
    rows = []
    for setting, shift in (("a", -0.05), ("b", 0.0)):
        for ep in range(12):
            base = rng.normal(1.0, 0.1)
            for planner, value in (("IIG-ST", base + shift + rng.normal(0, 0.01)),
                                   ("IIG", base)):
                rows.append({"scenario": "advection", "setting": setting, "planner": planner,
                             "episode": str(ep), "spatial_lengthscale": "30",
                             "temporal_lengthscale": "20" if setting == "a" else "100",
                             **{m: str(value) for m in ("rmse_t_max", "rmse_all",
                                                        "variance_t_max", "variance_all")}})
    import csv

    _, csv_path = write_statistics(rows, tmp_path, pairs=(("IIG-ST", "IIG"),))
    got = list(csv.DictReader(csv_path.open(encoding="utf-8")))
    assert len(got) == 8 and {r["family_size"] for r in got} == {"8"}
    raw = [float(r["p_value"]) for r in got]
    np.testing.assert_allclose([float(r["p_holm"]) for r in got], holm_adjust(raw))
    assert all(float(r["p_holm"]) >= float(r["p_value"]) for r in got)
    md = (tmp_path / "statistics.md").read_text(encoding="utf-8")
    assert "a family of 8 tests" in md and "p (Holm)" in md and "paired t CI" in md
