"""Evaluation of a survey's final map (Booth & Carpin, Section V, Table 1 and Figure 3).

ROS-free; shared by the headless experiments and the offline bag evaluator.
"""

from __future__ import annotations

from stipp_planner.evaluation.metrics import (
    MapMetrics,
    evaluate_map,
    evaluate_samples,
    final_map,
)

__all__ = ["MapMetrics", "evaluate_map", "evaluate_samples", "final_map"]
