"""``survey --netcdf`` on what a field day brings (issue 25, item 8): the CLI end to end.

A seconds time axis (exit 2 naming ``--time-spacing``), ``--fill-value``, the start an error
suggests (run, it plans), ``--static`` on a file with no time axis, and ``--robots N``. The
rasters are small xarray fixtures (:mod:`raster_fixtures`): an island of radius 15 cells at
the centre of 101 x 81 cells of 0.01 deg.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from raster_fixtures import write_island

from stipp_field_sim.worlds import WorldSpec, make_world, place_fleet_starts, place_start
from stipp_planner.planning.safe_water import water_predicate
from stipp_planner.simulation.survey_cli import main

#: A small map grid and 11 samples in 20 days: the surveys of these tests take seconds.
SMALL = "grid_nx: 10\ngrid_ny: 10\ngrid_nt: 6\nmax_iterations: 20\nmax_wall_time: 30.0\n"


@pytest.fixture
def fast(tmp_path: Path) -> list[str]:
    """``survey`` options of a quick survey (a small config, given length scales)."""
    cfg = tmp_path / "small.yaml"
    cfg.write_text(SMALL, encoding="utf-8")
    return ["--variable", "sst", "--lengthscales", "20", "40", "--config", str(cfg),
            "--t-max", "20", "--sampling-interval", "2", "--quiet"]


def test_a_seconds_time_axis_is_exit_2_naming_time_spacing(tmp_path: Path, capsys,  # noqa: ANN001
                                                            fast: list[str]) -> None:
    path = write_island(tmp_path / "s.nc", times=np.arange(1.0, 301.0),
                        time_units="seconds since 1970-01-01")
    out = tmp_path / "s.json"
    assert main(["--netcdf", str(path), *fast, "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert "survey: error:" in err and "counts seconds" in err and "300 rasters" in err
    assert "--time-spacing DAYS" in err
    assert not out.exists()  # no survey ran
    assert main(["--netcdf", str(path), *fast, "--time-spacing", "30.44", "--json",
                 str(out)]) == 0
    assert json.loads(out.read_text())["n_samples"] == 11


def test_fill_value_names_a_sentinel_of_ones_own(tmp_path: Path, capsys,  # noqa: ANN001
                                                 fast: list[str]) -> None:
    path = write_island(tmp_path / "f.nc")
    import xarray as xr

    with xr.open_dataset(path) as ds:
        ds = ds.load()
    ds["sst"][:, :, :10] = 555.0  # a western strip written with the user's own fill
    ds.to_netcdf(tmp_path / "own.nc", encoding={"sst": {"_FillValue": None}})
    argv = ["--netcdf", str(tmp_path / "own.nc"), *fast, "--json", str(tmp_path / "o.json")]
    assert main(argv) == 0
    land = int(re.search(r"(\d+) land cells", capsys.readouterr().out).group(1))
    assert main([*argv, "--fill-value", "555"]) == 0
    assert int(re.search(r"(\d+) land cells", capsys.readouterr().out).group(1)) == (
        land + 81 * 10)


def test_the_suggested_start_is_one_the_planner_plans_from(tmp_path: Path, capsys,  # noqa: ANN001
                                                          fast: list[str]) -> None:
    path = write_island(tmp_path / "island.nc")
    argv = ["--netcdf", str(path), *fast]
    assert main([*argv, "--start-xy", "50", "40"]) == 2
    err = capsys.readouterr().err
    hint = re.search(r"is on land; the nearest valid start is .* \(--start-xy (\S+) (\S+)\)", err)
    assert hint, err
    out = tmp_path / "suggested.json"
    assert main([*argv, "--start-xy", hint.group(1), hint.group(2), "--json", str(out)]) == 0
    info = json.loads(out.read_text())
    assert info["stop"] == "t_max" and info["n_samples"] == 11
    # The rule behind it: the suggestion is water the planners' buffer accepts.
    field = make_world(WorldSpec("netcdf", raster=_source(path)))
    safe = water_predicate(field, 20.0)
    for x, y in [(50.0, 40.0), (55.0, 40.0), (45.0, 50.0)]:
        with pytest.raises(Exception, match=r"the nearest valid start is \((\S+), (\S+)\) km"
                           ) as exc:
            place_start(field, (x * 1.04, y * 1.11), is_valid=safe, unit=" km")
        sx, sy = (float(v) for v in re.search(r"valid start is \((\S+), (\S+)\)",
                                               str(exc.value)).groups())
        assert safe(sx, sy)


def _source(path: Path):  # noqa: ANN202
    from stipp_field_sim.worlds import RasterSource

    return RasterSource(str(path), "sst")


def test_static_surveys_a_file_with_no_time_axis(tmp_path: Path, capsys,  # noqa: ANN001
                                                 fast: list[str]) -> None:
    path = write_island(tmp_path / "bathy.nc", times=False)
    argv = ["--netcdf", str(path), *fast]
    assert main(argv) == 2
    assert "no time axis" in capsys.readouterr().err
    out = tmp_path / "static.json"
    assert main([*argv, "--static", "30", "--json", str(out)]) == 0
    info = json.loads(out.read_text())
    assert info["stop"] == "t_max" and info["n_samples"] == 11
    assert info["settings"]["t_max"] == pytest.approx(20.0)


@pytest.mark.parametrize("robots", [1, 3])
def test_robots_survey_ones_own_raster(tmp_path: Path, robots: int, fast: list[str]) -> None:
    path = write_island(tmp_path / "island.nc")
    out = tmp_path / "fleet.json"
    assert main(["--netcdf", str(path), *fast, "--robots", str(robots), "--json",
                 str(out)]) == 0
    info = json.loads(out.read_text())
    assert len(info["robots"]) == robots
    assert all(r["stop"] == "t_max" and r["n_samples"] == 11 for r in info["robots"])
    assert info["n_samples"] == 11 * robots and "prior_rmse_t_max" in info
    field = make_world(WorldSpec("netcdf", raster=_source(path)))
    starts = [tuple(r["start"]) for r in info["robots"]]
    assert all(bool(field.is_valid(x, y)) for x, y in starts)
    assert len(set(starts)) == robots


def test_fleet_starts_on_land_are_moved_to_water_the_planners_accept(tmp_path: Path) -> None:
    field = make_world(WorldSpec("netcdf", raster=_source(write_island(tmp_path / "i.nc"))))
    safe = water_predicate(field, 20.0)  # buffer 5 km: the circle of radius 20 km is too close
    starts = place_fleet_starts(field, 4, is_valid=safe)
    assert all(safe(x, y) for x, y in starts)
    assert len(set(starts)) == 4
