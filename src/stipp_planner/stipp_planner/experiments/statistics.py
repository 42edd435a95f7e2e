r"""Paired comparisons of planners on the same seeds: confidence intervals and Wilcoxon tests.

Booth & Carpin, Sec. IV-B claim that with the optimal prior IIG-ST "outperform[s] the
temporally-naive and baseline planner on average" and that unrepresentative priors reverse or
erase the advantage. Table 1 gives means and standard deviations only; here each claim is
tested. Episode ``i`` of every planner uses the same planner seed and sensor-noise seed, so for
a setting the differences :math:`d_i = a_i - b_i` (e.g. IIG-ST minus IIG RMSE; negative means
IIG-ST is better) are paired samples. Reported per setting and metric:

* the mean difference :math:`\bar d` with a Student-t interval
  :math:`\bar d \pm t_{1-\alpha/2,\,n-1}\, s_d / \sqrt n` and a percentile bootstrap interval
  (resampling episodes with replacement);
* the Wilcoxon signed-rank test of :math:`H_0`: the differences are symmetric about 0
  (``scipy.stats.wilcoxon``, two-sided; exact for small samples without ties or zeros),
  which does not assume normal differences;
* how many episodes ``a`` beat ``b``.

Against the deterministic coverage baseline (one run per setting) the same is done with
:math:`d_i = a_i - c` for the coverage value :math:`c` (a one-sample test); over seeded worlds
(one coverage run per world), :math:`c` is the coverage run on episode ``i``'s own world.

A table tests many settings and metrics at once, so :func:`write_statistics` also corrects
for multiplicity within each **family**: one comparison (e.g. IIG-ST - IIG) across every
setting and metric it is reported for. The correction is Holm's step-down method (Holm 1979,
"A simple sequentially rejective multiple test procedure"), which controls the family-wise
error rate without assuming independent tests; the verdicts use the corrected p-values.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.stats

from stipp_planner.errors import InvalidInputError

__all__ = [
    "Comparison",
    "PairedResult",
    "compare_planners",
    "comparisons_markdown",
    "holm_adjust",
    "paired_test",
    "t_half_width",
    "write_statistics",
]


@dataclass(frozen=True)
class PairedResult:
    """Summary of paired differences ``d = a - b``.

    Attributes:
        n: Number of pairs.
        mean_a: Mean of ``a``.
        mean_b: Mean of ``b``.
        mean_diff: Mean of ``d``.
        std_diff: Sample standard deviation of ``d`` (NaN if ``n < 2``).
        t_low: Lower end of the Student-t interval of the mean difference.
        t_high: Upper end.
        boot_low: Lower end of the percentile bootstrap interval.
        boot_high: Upper end.
        statistic: Wilcoxon signed-rank statistic (the smaller of the two rank sums).
        p_value: Two-sided p-value of the Wilcoxon test (1 if every difference is 0, NaN if
            ``n < 2``).
        a_better: Pairs with ``a < b`` (lower is better for RMSE and variance).
        confidence: Confidence level of the intervals.
    """

    n: int
    mean_a: float
    mean_b: float
    mean_diff: float
    std_diff: float
    t_low: float
    t_high: float
    boot_low: float
    boot_high: float
    statistic: float
    p_value: float
    a_better: int
    confidence: float


def t_half_width(values: np.ndarray, confidence: float = 0.95) -> float:
    """Half-width of the Student-t interval of the mean of ``values`` (NaN for fewer than 2).

    Args:
        values: The sample, shape ``(n,)``.
        confidence: Confidence level, in (0, 1).
    """
    x = np.asarray(values, dtype=float).reshape(-1)
    if x.size < 2:
        return math.nan
    alpha = 1.0 - confidence
    return float(scipy.stats.t.ppf(1.0 - alpha / 2.0, x.size - 1)) * float(x.std(ddof=1)) / (
        math.sqrt(x.size))


def paired_test(
    a: Sequence[float] | np.ndarray,
    b: Sequence[float] | np.ndarray | float,
    *,
    rng: np.random.Generator,
    confidence: float = 0.95,
    n_boot: int = 10_000,
) -> PairedResult:
    """Mean difference, t and bootstrap intervals and Wilcoxon test of ``a - b``.

    Args:
        a: First sample, shape ``(n,)``.
        b: Paired second sample, shape ``(n,)``, or one number (one-sample comparison against
            a deterministic baseline).
        rng: Generator of the bootstrap resamples.
        confidence: Confidence level, in (0, 1).
        n_boot: Bootstrap resamples.

    Returns:
        The summary.

    Raises:
        InvalidInputError: On shapes that do not pair, an empty or non-finite sample, or a
            confidence outside (0, 1).
    """
    xa = np.asarray(a, dtype=float).reshape(-1)
    xb = np.broadcast_to(np.asarray(b, dtype=float), xa.shape) if np.ndim(b) == 0 else (
        np.asarray(b, dtype=float).reshape(-1))
    if xa.shape != xb.shape:
        raise InvalidInputError(
            f"paired_test: expected samples of equal length, received {xa.size} and {xb.size}"
        )
    if xa.size == 0 or not (np.all(np.isfinite(xa)) and np.all(np.isfinite(xb))):
        raise InvalidInputError(
            f"paired_test: expected non-empty finite samples, received {xa.tolist()} and "
            f"{xb.tolist()}"
        )
    if not 0.0 < confidence < 1.0:
        raise InvalidInputError(
            f"paired_test: expected confidence in (0, 1), received {confidence!r}"
        )
    d = xa - xb
    n = int(d.size)
    mean = float(d.mean())
    alpha = 1.0 - confidence
    if n > 1:
        sd = float(d.std(ddof=1))
        half = t_half_width(d, confidence)
        idx = rng.integers(0, n, size=(n_boot, n))
        boots = d[idx].mean(axis=1)
        boot_low, boot_high = (float(v) for v in
                               np.quantile(boots, [alpha / 2.0, 1.0 - alpha / 2.0]))
        if np.all(d == 0.0):
            stat, p = 0.0, 1.0
        else:
            res = scipy.stats.wilcoxon(d, alternative="two-sided")
            stat, p = float(res.statistic), float(res.pvalue)
    else:
        sd = half = boot_low = boot_high = stat = p = math.nan
    return PairedResult(
        n=n, mean_a=float(xa.mean()), mean_b=float(xb.mean()), mean_diff=mean, std_diff=sd,
        t_low=mean - half, t_high=mean + half, boot_low=boot_low, boot_high=boot_high,
        statistic=stat, p_value=p, a_better=int(np.sum(d < 0.0)), confidence=confidence,
    )


@dataclass(frozen=True)
class Comparison:
    """A paired comparison of two planners under one prior and one metric.

    Attributes:
        scenario: Scenario name.
        setting: Setting key.
        spatial_lengthscale: l_s.
        temporal_lengthscale: l_t.
        metric: Metric column.
        planner_a: First planner (the difference is ``a - b``).
        planner_b: Second planner or ``"coverage"``.
        result: The statistics.
    """

    scenario: str
    setting: str
    spatial_lengthscale: float
    temporal_lengthscale: float
    metric: str
    planner_a: str
    planner_b: str
    result: PairedResult


def compare_planners(
    rows: Iterable[dict[str, str]],
    planner_a: str,
    planner_b: str,
    *,
    metrics: Sequence[str] = ("rmse_t_max", "rmse_all", "variance_t_max", "variance_all"),
    seed: int = 0,
    confidence: float = 0.95,
    n_boot: int = 10_000,
) -> list[Comparison]:
    """Paired comparisons of ``planner_a`` against ``planner_b`` per scenario and setting.

    Episodes are paired by index; episodes present for only one of the two are ignored. If
    ``planner_b`` is ``"coverage"`` (one run per setting), its value is the reference of a
    one-sample comparison.

    Args:
        rows: Episode rows.
        planner_a: First planner.
        planner_b: Second planner.
        metrics: Metric columns.
        seed: Seed of the bootstrap generator (one stream per comparison, in order).
        confidence: Confidence level.
        n_boot: Bootstrap resamples.

    Returns:
        One :class:`Comparison` per (scenario, setting, metric) with at least one pair, sorted
        by scenario, l_s, l_t, metric order.
    """
    by: dict[tuple[str, str], dict[str, dict[int, dict[str, str]]]] = {}
    for row in rows:
        if row["planner"] not in (planner_a, planner_b):
            continue
        group = by.setdefault((row["scenario"], row["setting"]), {})
        group.setdefault(row["planner"], {})[int(row["episode"])] = row
    out = []
    keys = sorted(by, key=lambda k: (k[0], *_lengthscales(by[k])))
    streams = np.random.SeedSequence(seed).spawn(max(1, len(keys) * len(metrics)))
    for i, key in enumerate(keys):
        group = by[key]
        ra, rb = group.get(planner_a, {}), group.get(planner_b, {})
        if not ra or not rb:
            continue
        one = next(iter(ra.values()))
        for j, m in enumerate(metrics):
            rng = np.random.default_rng(streams[i * len(metrics) + j])
            if planner_b == "coverage":
                eps = sorted(ra)
                # Seeded worlds: each episode against the coverage run on its own world.
                by_world = {r.get("world_seed", ""): float(r[m]) for r in rb.values()}
                if "" not in by_world and all(ra[e].get("world_seed", "") in by_world
                                              for e in eps):
                    ref: Any = [by_world[ra[e]["world_seed"]] for e in eps]
                else:
                    ref = float(np.mean([float(r[m]) for r in rb.values()]))
                res = paired_test([float(ra[e][m]) for e in eps], ref, rng=rng,
                                  confidence=confidence, n_boot=n_boot)
            else:
                eps = sorted(set(ra) & set(rb))
                if not eps:
                    continue
                res = paired_test([float(ra[e][m]) for e in eps],
                                  [float(rb[e][m]) for e in eps], rng=rng,
                                  confidence=confidence, n_boot=n_boot)
            out.append(Comparison(
                scenario=key[0], setting=key[1],
                spatial_lengthscale=float(one["spatial_lengthscale"]),
                temporal_lengthscale=float(one["temporal_lengthscale"]), metric=m,
                planner_a=planner_a, planner_b=planner_b, result=res))
    return out


def _lengthscales(group: dict[str, dict[int, dict[str, str]]]) -> tuple[float, float]:
    row = next(iter(next(iter(group.values())).values()))
    return float(row["spatial_lengthscale"]), float(row["temporal_lengthscale"])


def holm_adjust(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values of one family, in the input order.

    The i-th smallest of m p-values becomes ``max_{j <= i} min(1, (m - j + 1) p_(j))``;
    rejecting where the adjusted value is below alpha controls the family-wise error rate at
    alpha. NaN p-values (too few pairs) stay NaN and do not count towards m.

    Args:
        p_values: The family's p-values.

    Returns:
        The adjusted p-values.
    """
    p = np.asarray(p_values, dtype=float).reshape(-1)
    out = np.full(p.shape, math.nan)
    idx = np.flatnonzero(~np.isnan(p))
    if idx.size:
        order = idx[np.argsort(p[idx], kind="stable")]
        m = idx.size
        scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
        out[order] = np.maximum.accumulate(scaled)
    return [float(v) for v in out]


