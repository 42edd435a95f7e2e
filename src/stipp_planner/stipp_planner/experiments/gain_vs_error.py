"""Whether a plan's information gain predicts how much it improves the map (issue 30, item 4).

The informed planners choose the branch of largest information gain (Booth & Carpin, Sec. III:
the entropy reduction summed over the space-time grid), which depends only on where and when
samples are taken. What a user gets is the map's error. For each replanning of a finished run,
this analysis sets the gain the tree reported for the chosen plan against the reduction of the
map's RMSE over the whole space-time grid that the plan's samples realised: the RMSE of the
posterior from the samples held when the plan was made, minus that from those held when the
next plan was made (the last plan: at the end of the mission), both with the episode's fixed
prior and scored as the episode was (:func:`~stipp_planner.experiments.runner.episode_truth`).
Also the realised reduction of the mean posterior variance over the same grid, which the gain
should predict, as a control. A rank correlation near 0 for the RMSE beside a high one for the
variance says the objective is met and does not carry over to the error.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.stats

from stipp_planner.experiments.runner import episode_truth, read_episodes
from stipp_planner.experiments.suites import Suite

__all__ = ["plan_outcomes", "write_gain_vs_error"]


def plan_outcomes(suite: Suite, run_dir: Path | str, *,
                  planners: Sequence[str] = ("IIG-ST", "IIG"),
                  settings: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """One row per replanning of the run's informed episodes: gain and realised reductions.

    Args:
        suite: The suite the run was made with (its scenarios give world and grid).
        run_dir: The run directory (``episodes.csv`` and the episode details).
        planners: Planners to include.
        settings: Setting keys to include (default every one).

    Returns:
        Rows with ``planner``, ``setting``, ``episode``, ``t``, ``gain``, ``new_samples``,
        ``rmse_reduction`` and ``variance_reduction``.
    """
    run_dir = Path(run_dir)
    out = []
    for row in read_episodes(run_dir / "episodes.csv"):
        if row["planner"] not in planners or (settings and row["setting"] not in settings):
            continue
        sc = suite.scenario(row["scenario"])
        setting = sc.setting(row["setting"])
        world_seed = int(row["world_seed"]) if row["world_seed"] else None
        truth, grid = episode_truth(sc, setting, world_seed)
        hyper = sc.config_for(setting).hyperparameters()
        detail = json.loads((run_dir / row["detail"]).read_text(encoding="utf-8"))
        samples = np.asarray(detail["samples"], dtype=float)
        noise = np.asarray(detail["noise_variance"], dtype=float)
        cuts = [int(r["n_samples"]) for r in detail["replans"]] + [samples.shape[0]]

        scores = {n: _map_scores(samples[:n], noise if noise.ndim == 0 else noise[:n],
                                 hyper, truth, grid) for n in sorted(set(cuts))}
        for k, plan in enumerate(detail["replans"]):
            report = plan["report"] or {}
            if report.get("gain") is None:
                continue
            before, after = scores[cuts[k]], scores[cuts[k + 1]]
            out.append({"planner": row["planner"], "setting": row["setting"],
                        "episode": int(row["episode"]), "t": float(plan["t"]),
                        "gain": float(report["gain"]), "new_samples": cuts[k + 1] - cuts[k],
                        "rmse_reduction": before[0] - after[0],
                        "variance_reduction": before[1] - after[1]})
    return out


def _map_scores(samples: np.ndarray, noise: np.ndarray, hyper: Any, truth: np.ndarray,
                grid: Any) -> tuple[float, float]:
    """RMSE and mean posterior variance over the space-time grid of the map from ``samples``."""
    from stipp_planner.evaluation.metrics import evaluate_samples

    if samples.shape[0] == 0:  # the prior: mean 0, variance the outputscale
        return float(np.sqrt(np.nanmean(truth ** 2))), float(hyper.outputscale)
    m = evaluate_samples(samples, noise, hyper, truth, grid)
    return m.rmse_all, m.mean_variance_all


def _correlations(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per planner over every plan ("all"), then per planner and setting."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["planner"], "all"), []).append(r)
        groups.setdefault((r["planner"], r["setting"]), []).append(r)
    out = []
    for (planner, setting), mine in sorted(groups.items(), key=lambda kv: (
            kv[0][0], kv[0][1] != "all", kv[0][1])):
        gain = np.array([r["gain"] for r in mine])
        rmse = np.array([r["rmse_reduction"] for r in mine])
        line: dict[str, Any] = {"planner": planner, "setting": setting, "plans": len(mine),
                                "worse_share": float(np.mean(rmse < 0.0))}
        for col in ("rmse_reduction", "variance_reduction"):
            rho, p = scipy.stats.spearmanr(gain, np.array([r[col] for r in mine]))
            line[f"{col}_spearman"], line[f"{col}_p"] = float(rho), float(p)
        out.append(line)
    return out


def write_gain_vs_error(rows: list[dict[str, Any]], out_dir: Path | str) -> list[Path]:
    """Write ``gain_vs_error.csv``, ``gain_vs_error.md`` and ``gain_vs_error.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "gain_vs_error.csv", out / "gain_vs_error.md", out / "gain_vs_error.png"]
    with files[0].open("w", encoding="utf-8", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["planner"])
        writer.writeheader()
        writer.writerows(rows)
    corr = _correlations(rows)
    lines = ["# A plan's information gain against the map improvement it realised", "",
             "Spearman rank correlation over the replannings (one point per plan), over every "
             "plan and per setting; 'worse' is the share of plans after whose samples the "
             "map's RMSE t_all was higher than before.", "",
             "| planner | setting | plans | worse | rho (gain, RMSE t_all reduction) | p | "
             "rho (gain, mean-variance reduction) | p |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for c in corr:
        lines.append(f"| {c['planner']} | {c['setting']} | {c['plans']} | "
                     f"{c['worse_share']:.0%} | {c['rmse_reduction_spearman']:+.3f} | "
                     f"{c['rmse_reduction_p']:.3g} | {c['variance_reduction_spearman']:+.3f} | "
                     f"{c['variance_reduction_p']:.3g} |")
    files[1].write_text("\n".join(lines) + "\n", encoding="utf-8")
    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    for ax, col, label in zip(axs, ("rmse_reduction", "variance_reduction"),
                              ("RMSE t_all reduction", "mean-variance reduction"),
                              strict=True):
        for planner in sorted({r["planner"] for r in rows}):
            mine = [r for r in rows if r["planner"] == planner]
            ax.scatter([r["gain"] for r in mine], [r[col] for r in mine], s=8, alpha=0.6,
                       label=planner)
        ax.axhline(0.0, color="0.5", linewidth=0.8)
        ax.set_xlabel("information gain of the chosen plan")
        ax.set_ylabel(f"realised {label}")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(files[2], dpi=120)
    plt.close(fig)
    return files
