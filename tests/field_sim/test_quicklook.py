"""Quicklook rendering and its command line."""

from __future__ import annotations

from pathlib import Path

import matplotlib.image
import netCDF4
import numpy as np
import pytest

from stipp_contract.errors import InvalidInputError, OutOfDomainError
from stipp_field_sim import advection_diffusion as ad
from stipp_field_sim.ocean import OceanField
from stipp_field_sim.quicklook import main, render_frames, render_strip

SMALL = ad.AdvectionDiffusionConfig(resolution=32, output_resolution=16, t_end=4.0,
                                    substeps=2, parcel_speed=3.0)


def island_field() -> OceanField:
    x = np.linspace(0.0, 100.0, 11)
    frames = np.array(np.broadcast_to(x[None, None, :] * np.ones((2, 11, 1)), (2, 11, 11)))
    frames[:, 4:7, 4:7] = np.nan
    return OceanField(frames, x, x, np.array([0.0, 1.0]), name="island")


def test_strip_has_one_panel_per_time_and_grey_land(tmp_path: Path) -> None:
    f = ad.simulate(SMALL, cache_dir=None)
    one = render_strip(f, [0.0], tmp_path / "one.png", nx=16, ny=16)
    three = render_strip(f, [0.0, 2.0, 4.0], tmp_path / "sub" / "three.png", nx=16, ny=16)
    img1, img3 = matplotlib.image.imread(one), matplotlib.image.imread(three)
    assert img3.shape[1] > 2 * img1.shape[1] and img3.shape[2] == 4
    island = matplotlib.image.imread(render_strip(island_field(), [0.5], tmp_path / "i.png"))
    grey = np.all(np.abs(island[..., :3] - 0.6) < 0.01, axis=-1)
    assert grey.sum() > 1000  # land drawn as grey, not as a colour of the scale
    plain = matplotlib.image.imread(one)
    assert np.all(np.abs(plain[..., :3] - 0.6) < 0.01, axis=-1).sum() < 200  # text edges


def test_render_frames_writes_one_png_per_time(tmp_path: Path) -> None:
    paths = render_frames(island_field(), [0.0, 0.5, 1.0], tmp_path / "frames", nx=8, ny=8)
    assert [p.name for p in paths] == ["frame_000.png", "frame_001.png", "frame_002.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)


def test_render_errors(tmp_path: Path) -> None:
    f = island_field()
    with pytest.raises(OutOfDomainError, match="time must lie in t_range"):
        render_strip(f, [2.0], tmp_path / "x.png")
    with pytest.raises(InvalidInputError, match="times must hold at least one time"):
        render_strip(f, [], tmp_path / "x.png")
    with pytest.raises(InvalidInputError, match="unknown matplotlib colormap 'nope'"):
        render_strip(f, [0.0], tmp_path / "x.png", cmap="nope")
    with pytest.raises(InvalidInputError, match="nx must be a positive integer"):
        render_strip(f, [0.0], tmp_path / "x.png", nx=0)
    (tmp_path / "file").write_text("")
    with pytest.raises(InvalidInputError, match="cannot write .*file/x.png"):
        render_strip(f, [0.0], tmp_path / "file" / "x.png")


def test_cli_default_ocean(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ocean.png"
    assert main(["ocean", "--out", str(out), "--n-frames", "2", "--nx", "17", "--ny", "18",
                 "--frames-dir", str(tmp_path / "fr")]) == 0
    assert out.is_file() and len(list((tmp_path / "fr").glob("*.png"))) == 2
    assert f"wrote {out}" in capsys.readouterr().out


def test_cli_advdiff_uses_the_cache(tmp_path: Path) -> None:
    out = tmp_path / "ad.png"
    assert main(["advdiff", "--cache-dir", str(tmp_path / "cache"), "--times", "0", "50",
                 "--out", str(out), "--nx", "25", "--ny", "25"]) == 0
    assert out.is_file()
    key = ad.AdvectionDiffusionConfig().cache_key()
    assert (tmp_path / "cache" / "advection_diffusion" / f"{key}.npz").is_file()


def test_cli_netcdf(tmp_path: Path) -> None:
    path = tmp_path / "sst.nc"
    with netCDF4.Dataset(path, "w") as ds:
        for name, n in (("time", 2), ("lat", 4), ("lon", 5)):
            ds.createDimension(name, n)
        t = ds.createVariable("time", "f8", ("time",))
        t.units = "days since 2020-01-01"
        t[:] = [0.0, 7.0]
        for name, vals, units in (("lat", np.arange(4.0), "degrees_north"),
                                  ("lon", np.arange(5.0), "degrees_east")):
            c = ds.createVariable(name, "f8", (name,))
            c.units = units
            c[:] = vals
        ds.createVariable("sst", "f4", ("time", "lat", "lon"))[:] = np.random.default_rng(
            0).random((2, 4, 5))
    out = tmp_path / "nc.png"
    assert main(["ocean", "--netcdf", str(path), "--variable", "sst", "--bbox", "0", "3", "0",
                 "3", "--time-step", "3.5", "--out", str(out), "--n-frames", "3"]) == 0
    assert out.is_file()


@pytest.mark.parametrize(
    "argv,message",
    [
        (["ocean", "--times", "400"], "quicklook: error: time must lie in t_range [0, 364]"),
        (["ocean", "--netcdf", "x.nc"], "quicklook: error: --netcdf needs --variable"),
        (["ocean", "--variable", "sst"], "quicklook: error: --variable, --bbox and --time-step "
                                         "need --netcdf"),
        (["ocean", "--netcdf", "missing.nc", "--variable", "sst"],
         "quicklook: error: NetCDF file not found: missing.nc"),
        (["ocean", "--n-frames", "0"], "quicklook: error: --n-frames must be >= 1, got 0"),
    ],
)
def test_cli_errors_exit_2_with_a_message(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--out", str(tmp_path / "x.png")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err, err


def test_cli_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0 and "usage: quicklook" in capsys.readouterr().out