def _verdict(r: PairedResult, alpha: float = 0.05, p: float | None = None) -> str:
    p = r.p_value if p is None else p
    if math.isnan(p):
        return "n/a"
    if p >= alpha:
        return "no significant difference"
    return "a better" if r.mean_diff < 0 else "b better"


def comparisons_markdown(comparisons: Sequence[Comparison], *, alpha: float = 0.05,
                         adjusted: Sequence[float] | None = None) -> str:
    """Markdown table of comparisons: mean difference, both intervals, Wilcoxon p, verdict.

    Args:
        comparisons: From :func:`compare_planners`.
        alpha: Significance level of the verdict column.
        adjusted: The comparisons' family-corrected p-values (:func:`holm_adjust`): shown
            beside the raw ones and used for the verdict; ``None``: raw p only.

    Returns:
        The table with a trailing newline (a header line if there is nothing to show).
    """
    holm = adjusted is not None
    lines = ["| scenario | l_s | l_t | metric | a - b | n | mean a | mean b | mean diff | "
             "paired t CI | bootstrap CI | Wilcoxon W | p |" + (" p (Holm) |" if holm else "")
             + " a better in | verdict |",
             "|---|---:|---:|---|---|---:|---:|---:|---:|---|---|---:|---:|"
             + ("---:|" if holm else "") + "---:|---|"]
    for i, c in enumerate(comparisons):
        r = c.result
        p_used = adjusted[i] if holm else None
        verdict = _verdict(r, alpha, p_used).replace(
            "a better", f"{c.planner_a} better").replace("b better", f"{c.planner_b} better")
        lines.append(
            f"| {c.scenario} | {c.spatial_lengthscale:g} | {c.temporal_lengthscale:g} | "
            f"{c.metric} | {c.planner_a} - {c.planner_b} | {r.n} | {r.mean_a:.3f} | "
            f"{r.mean_b:.3f} | {r.mean_diff:+.4f} | [{r.t_low:+.4f}, {r.t_high:+.4f}] | "
            f"[{r.boot_low:+.4f}, {r.boot_high:+.4f}] | {r.statistic:g} | {r.p_value:.3g} | "
            + (f"{p_used:.3g} | " if holm else "") + f"{r.a_better}/{r.n} | {verdict} |"
        )
    return "\n".join(lines) + "\n"


