"""Mean sensitivity of a finished run (issue 13, item 3): final maps with a data-dependent mean.

Booth & Carpin score every planner's final map as the GP posterior of its samples (Sec. V).
Our runs use a zero prior mean (:func:`stipp_planner.experiments.runner.compute_episode`). The
paper's ocean coverage row at l_s = 5 km (RMSE t_max 3.83 against 6.65 for the informed
planners, which sit at the prior) cannot come from a zero-mean GP with 5 km kernels and 27
samples over 1500 x 1000 km, which suggests its coverage map used a data-dependent mean. This
module rescores every episode of a run directory twice, from the samples stored in its JSON
detail, on the same kernel, grid and truth as the run:

* ``zero``: prior mean 0, which must reproduce the stored metrics (a check that the truth and
  the grid were rebuilt correctly; :class:`~stipp_planner.errors.DataError` otherwise);
* ``sample-mean``: a constant prior mean equal to the mean of the episode's own sample values,
  the same rule for every planner (the posterior variance is unchanged).

Outputs, in the run directory unless told otherwise: ``mean_sensitivity.csv`` (one row per
episode, :data:`CSV_COLUMNS`) and ``mean_sensitivity.md`` (mean RMSE per scenario, setting and
planner under both means, and the coverage-vs-informed pattern against the paper's Table 1).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from stipp_planner.errors import DataError, InvalidInputError
from stipp_planner.experiments.suites import COVERAGE_MATCHED, COVERAGE_PLANNER, INFORMED

__all__ = ["CSV_COLUMNS", "RULES", "rescore_episode", "run_mean_sensitivity",
           "summary_markdown"]

#: The prior-mean rules, in table order.
RULES: tuple[str, ...] = ("zero", "sample-mean")
#: Columns of ``mean_sensitivity.csv``.
CSV_COLUMNS: tuple[str, ...] = (
    "scenario", "setting", "planner", "episode", "n_observations", "prior_mean",
    "rmse_t_max_zero", "rmse_all_zero", "rmse_t_max_sample_mean", "rmse_all_sample_mean",
    "stored_rmse_t_max", "stored_rmse_all",
)
#: Largest allowed difference between the recomputed zero-mean metrics and the stored ones.
TOLERANCE = 1e-9
_METRICS = ("rmse_t_max", "rmse_all")


def rescore_episode(detail: dict[str, Any], hyperparameters: Any, truth: np.ndarray,
                    grid: Any) -> dict[str, float]:
    """RMSE t_max and t_all of one episode's final map under both prior means.

    Args:
        detail: The episode's JSON detail (``samples`` ``(n, 4)`` as x, y, t, value;
            ``noise_variance``).
        hyperparameters: The run's kernel for the episode's setting.
        truth: Ground truth on ``grid``, shape ``(nt, ny, nx)``; NaN = land.
        grid: The run's evaluation grid.

    Returns:
        ``prior_mean`` (the sample mean [field units]) and ``rmse_t_max_zero``,
        ``rmse_all_zero``, ``rmse_t_max_sample_mean``, ``rmse_all_sample_mean``.

    Raises:
        InvalidInputError: If the episode has no samples or the metrics reject the inputs.
    """
    from stipp_planner.evaluation.metrics import evaluate_samples

    samples = np.asarray(detail["samples"], dtype=float).reshape(-1, 4)
    if samples.shape[0] == 0:
        raise InvalidInputError(f"episode {detail.get('key')}: expected samples, found none")
    c = float(np.mean(samples[:, 3]))
    out: dict[str, float] = {"prior_mean": c}
    for rule, mean in (("zero", 0.0), ("sample_mean", c)):
        m = evaluate_samples(samples, detail["noise_variance"], hyperparameters, truth, grid,
                             prior_mean=mean)
        out[f"rmse_t_max_{rule}"] = m.rmse_t_max
        out[f"rmse_all_{rule}"] = m.rmse_all
    return out


def _scenario_tools(suite_doc: dict[str, Any], scenario: str) -> tuple[Any, Any]:
    """``(config mapping, raster source or None)`` of ``scenario`` in ``suite.json``."""
    from stipp_planner.experiments.plots import _source

    for sc in suite_doc["fingerprint"]["scenarios"]:
        if sc["name"] == scenario:
            return sc["config"], _source(suite_doc, scenario)
    raise InvalidInputError(f"suite.json has no scenario {scenario!r}")


def run_mean_sensitivity(run_dir: Path | str, out_dir: Path | str | None = None, *,
                         tolerance: float = TOLERANCE,
                         progress: Callable[[int, int], None] | None = None) -> list[Path]:
    """Rescore every episode of a run under both prior means; write the CSV and the table.

    The config of each episode is its scenario's in ``suite.json`` with the setting's length
    scales; field, grid and truth are rebuilt as :func:`~stipp_planner.experiments.runner.
    compute_episode` builds them.

    Args:
        run_dir: Run directory (``suite.json``, ``episodes.csv``, ``episodes/`` details).
        out_dir: Where to write (default: ``run_dir``).
        tolerance: Largest allowed ``|zero-mean - stored|`` of either RMSE (JSON metrics).
        progress: Called with ``(done, total)`` after each episode.

    Returns:
        The written files.

    Raises:
        DataError: If a recomputed zero-mean RMSE differs from the stored one by more than
            ``tolerance`` (the truth, grid or kernel was not rebuilt as the run had it).
        InvalidInputError: If the run directory lacks its files.
    """
    # The runner's own grid and truth builders: the check below proves they match the run.
    from stipp_planner.experiments.runner import _grid, _truth, read_episodes, scenario_world
    from stipp_planner.planning.config import planner_config_from_mapping

    base = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else base
    suite_path = base / "suite.json"
    if not suite_path.is_file():
        raise InvalidInputError(f"{base}: expected a run directory with suite.json")
    suite_doc = json.loads(suite_path.read_text(encoding="utf-8"))
    rows = read_episodes(base / "episodes.csv")
    if not rows:
        raise InvalidInputError(f"{base}: expected episodes in episodes.csv, found none")
    results: list[dict[str, Any]] = []
    worst = 0.0
    for i, row in enumerate(rows):
        mapping, source = _scenario_tools(suite_doc, row["scenario"])
        cfg = planner_config_from_mapping(mapping).replace(
            spatial_lengthscale=float(row["spatial_lengthscale"]),
            temporal_lengthscale=float(row["temporal_lengthscale"]))
        field_ = scenario_world(row["scenario"], source)
        grid = _grid(field_, cfg)
        truth = _truth(row["scenario"], cfg.t_max, cfg.grid_nx, cfg.grid_ny, cfg.grid_nt,
                       source)
        detail = json.loads((base / row["detail"]).read_text(encoding="utf-8"))
        scores = rescore_episode(detail, cfg.hyperparameters(), truth, grid)
        for metric in _METRICS:
            stored = float(detail["metrics"][metric])
            diff = abs(scores[f"{metric}_zero"] - stored)
            worst = max(worst, diff)
            csv_diff = abs(float(row[metric]) - stored)
            if not (diff <= tolerance and csv_diff <= 1e-5 * max(1.0, abs(stored))):
                raise DataError(
                    f"{row['detail']}: recomputed zero-mean {metric} "
                    f"{scores[f'{metric}_zero']!r} differs from the stored {stored!r} "
                    f"(CSV {row[metric]}) by more than {tolerance:g}: the truth, grid or "
                    "kernel is not the run's")
        results.append({
            "scenario": row["scenario"], "setting": row["setting"], "planner": row["planner"],
            "episode": int(row["episode"]), "n_observations": int(row["n_observations"]),
            **scores, "stored_rmse_t_max": float(detail["metrics"]["rmse_t_max"]),
            "stored_rmse_all": float(detail["metrics"]["rmse_all"]),
        })
        if progress is not None:
            progress(i + 1, len(rows))
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "mean_sensitivity.csv"
    with csv_path.open("w", encoding="utf-8", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=CSV_COLUMNS)
        writer.writeheader()
        for r in results:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v)
                             for k, v in r.items()})
    md_path = out / "mean_sensitivity.md"
    md_path.write_text(summary_markdown(results, worst_check=worst), encoding="utf-8")
    return [csv_path, md_path]


def _planner_order(planners: Sequence[str]) -> list[str]:
    order = [*INFORMED, COVERAGE_PLANNER, COVERAGE_MATCHED]
    return sorted(set(planners), key=lambda p: (order.index(p) if p in order else len(order), p))


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if values else math.nan


def summary_markdown(results: Sequence[dict[str, Any]], *, worst_check: float) -> str:
    """The per-setting table and the coverage-vs-informed pattern of :func:`run_mean_sensitivity`.

    Args:
        results: Rows as written to ``mean_sensitivity.csv`` (floats unformatted).
        worst_check: Largest ``|zero-mean - stored|`` RMSE difference found.

    Returns:
        Markdown text.
    """
    from stipp_planner.experiments.paper import PAPER_TABLE1

    groups: dict[tuple[str, str], dict[str, list[dict[str, Any]]]] = {}
    for r in results:
        groups.setdefault((r["scenario"], r["setting"]), {}).setdefault(
            r["planner"], []).append(r)
    lines = [
        "# Mean sensitivity of the final maps",
        "",
        "Every episode's final map recomputed from its stored samples with the run's kernel, "
        "grid and truth: prior mean zero (as the run) and a constant prior mean equal to the "
        "mean of the episode's own sample values (the same rule for every planner). Mean "
        "RMSE over episodes (coverage rows: one episode). The zero-mean maps reproduce the "
        f"stored metrics of all {len(results)} episodes to {worst_check:.1e} (largest "
        "difference).",
        "",
        "| scenario | setting | planner | n | mean c | RMSE t_max zero | RMSE t_max c | "
        "RMSE t_all zero | RMSE t_all c |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for (scenario, setting), by_planner in sorted(groups.items()):
        for planner in _planner_order(list(by_planner)):
            rs = by_planner[planner]
            vals = [_mean([r[k] for r in rs]) for k in (
                "prior_mean", "rmse_t_max_zero", "rmse_t_max_sample_mean", "rmse_all_zero",
                "rmse_all_sample_mean")]
            lines.append(f"| {scenario} | {setting} | {planner} | {len(rs)} | "
                         + " | ".join(f"{v:.3f}" for v in vals) + " |")
    lines += [
        "",
        "## Coverage against the informed planners",
        "",
        "Ratio coverage / mean of IIG and IIG-ST (the paper's informed rows), RMSE t_max and "
        "t_all; below 1: coverage better. The paper's ratios are from its Table 1.",
        "",
        "| scenario | setting | t_max zero | t_max c | t_max paper | t_all zero | t_all c | "
        "t_all paper |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for (scenario, setting), by_planner in sorted(groups.items()):
        informed = [r for p in ("IIG", "IIG-ST") for r in by_planner.get(p, [])]
        cov = by_planner.get(COVERAGE_PLANNER, [])
        if not informed or not cov:
            continue
        ls = float(setting.split("-")[0][2:])
        lt = float(setting.split("-")[1][2:])
        cells = []
        for metric in _METRICS:
            for rule in ("zero", "sample_mean"):
                key = f"{metric}_{rule}"
                cells.append(_mean([r[key] for r in cov]) / _mean([r[key] for r in informed]))
            paper = [PAPER_TABLE1.get((scenario, p, ls, lt)) for p in
                     ("IIG", "IIG-ST", "coverage")]
            cells.append(paper[2][metric][0] / _mean([paper[0][metric][0],
                                                      paper[1][metric][0]])
                         if all(p is not None and metric in p for p in paper) else math.nan)
        lines.append(f"| {scenario} | {setting} | "
                     + " | ".join("" if math.isnan(v) else f"{v:.2f}" for v in cells) + " |")
    return "\n".join(lines) + "\n"
