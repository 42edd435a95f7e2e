"""Surveys of a user's own raster: land, starts, routed coverage, derived defaults, the CLI.

A synthetic island raster (a disc of NaN in a 100 x 80 km box, linear values) checks the land rules
with exact geometry; the real OC-CCI chlorophyll file around Oahu (``data/``) runs ``survey
--netcdf`` end to end with every planner on the defaults derived from the file, each of whose final
maps must beat the all-prior map (except the circle, see its test).
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import netCDF4
import numpy as np
import pytest
from stipp_testing import data_file, installed_executable

from stipp_field_sim.ocean import OceanField
from stipp_field_sim.worlds import RasterSource, land_mask_source, land_mask_spec, place_start
from stipp_planner.errors import ConfigError, InvalidInputError, OutOfDomainError
from stipp_planner.planning.config import PlannerConfig
from stipp_planner.planning.coverage import (
    coverage_waypoints,
    legs_are_safe,
    polyline_length,
    polyline_waypoints,
    route_around_land,
)
from stipp_planner.planning.planners import PLANNER_NAMES
from stipp_planner.planning.safe_water import water_predicate
from stipp_planner.simulation.raster_survey import derive_config
from stipp_planner.simulation.simulated_survey import START_WORDING
from stipp_planner.simulation.survey_cli import main

OAHU = "oc-cci-chlor_a-oahu-monthly.nc"


def island_field() -> OceanField:
    """101 x 81 km, 1 km cells, an island of radius 15 km at the centre (50, 40)."""
    return _island(15.0, (50.0, 40.0))


def _island(radius: float, centre: tuple[float, float]) -> OceanField:
    x, y = np.arange(101.0), np.arange(81.0)
    gx, gy = np.meshgrid(x, y)
    frames = np.stack([gx + gy + 10.0 * k for k in range(5)])
    frames[:, np.hypot(gx - centre[0], gy - centre[1]) <= radius] = np.nan
    return OceanField(frames, x, y, 10.0 * np.arange(5))


def test_default_start_is_the_water_nearest_the_centre_half_a_step_from_land() -> None:
    field = island_field()
    safe = water_predicate(field, step_length=20.0)  # buffer 5 km
    (x, y), how = place_start(field, None, is_valid=safe, **START_WORDING)
    # The centre is land; the start is 15 + 10 km (half a step) from the island's centre.
    assert math.hypot(x - 50.0, y - 40.0) == pytest.approx(25.0, abs=1.0)
    assert "water nearest the centre" in how and "10 km, half a step, clear of land" in how
    no_land = OceanField(np.ones((2, 3, 3)), np.arange(3.0), np.arange(3.0), np.arange(2.0))
    no_land_start = place_start(no_land, None, is_valid=water_predicate(no_land, 1.0))
    assert no_land_start[0] == (1.0, 1.0)


def test_a_start_on_land_names_the_nearest_valid_start() -> None:
    field = island_field()
    with pytest.raises(OutOfDomainError, match=r"start \(55, 40\) km is on land; the nearest "
                       r"valid start is \(6[56]\.\d\d, (39|40)\.\d\d\) km \(--start-xy 6"):
        place_start(field, (55.0, 40.0), **START_WORDING)
    with pytest.raises(OutOfDomainError, match=r"closer than the clearance 5 km to land; the "
                       r"nearest valid start is \(7[01]\.\d\d"):
        place_start(field, (67.0, 40.0), clearance=5.0, **START_WORDING)
    with pytest.raises(OutOfDomainError, match="outside the domain"):
        place_start(field, (-1.0, 40.0), **START_WORDING)
    assert place_start(field, (80.0, 40.0), clearance=5.0)[0] == (80.0, 40.0)


@pytest.mark.parametrize("pattern", ["circle", "lemniscate", "lawnmower"])
def test_coverage_patterns_are_routed_around_land_with_the_budget_kept(pattern: str) -> None:
    field = _island(15.0, (40.0, 30.0))  # off-centre: every pattern crosses it
    safe = water_predicate(field, step_length=20.0)
    wp = coverage_waypoints(pattern, field.bounds, 25, 400.0, sampling_interval=5.0,
                            max_step=20.0, is_safe=safe)
    assert wp.shape[0] > 25  # pass-through vertices between the observations
    # No leg touches land (checked every 50 m), and every vertex keeps the buffer.
    assert legs_are_safe(wp, lambda x, y: bool(field.is_valid(x, y)), 0.05)
    assert all(safe(x, y) for x, y in wp[:, :2])
    assert polyline_length(wp) == pytest.approx(400.0, rel=1e-9)
    # A waypoint at every sampling instant: the vehicle passes the observation points on time.
    assert all(np.any(np.abs(wp[:, 2] - 5.0 * k) < 1e-9) for k in range(25))
    assert wp[-1, 2] == pytest.approx(120.0)
    speeds = np.hypot(*np.diff(wp[:, :2], axis=0).T) / np.diff(wp[:, 2])
    np.testing.assert_allclose(speeds, 400.0 / 24 / 5.0, rtol=1e-6)


def test_a_pattern_on_water_is_not_routed() -> None:
    field = island_field()
    small = (0.0, 30.0, 0.0, 30.0)  # the south-west corner, clear of the island
    safe = water_predicate(field, step_length=8.0)
    wp = coverage_waypoints("circle", small, 9, 80.0, max_step=20.0, is_safe=safe)
    np.testing.assert_array_equal(wp, coverage_waypoints("circle", small, 9, 80.0,
                                                         max_step=20.0))


def test_routing_fails_clearly_when_water_is_split() -> None:
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 0.0]])

    def wall(x: float, y: float) -> bool:  # a wall from edge to edge at x = 5
        return abs(x - 5.0) > 1.0

    with pytest.raises(InvalidInputError, match="no water route joins them"):
        route_around_land(square, wall, (0.0, 10.0, 0.0, 10.0), 0.5)
    with pytest.raises(InvalidInputError,
                       match="budget needs 10.0 map units per sampling interval"):
        polyline_waypoints(square, 3, 20.0, max_step=5.0)


def test_derived_settings_follow_the_raster() -> None:
    field = island_field()  # 5 rasters 10 days apart: span 40 days
    cfg, how = derive_config(field, PlannerConfig(), lengthscales=(10.0, 30.0))
    assert cfg.t_max == 40.0 and cfg.sampling_interval == pytest.approx(40.0 / 24)
    assert cfg.replanning_interval == pytest.approx(2 * 40.0 / 24)
    assert cfg.step_length == pytest.approx(0.25 * 80.0)  # a quarter of the shorter side
    assert cfg.coverage_observations == 25
    assert cfg.coverage_path_length == pytest.approx(0.8 * 24 * 20.0)
    assert (cfg.spatial_lengthscale, cfg.temporal_lengthscale) == (10.0, 30.0)
    assert "(derived: the data's span" in how["t_max"] and "(given)" in how["lengthscales"]
    with pytest.raises(ConfigError, match=r"t_max 50 days is beyond the data, which end at "
                       r"t = 40 days"):
        derive_config(field, PlannerConfig(), t_max=50.0, lengthscales=(10.0, 30.0))


def test_land_mask_spec_round_trips() -> None:
    src = RasterSource("/data/a#b.nc", "chlor_a", (201.5, 202.5, 21.0, 22.0))
    spec = land_mask_spec(src)
    assert spec == "netcdf:/data/a#b.nc#chlor_a@201.5,202.5,21,22"
    assert land_mask_source(spec) == src
    assert land_mask_source("netcdf:/x.nc#v") == RasterSource("/x.nc", "v")
    with pytest.raises(InvalidInputError, match="must read netcdf:PATH#VARIABLE"):
        land_mask_source("netcdf:/x.nc")
    # The user's own fill sentinel travels with the land (issue 25).
    own = RasterSource("/x.nc", "v", (175.0, -175.0, 1.0, 2.0), fill_value=-1.5)
    assert land_mask_spec(own) == "netcdf:/x.nc#v@175,-175,1,2!-1.5"
    assert land_mask_source(land_mask_spec(own)) == own
    with pytest.raises(InvalidInputError, match="optionally !FILL"):
        land_mask_source("netcdf:/x.nc#v!nan")


def write_island_file(path: Path) -> Path:
    field = island_field()
    lon = 200.0 + np.arange(101) * 0.01
    lat = 20.0 + np.arange(81) * 0.01
    with netCDF4.Dataset(path, "w") as ds:
        ds.createDimension("time", 5)
        ds.createDimension("lat", 81)
        ds.createDimension("lon", 101)
        t = ds.createVariable("time", "f8", ("time",))
        t.units = "days since 2021-01-01"
        t[:] = 10.0 * np.arange(5)
        ds.createVariable("lat", "f8", ("lat",))[:] = lat
        ds["lat"].units = "degrees_north"
        ds.createVariable("lon", "f8", ("lon",))[:] = lon
        ds["lon"].units = "degrees_east"
        v = ds.createVariable("sst", "f8", ("time", "lat", "lon"), fill_value=np.nan)
        v[:] = np.where(np.isnan(field.frames), np.nan, field.to_physical(field.frames))
    return path


def test_survey_netcdf_on_a_synthetic_island(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    path = write_island_file(tmp_path / "island.nc")
    out = tmp_path / "lemniscate.json"
    argv = ["--netcdf", str(path), "--variable", "sst", "--lengthscales", "20", "40",
            "--max-iterations", "20"]
    assert main([*argv, "--planner", "lemniscate", "--json", str(out), "--quiet"]) == 0
    info = json.loads(out.read_text())
    assert info["routed_around_land"] and info["stop"] == "t_max" and info["n_samples"] == 25
    text = capsys.readouterr().out
    assert "t_max              40 days (derived" in text
    # A start on the island: exit 2 naming the nearest valid start.
    assert main([*argv, "--start-xy", "50", "40"]) == 2
    assert "is on land; the nearest valid start is" in capsys.readouterr().err
    # A start near the coast but closer than --clearance: the same error, naming a start.
    assert main([*argv, "--start-xy", "52", "63", "--clearance", "3"]) == 2
    assert "closer than the clearance 3 km to land; the nearest valid start is" in (
        capsys.readouterr().err)
    # No plan (a start by the coast, inside the planners' buffer; 1 tree iteration): exit 3
    # with the reason. (The island is an ellipse on the map: 0.01 deg is 1.04 km x 1.11 km.)
    assert main([*argv, "--start-xy", "52", "63", "--max-iterations", "1", "--json",
                 str(out)]) == 3
    err = capsys.readouterr().err
    assert "the survey ended early (stop=no_plan): no plan found at t = 0" in err
    assert json.loads(out.read_text())["stop_detail"].startswith("no plan found at t = 0")
    assert main(["--variable", "sst"]) == 2
    assert "the raster options need --netcdf" in capsys.readouterr().err


@pytest.fixture(scope="module")
def oahu_default(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """``survey --netcdf OAHU --variable chlor_a --planner IIG-ST --json F``, as installed."""
    path = data_file(OAHU)
    out = tmp_path_factory.mktemp("oahu") / "iig-st.json"
    proc = subprocess.run(
        [str(installed_executable("stipp_planner", "survey")), "--netcdf", str(path),
         "--variable", "chlor_a", "--planner", "IIG-ST", "--json", str(out), "--quiet"],
        capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for line in ("t_max              744 days (derived", "sampling_interval  31 days (derived",
                 "lengthscales       l_s", "start              ("):
        assert line in proc.stdout
    return json.loads(out.read_text())


def check_sane(info: dict, planner: str) -> None:
    assert info["planner"] == planner and info["stop"] == "t_max", info.get("stop_detail")
    assert info["n_samples"] == 25
    assert info["path_length"] > 0
    assert info["rmse_t_max"] < info["prior_rmse_t_max"]
    assert info["rmse_all"] < info["prior_rmse_all"]


def test_survey_netcdf_iig_st_on_the_real_file(oahu_default: dict) -> None:
    check_sane(oahu_default, "IIG-ST")
    assert oahu_default["settings"]["t_max"] == 744.0
    assert not oahu_default["routed_around_land"]


@pytest.mark.parametrize("planner", [p for p in PLANNER_NAMES if p not in ("IIG-ST", "circle")])
def test_survey_netcdf_every_planner_on_the_real_file(oahu_default: dict, planner: str,
                                                      tmp_path: Path) -> None:
    # The defaults derived from the file, the length scales of its fit (as IIG-ST's run got).
    s = oahu_default["settings"]
    out = tmp_path / f"{planner}.json"
    assert main(["--netcdf", str(data_file(OAHU)), "--variable", "chlor_a", "--planner",
                 planner, "--lengthscales", str(s["spatial_lengthscale"]),
                 str(s["temporal_lengthscale"]), "--json", str(out), "--quiet"]) == 0
    info = json.loads(out.read_text())
    check_sane(info, planner)
    assert info["routed_around_land"] == (planner in ("lemniscate", "lawnmower"))


def test_survey_netcdf_circle_on_the_real_file(oahu_default: dict, tmp_path: Path) -> None:
    # The circle (radius 35 % of the 74 km side about the centre) is routed along Oahu's coast,
    # so all 25 samples lie in one ring: it completes, but its map is no better than the prior
    # (measured: RMSE at t_max 0.799 against 0.789), unlike every other planner's.
    s = oahu_default["settings"]
    out = tmp_path / "circle.json"
    assert main(["--netcdf", str(data_file(OAHU)), "--variable", "chlor_a", "--planner",
                 "circle", "--lengthscales", str(s["spatial_lengthscale"]),
                 str(s["temporal_lengthscale"]), "--json", str(out), "--quiet"]) == 0
    info = json.loads(out.read_text())
    assert info["stop"] == "t_max" and info["n_samples"] == 25 and info["routed_around_land"]
    assert math.isfinite(info["rmse_all"]) and info["rmse_all"] < 1.1 * info["prior_rmse_all"]