def write_statistics(
    rows: Sequence[dict[str, str]],
    out_dir: Path | str,
    *,
    pairs: Sequence[tuple[str, str]] = (("IIG-ST", "IIG"), ("IIG-ST", "coverage"),
                                        ("IIG", "coverage"), ("IIG-ST-adaptive", "IIG-ST"),
                                        ("IIG-ST-adaptive", "IIG"), ("IIG-adaptive", "IIG"),
                                        ("IIG-ST-adaptive", "IIG-adaptive")),
    seed: int = 0,
) -> list[Path]:
    """Write ``statistics.md`` and ``statistics.csv`` with every requested comparison.

    Args:
        rows: Episode rows.
        out_dir: Directory (created).
        pairs: ``(planner_a, planner_b)`` comparisons.
        seed: Bootstrap seed.

    Returns:
        The two files.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    present = {r["planner"] for r in rows}
    sections, flat = [], []
    for k, (a, b) in enumerate(pairs):
        if a not in present or b not in present:
            continue
        comps = compare_planners(rows, a, b, seed=seed + k)
        adjusted = holm_adjust([c.result.p_value for c in comps])
        family = sum(not math.isnan(c.result.p_value) for c in comps)
        sections.append(f"### {a} vs {b} (a family of {family} tests)\n\n"
                        f"{comparisons_markdown(comps, adjusted=adjusted)}")
        for c, p_holm in zip(comps, adjusted, strict=True):
            flat.append({"scenario": c.scenario, "setting": c.setting,
                         "spatial_lengthscale": c.spatial_lengthscale,
                         "temporal_lengthscale": c.temporal_lengthscale, "metric": c.metric,
                         "planner_a": c.planner_a, "planner_b": c.planner_b,
                         **asdict(c.result), "p_holm": p_holm, "family_size": family})
    md = out / "statistics.md"
    md.write_text(
        "Differences a - b (lower RMSE / variance is better, so a negative difference favours "
        "a); 95 % intervals (paired Student t, and percentile bootstrap over episodes); "
        "two-sided Wilcoxon signed-rank test on paired episodes, its p-value also corrected "
        "by Holm's method within each family (one comparison across every setting and metric "
        "below); the verdict uses the corrected p at 0.05.\n\n"
        + "\n".join(sections), encoding="utf-8")
    path = out / "statistics.csv"
    fields = (list(flat[0]) if flat else
              ["scenario", "setting", "metric", "planner_a", "planner_b"])
    with path.open("w", encoding="utf-8", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields)
        writer.writeheader()
        writer.writerows(flat)
    return [md, path]
