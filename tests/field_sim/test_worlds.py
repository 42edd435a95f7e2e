"""The one world factory: scenario names, specs from node parameters, t_max checks, starts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stipp_contract.errors import ConfigError, OutOfDomainError
from stipp_field_sim.advection_diffusion import AdvectionDiffusionConfig
from stipp_field_sim.ocean import OceanField
from stipp_field_sim.worlds import (
    SCENARIOS,
    RasterSource,
    WorldSpec,
    make_world,
    place_start,
    scenario_name,
)

SMALL = AdvectionDiffusionConfig(resolution=32, output_resolution=16, substeps=2, t_end=4.0)


def test_one_set_of_names_with_the_old_spelling_as_an_alias() -> None:
    assert SCENARIOS == ("advection_diffusion", "ocean", "netcdf")
    assert scenario_name("advection") == "advection_diffusion"
    assert scenario_name("ocean") == "ocean"
    with pytest.raises(ConfigError, match=r"unknown scenario 'lake'; expected one of "
                       r"\['advection_diffusion', 'ocean', 'netcdf'\]"):
        make_world(WorldSpec("lake"))


def test_the_alias_builds_the_same_world() -> None:
    a = make_world(WorldSpec("advection", advection=SMALL, use_cache=False))
    b = make_world(WorldSpec("advection_diffusion", advection=SMALL, use_cache=False))
    pts = np.array([[10.0, 20.0, 1.0], [250.0, 250.0, 3.5]])
    np.testing.assert_array_equal(a.value(*pts.T), b.value(*pts.T))


def test_field_sim_parameters_name_the_world() -> None:
    params = {"scenario": "advection_diffusion", "t_max": 4.0, "ad_domain_size": 500.0,
              "ad_resolution": 32, "ad_output_resolution": 16, "ad_substeps": 2, "ad_dt": 1.0,
              "field_seed": 0, "use_cache": False}
    spec = WorldSpec.from_parameters(params)
    assert spec.advection == SMALL and spec.t_max == 4.0 and not spec.use_cache
    netcdf = {"scenario": "netcdf", "t_max": 1.0, "netcdf": "", "variable": "v",
              "bbox": [math.nan] * 4}
    with pytest.raises(ConfigError, match="scenario netcdf needs the parameters netcdf"):
        WorldSpec.from_parameters(netcdf)
    with pytest.raises(ConfigError, match=r"bbox must be \[lon0, lon1, lat0, lat1\] or four"):
        WorldSpec.from_parameters({**netcdf, "netcdf": "x.nc", "bbox": [0.0, 1.0, math.nan,
                                                                          math.nan]})
    with pytest.raises(ConfigError, match="scenario netcdf needs a raster"):
        make_world(WorldSpec("netcdf"))


def test_a_mission_beyond_the_data_is_refused(tmp_path) -> None:
    from cf_files import LAT, write_cf

    path = write_cf(tmp_path / "a.nc", np.arange(0.0, 2.01, 0.25),
                    values=np.ones((4, LAT.size, 9)))
    world = make_world(WorldSpec("netcdf", raster=RasterSource(str(path), "v")))
    end = world.t_range[1]
    with pytest.raises(ConfigError, match=f"t_max {end + 1:g} days is beyond the data of"):
        make_world(WorldSpec("netcdf", raster=RasterSource(str(path), "v"), t_max=end + 1))


def test_place_start_centre_nan_coordinates_and_errors() -> None:
    x, y = np.arange(11.0), np.arange(11.0)
    frames = np.ones((2, 11, 11))
    frames[:, 4:7, 4:7] = np.nan  # land at the centre
    field = OceanField(frames, x, y, np.arange(2.0))
    (sx, sy), how = place_start(field, (math.nan, math.nan), default_clearance=2.0)
    assert bool(field.is_valid(sx, sy)) and "the water nearest the centre" in how
    assert place_start(field, (math.nan, 1.0))[0] == (5.0, 1.0)  # x: the centre's
    with pytest.raises(OutOfDomainError, match=r"start \(5, 5\) is on land; the nearest valid "
                       r"start is \(.*\) \(start_x:=.* start_y:=.*\)"):
        place_start(field, (5.0, 5.0))
    with pytest.raises(OutOfDomainError, match=r"outside the domain .* \(--start-xy "):
        place_start(field, (20.0, 5.0), unit=" km", hint="--start-xy {x:.2f} {y:.2f}")
