"""Experiments: reproduce Booth & Carpin's Table 1 and Figures 2-4 with one command.

Sec. IV ("Experimental Evaluation and Discussion"): the informed planners (IIG-ST, IIG and the
adaptive variant) and a coverage baseline survey the advection-diffusion field and an ocean
raster under fixed spatiotemporal priors; the final maps, all computed with the same kernel,
are scored by RMSE and mean posterior variance at ``t_max`` and over all times.

* :mod:`.suites`: the named suites (``table1-advection``, ``table1-ocean``, ``table1``,
  ``quick``) and their settings;
* :mod:`.runner`: the driver loop, one CSV row per episode as it returns, resumable;
* :mod:`.engines`: where episodes run (in-process, a process pool, :mod:`.dask_engine`);
* :mod:`.aggregate`: Table 1 in the paper's format, mean (std);
* :mod:`.statistics`: paired IIG-ST vs IIG comparisons (CI and Wilcoxon signed-rank test);
* :mod:`.plots`: Figure 2, 3 and 4 style PNGs;
* :mod:`.cli`: the ``experiments`` console script.

ROS-free.
"""

from __future__ import annotations

from stipp_planner.experiments.suites import SUITE_NAMES, Scenario, Setting, Suite, get_suite

__all__ = ["SUITE_NAMES", "Scenario", "Setting", "Suite", "get_suite"]
