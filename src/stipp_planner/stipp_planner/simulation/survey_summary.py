"""What a headless survey reports: its final-map metrics and its JSON summary.

Booth & Carpin, Sec. "Experimental setting": the final map is the GP posterior of all samples
under the spatiotemporal kernel, scored by its RMSE against the truth at ``t_max``, with the
number of observations and the path length. Shared by ``survey`` (one vehicle,
:mod:`~stipp_planner.simulation.survey_cli`) and the fleet surveys
(:mod:`~stipp_planner.simulation.fleet_survey`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.receding_horizon import SurveyResult, describe_stop

__all__ = ["final_map_metrics", "summary"]


def final_map_metrics(
    result: SurveyResult, field_: Any, config: PlannerConfig
) -> dict[str, float]:
    """RMSE and mean posterior variance of the final map at ``t_max``.

    The map is the GP posterior of all samples with the config's spatiotemporal kernel,
    evaluated on the ``grid_nx x grid_ny`` cell centres at ``t_max`` and compared with the
    field's snapshot there.

    Returns:
        ``{"rmse_t_max": ..., "mean_variance_t_max": ...}``.
    """
    from stipp_field_sim.field import evaluation_grid
    from stipp_planner.gp.posterior import SpatioTemporalGP

    gp = SpatioTemporalGP(config.hyperparameters(), mean=0.0)
    gp.add_observations(result.samples_X, result.samples_y, noise_variance=result.noise_variance)
    gx, gy = evaluation_grid(field_.bounds, config.grid_nx, config.grid_ny)
    t_eval = min(config.t_max, field_.t_range[1])
    pts = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, t_eval)])
    mean, var = gp.predict(pts)
    truth = np.asarray(field_.snapshot(t_eval, config.grid_nx, config.grid_ny)).ravel()
    return {
        "rmse_t_max": float(np.sqrt(np.mean((np.asarray(mean) - truth) ** 2))),
        "mean_variance_t_max": float(np.mean(var)),
    }


def summary(result: SurveyResult, metrics: dict[str, float]) -> dict[str, Any]:
    """JSON-serialisable summary of a survey and its metrics."""
    replans = []
    for r in result.replans:
        rep = r.report
        replans.append({
            "t": r.t, "n_samples": r.n_samples, "wall_time_s": r.wall_time,
            "n_waypoints": int(r.waypoints.shape[0]),
            "tree_size": None if rep is None else rep.tree_size,
            "iterations": None if rep is None else rep.iterations,
            "stop_reason": None if rep is None else rep.stop_reason,
            "gain_nats": None if rep is None else rep.gain,
            "predicted_variance": None if rep is None else rep.predicted_variance,
            "pruned": None if rep is None else rep.pruned,
            "hyperparameters": None if rep is None else rep.hyperparameters,
        })
    return {
        "planner": result.planner,
        "observations": result.n_observations,
        "n_samples": result.n_observations,
        "path_length": result.path_length,
        "stop": result.stop,
        "stop_detail": describe_stop(result),
        **metrics,
        "samples": result.samples_X.tolist(),
        "values": result.samples_y.tolist(),
        "replans": replans,
    }
