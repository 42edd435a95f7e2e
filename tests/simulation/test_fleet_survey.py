"""``survey --robots N``: the fleet driver and its JSON on the paper's advection field."""

from __future__ import annotations

import json

import numpy as np
import pytest

from stipp_planner.simulation.fleet_survey import run_fleet, vehicle_seed
from stipp_planner.simulation.survey_cli import main, run

SMALL = ("grid_nx: 8\ngrid_ny: 8\ngrid_nt: 11\nmax_iterations: 15\nbound_lattice: 4\n"
         "max_wall_time: 60.0\n")


def test_survey_robots_json_has_per_vehicle_entries(tmp_path, capsys) -> None:  # noqa: ANN001
    cfg = tmp_path / "small.yaml"
    cfg.write_text(SMALL)
    out = tmp_path / "fleet.json"
    assert main(["--robots", "2", "--config", str(cfg), "--seed", "3", "--quiet",
                 "--json", str(out)]) == 0
    line = capsys.readouterr().out
    assert "robots=2 coordination=sequential observations=42" in line
    info = json.loads(out.read_text())
    assert [r["n_samples"] for r in info["robots"]] == [21, 21]
    assert info["n_samples"] == 42 and len(info["samples"]) == 42
    assert info["path_length"] == pytest.approx(sum(r["path_length"] for r in info["robots"]))
    for key in ("rmse_t_max", "mean_variance_t_max", "mean_simultaneous_distance"):
        assert np.isfinite(info[key])
    assert info["min_separation"] == 25.0 and len(info["rounds"]) == 10
    samples = np.array(info["samples"])
    owner = np.array(info["vehicle_of_sample"])
    a, b = samples[owner == 0], samples[owner == 1]
    assert np.hypot(*(a[1:, :2] - b[1:, :2]).T).min() >= 25.0 - 1e-6


def test_one_robot_is_the_survey_command(tmp_path) -> None:  # noqa: ANN001
    from stipp_planner.planning.config import load_planner_config

    cfg = tmp_path / "small.yaml"
    cfg.write_text(SMALL)
    config = load_planner_config(cfg)
    single, m1 = run("IIG-ST", config, 5)
    fleet, m2 = run_fleet("IIG-ST", config, 5, 1)
    np.testing.assert_array_equal(fleet.samples_X, single.samples_X)
    assert m2["rmse_t_max"] == m1["rmse_t_max"] and np.isnan(m2["mean_simultaneous_distance"])
    assert vehicle_seed(5, 0) == 5 and vehicle_seed(5, 1) != vehicle_seed(5, 2)


def test_robots_errors(capsys) -> None:  # noqa: ANN001
    assert main(["--robots", "0", "--planner", "circle"]) == 2
    assert "robots must be an int >= 1" in capsys.readouterr().err
    # A fleet on one's own raster runs (tests/simulation/test_raster_survey_rules.py); one
    # vehicle's node graph is not a fleet's.
    assert main(["--robots", "2", "--netcdf", "x.nc", "--variable", "v", "--write-params",
                 "p.yaml"]) == 2
    assert "--write-params writes one vehicle's node graph" in capsys.readouterr().err
    assert main(["--robots", "2", "--netcdf", "x.nc", "--variable", "v"]) == 2
    assert "NetCDF file not found: x.nc" in capsys.readouterr().err
