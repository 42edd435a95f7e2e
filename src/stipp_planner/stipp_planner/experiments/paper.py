"""The paper's Table 1 numbers and a side-by-side comparison of orderings and ratios.

Booth & Carpin, Table 1: (left) advection-diffusion, RMSE and mean posterior variance at
``t_max`` and over all times, mean (std) over 20 episodes per planner and prior; (right) ocean,
RMSE only, ``l_t = 100``. Our simulator, ocean data (OSTIA SST instead of MODIS reflectance)
and field units differ, so absolute values are not comparable; the planners' *ordering* per
prior and the *ratios* IIG-ST / IIG and IIG-ST / coverage are. The paper has no adaptive
planner, so orderings here rank IIG, IIG-ST and coverage only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from stipp_planner.experiments.aggregate import METRICS, TableRow, aggregate, format_mean_std

__all__ = [
    "PAPER_PLANNERS",
    "PAPER_TABLE1",
    "OrderingRow",
    "ordering_comparison",
    "ordering_markdown",
    "paper_table_markdown",
    "side_by_side_markdown",
]

#: Planners in the paper's table.
PAPER_PLANNERS: tuple[str, ...] = ("IIG", "IIG-ST", "coverage")

_NAN = math.nan
# (scenario, planner, l_s, l_t) -> {metric: (mean, std)}; std NaN for the deterministic
# coverage runs (not reported) and metrics the paper does not report are absent.
PAPER_TABLE1: dict[tuple[str, str, float, float], dict[str, tuple[float, float]]] = {}


def _put(scenario: str, planner: str, ls: float, lt: float, *cells: tuple[float, float]) -> None:
    names = [m for m, _ in METRICS][: len(cells)]
    PAPER_TABLE1[(scenario, planner, ls, lt)] = dict(zip(names, cells, strict=True))


for _p, _ls, _lt, _cells in (
    ("IIG", 30, 20, ((0.781, 0.066), (1.123, 0.072), (0.686, 0.0), (0.664, 0.001))),
    ("IIG", 30, 100, ((0.612, 0.096), (1.035, 0.098), (0.64, 0.005), (0.626, 0.006))),
    ("IIG", 100, 20, ((0.762, 0.113), (1.288, 0.179), (0.645, 0.007), (0.547, 0.004))),
    ("IIG", 100, 100, ((0.75, 0.222), (1.093, 0.116), (0.462, 0.02), (0.413, 0.025))),
    ("IIG-ST", 30, 20, ((0.733, 0.089), (1.092, 0.064), (0.686, 0.0), (0.665, 0.001))),
    ("IIG-ST", 30, 100, ((0.611, 0.121), (1.028, 0.135), (0.638, 0.005), (0.624, 0.006))),
    ("IIG-ST", 100, 20, ((0.768, 0.101), (1.3, 0.238), (0.64, 0.004), (0.547, 0.005))),
    ("IIG-ST", 100, 100, ((0.866, 0.194), (1.114, 0.117), (0.458, 0.014), (0.414, 0.017))),
    ("coverage", 30, 20, ((0.777, _NAN), (1.132, _NAN), (0.671, _NAN), (0.658, _NAN))),
    ("coverage", 30, 100, ((0.697, _NAN), (1.099, _NAN), (0.639, _NAN), (0.638, _NAN))),
    ("coverage", 100, 20, ((0.718, _NAN), (1.173, _NAN), (0.552, _NAN), (0.491, _NAN))),
    ("coverage", 100, 100, ((0.721, _NAN), (1.19, _NAN), (0.398, _NAN), (0.394, _NAN))),
):
    _put("advection", _p, float(_ls), float(_lt), *_cells)
for _p, _ls, _cells in (
    ("IIG", 5, ((6.654, 0.015), (5.499, 0.004))),
    ("IIG", 40, ((5.934, 0.382), (4.926, 0.087))),
    ("IIG", 100, ((3.835, 0.725), (3.777, 0.17))),
    ("IIG-ST", 5, ((6.658, 0.013), (5.499, 0.003))),
    ("IIG-ST", 40, ((5.846, 0.305), (4.904, 0.072))),
    ("IIG-ST", 100, ((4.1, 0.739), (3.698, 0.252))),
    ("coverage", 5, ((3.826, _NAN), (6.238, _NAN))),
    ("coverage", 40, ((3.281, _NAN), (5.506, _NAN))),
    ("coverage", 100, ((2.909, _NAN), (4.56, _NAN))),
):
    _put("ocean", _p, float(_ls), 100.0, *_cells)


def paper_table_markdown(scenario: str) -> str:
    """The paper's Table 1 half for ``scenario`` in the format of our tables."""
    keys = sorted((k for k in PAPER_TABLE1 if k[0] == scenario),
                  key=lambda k: (PAPER_PLANNERS.index(k[1]), k[2], k[3]))
    metrics = [(m, h) for m, h in METRICS
               if any(m in PAPER_TABLE1[k] for k in keys)]
    lines = ["| planner | l_s | l_t | " + " | ".join(h for _, h in metrics) + " |",
             "|---|---|---|" + "---:|" * len(metrics)]
    for k in keys:
        cells = [format_mean_std(*PAPER_TABLE1[k][m]) for m, _ in metrics]
        lines.append(f"| {k[1]} | {k[2]:g} | {k[3]:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class OrderingRow:
    """Paper vs ours for one prior and metric.

    Attributes:
        scenario: Scenario name.
        spatial_lengthscale: l_s.
        temporal_lengthscale: l_t.
        metric: Metric column.
        paper_order: Planners best first (lowest value), e.g. ``"IIG-ST < coverage < IIG"``.
        our_order: The same for our means.
        same_best: Whether the best planner agrees.
        same_order: Whether the whole order agrees.
        paper_st_vs_iig: Paper's IIG-ST / IIG ratio of means.
        our_st_vs_iig: Ours.
        paper_st_vs_coverage: Paper's IIG-ST / coverage ratio.
        our_st_vs_coverage: Ours.
    """

    scenario: str
    spatial_lengthscale: float
    temporal_lengthscale: float
    metric: str
    paper_order: str
    our_order: str
    same_best: bool
    same_order: bool
    paper_st_vs_iig: float
    our_st_vs_iig: float
    paper_st_vs_coverage: float
    our_st_vs_coverage: float


def _order(values: dict[str, float]) -> list[str]:
    return sorted(values, key=lambda p: (values[p], PAPER_PLANNERS.index(p)))


def ordering_comparison(rows: Sequence[dict[str, str]], scenario: str) -> list[OrderingRow]:
    """Compare our means with the paper's for every prior and metric both have.

    Args:
        rows: Episode rows.
        scenario: ``"advection"`` or ``"ocean"``.

    Returns:
        One row per (prior, metric) present in both, with all three planners.
    """
    ours: dict[tuple[str, float, float], TableRow] = {
        (r.planner, r.spatial_lengthscale, r.temporal_lengthscale): r
        for r in aggregate(rows, scenario=scenario)
    }
    priors = sorted({(k[2], k[3]) for k in PAPER_TABLE1 if k[0] == scenario})
    out = []
    for ls, lt in priors:
        for m, _ in METRICS:
            paper = {p: PAPER_TABLE1[(scenario, p, ls, lt)].get(m, (_NAN, _NAN))[0]
                     for p in PAPER_PLANNERS}
            mine = {p: ours[(p, ls, lt)].mean[m] for p in PAPER_PLANNERS if (p, ls, lt) in ours}
            if any(math.isnan(v) for v in paper.values()) or len(mine) != len(PAPER_PLANNERS):
                continue
            po, mo = _order(paper), _order(mine)
            out.append(OrderingRow(
                scenario=scenario, spatial_lengthscale=ls, temporal_lengthscale=lt, metric=m,
                paper_order=" < ".join(po), our_order=" < ".join(mo),
                same_best=po[0] == mo[0], same_order=po == mo,
                paper_st_vs_iig=paper["IIG-ST"] / paper["IIG"],
                our_st_vs_iig=mine["IIG-ST"] / mine["IIG"],
                paper_st_vs_coverage=paper["IIG-ST"] / paper["coverage"],
                our_st_vs_coverage=mine["IIG-ST"] / mine["coverage"]))
    return out


def ordering_markdown(comparison: Sequence[OrderingRow]) -> str:
    """Markdown table of :func:`ordering_comparison` (lower is better, best first)."""
    lines = ["| l_s | l_t | metric | paper: best first | ours: best first | same best | "
             "same order | IIG-ST/IIG paper | ours | IIG-ST/coverage paper | ours |",
             "|---:|---:|---|---|---|---|---|---:|---:|---:|---:|"]
    for r in comparison:
        lines.append(
            f"| {r.spatial_lengthscale:g} | {r.temporal_lengthscale:g} | {r.metric} | "
            f"{r.paper_order} | {r.our_order} | {'yes' if r.same_best else 'no'} | "
            f"{'yes' if r.same_order else 'no'} | {r.paper_st_vs_iig:.3f} | "
            f"{r.our_st_vs_iig:.3f} | {r.paper_st_vs_coverage:.3f} | "
            f"{r.our_st_vs_coverage:.3f} |")
    return "\n".join(lines) + "\n"


def side_by_side_markdown(rows: Sequence[dict[str, str]], scenario: str) -> str:
    """Our Table 1 and the paper's in one table: ``ours / paper`` in every cell.

    Rows are the priors and planners of either; a missing side shows ``-``.

    Args:
        rows: Episode rows.
        scenario: ``"advection"`` or ``"ocean"``.

    Returns:
        The markdown table with a trailing newline.
    """
    ours = {(r.planner, r.spatial_lengthscale, r.temporal_lengthscale): r
            for r in aggregate(rows, scenario=scenario)}
    paper = {(k[1], k[2], k[3]): v for k, v in PAPER_TABLE1.items() if k[0] == scenario}
    order = ("IIG", "IIG-ST", "IIG-adaptive", "IIG-ST-adaptive", "coverage", "coverage-matched")
    keys = sorted(set(ours) | set(paper),
                  key=lambda k: (order.index(k[0]) if k[0] in order else 9, k[1], k[2]))
    lines = ["| planner | l_s | l_t | " + " | ".join(f"{h} ours / paper" for _, h in METRICS)
             + " |", "|---|---|---|" + "---:|" * len(METRICS)]
    for k in keys:
        cells = []
        for m, _ in METRICS:
            mine = (format_mean_std(ours[k].mean[m], ours[k].std[m]) if k in ours else "-")
            theirs = (format_mean_std(*paper[k][m]) if k in paper and m in paper[k] else "-")
            cells.append(f"{mine} / {theirs}")
        lines.append(f"| {k[0]} | {k[1]:g} | {k[2]:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
