"""Advection-diffusion simulator: physics invariants, closed-form oracles, cache, CFL warning."""

from __future__ import annotations

import dataclasses
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from stipp_contract.errors import ConfigError, InvalidInputError, OutOfDomainError
from stipp_field_sim import advection_diffusion as ad

SMALL = ad.AdvectionDiffusionConfig(
    resolution=64, output_resolution=32, t_end=6.0, dt=1.0, substeps=4, parcel_speed=4.0,
    parcel_radius=50.0,
)


def _random_state(cfg: ad.AdvectionDiffusionConfig, seed: int = 1) -> ad.FluidState:
    rng = np.random.default_rng(seed)
    n = cfg.resolution
    u, v = ad.project(rng.normal(size=(n, n)), rng.normal(size=(n, n)), cfg.cell_size)
    return ad.FluidState(c=rng.random((n, n)), u=u, v=v)


def _rel_div(u: np.ndarray, v: np.ndarray, h: float) -> float:
    return float(np.abs(ad.divergence(u, v, h)).max() * h / max(np.abs(u).max(), np.abs(v).max()))


# Projection ------------------------------------------------------------------------------


def test_projection_is_divergence_free_and_idempotent() -> None:
    cfg = SMALL
    rng = np.random.default_rng(0)
    u0, v0 = rng.normal(size=(2, 64, 64))
    assert _rel_div(u0, v0, cfg.cell_size) > 0.1
    u, v = ad.project(u0, v0, cfg.cell_size)
    assert _rel_div(u, v, cfg.cell_size) < 1e-12
    u2, v2 = ad.project(u, v, cfg.cell_size)
    np.testing.assert_allclose(u2, u, atol=1e-12)
    np.testing.assert_allclose(v2, v, atol=1e-12)


def test_projection_removes_a_discrete_gradient_and_keeps_the_mean() -> None:
    h = 3.0
    rng = np.random.default_rng(2)
    p = rng.normal(size=(32, 32))
    gx = (np.roll(p, -1, 1) - p) / h  # centre-to-face gradient, as the projection's G
    gy = (np.roll(p, -1, 0) - p) / h
    u, v = ad.project(gx + 0.7, gy - 0.2, h)
    np.testing.assert_allclose(u, 0.7, atol=1e-12)
    np.testing.assert_allclose(v, -0.2, atol=1e-12)


# Invariants of the step ----------------------------------------------------------------


def test_constant_concentration_stays_constant() -> None:
    state = _random_state(SMALL)
    state = dataclasses.replace(state, c=np.full_like(state.c, 3.0))
    dt = 0.5 / ad.cfl_number(state, 1.0, SMALL)
    for _ in range(30):
        state = ad.step(state, dt, SMALL)
    np.testing.assert_allclose(state.c, 3.0, rtol=0, atol=1e-12)


def test_uniform_flow_stays_uniform() -> None:
    n = SMALL.resolution
    rng = np.random.default_rng(3)
    state = ad.FluidState(c=rng.random((n, n)), u=np.full((n, n), 1.5), v=np.full((n, n), -0.5))
    for _ in range(20):
        state = ad.step(state, 0.5, SMALL)
    np.testing.assert_allclose(state.u, 1.5, atol=1e-12)
    np.testing.assert_allclose(state.v, -0.5, atol=1e-12)


def test_step_keeps_velocity_divergence_free_and_conserves_mass() -> None:
    cfg = SMALL
    state = ad.initial_state(cfg)
    mass0 = state.c.sum()
    assert _rel_div(state.u, state.v, cfg.cell_size) < 1e-12
    for _ in range(40):
        state = ad.step(state, 0.25, cfg)
    assert _rel_div(state.u, state.v, cfg.cell_size) < 1e-12
    assert abs(state.c.sum() - mass0) / mass0 < 1e-12
    assert state.t == pytest.approx(10.0)


@pytest.mark.parametrize("velocity", [(1.3, 0.6), (-0.9, 1.1)])
def test_scalar_transport_matches_fourier_closed_form(velocity: tuple[float, float]) -> None:
    """Uniform flow: each Fourier mode is multiplied by the scheme's amplification factor."""
    cfg = dataclasses.replace(SMALL, diffusivity=0.8)
    n, h, dt, steps = cfg.resolution, cfg.cell_size, 0.9, 25
    uu, vv = velocity
    rng = np.random.default_rng(4)
    c0 = rng.random((n, n))
    state = ad.FluidState(c=c0, u=np.full((n, n), uu), v=np.full((n, n), vv))
    for _ in range(steps):
        state = ad.step(state, dt, cfg)
    k = 2 * np.pi * np.fft.fftfreq(n)
    kx, ky = k[None, :], k[:, None]

    def flux_symbol(w: float, kk: np.ndarray) -> np.ndarray:
        # D(F) with F_{i+1/2} = w+ c_i + w- c_{i+1}
        return (max(w, 0) + min(w, 0) * np.exp(1j * kk)) * (1 - np.exp(-1j * kk)) / h

    lap = (2 * np.cos(kx) - 2 + 2 * np.cos(ky) - 2) / h**2
    g = 1 - dt * (flux_symbol(uu, kx) + flux_symbol(vv, ky)) + dt * cfg.diffusivity * lap
    expected = np.fft.ifft2(np.fft.fft2(c0) * g**steps).real
    np.testing.assert_allclose(state.c, expected, atol=1e-11)


def test_step_is_pure_and_rejects_bad_dt() -> None:
    state = ad.initial_state(SMALL)
    copies = (state.c.copy(), state.u.copy(), state.v.copy())
    ad.step(state, 0.25, SMALL)
    for a, b in zip(copies, (state.c, state.u, state.v), strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(InvalidInputError, match="dt must be a finite number > 0, got -1"):
        ad.step(state, -1.0, SMALL)


def test_fast_path_matches_reference_step() -> None:
    cfg = SMALL
    s0 = ad.initial_state(cfg)
    ref = s0
    for _ in range(24):
        ref = ad.step(ref, 0.25, cfg)
    fast = ad._FastStepper(s0, cfg, workers=1)
    fast.advance(0.25, 24)
    for a, b in ((ref.c, fast.c), (ref.u, fast.u), (ref.v, fast.v)):
        assert np.abs(a - b).max() / np.abs(a).max() < 2e-5
    u, v = fast.u.astype(float), fast.v.astype(float)
    assert _rel_div(u, v, cfg.cell_size) < 1e-5


# Simulation, determinism, CFL -----------------------------------------------------------


def test_run_frames_conserves_mass_per_frame() -> None:
    times, frames = ad.run_frames(SMALL)
    np.testing.assert_allclose(times, np.arange(7.0))
    means = frames.astype(float).mean(axis=(1, 2))
    np.testing.assert_allclose(means, means[0], rtol=1e-5)
    s0 = ad.initial_state(SMALL)
    assert means[0] == pytest.approx(s0.c.mean(), rel=1e-6)


def test_simulation_is_deterministic_and_seeded() -> None:
    _, a = ad.run_frames(SMALL)
    _, b = ad.run_frames(SMALL)
    np.testing.assert_array_equal(a, b)
    _, c = ad.run_frames(dataclasses.replace(SMALL, seed=7))
    assert np.abs(c - a).max() > 1e-4
    flat = dataclasses.replace(SMALL, perturbation=0.0)
    _, d1 = ad.run_frames(flat)
    _, d2 = ad.run_frames(dataclasses.replace(flat, seed=7))
    np.testing.assert_array_equal(d1, d2)


def test_cfl_warning_says_how_to_fix_it() -> None:
    cfg = dataclasses.replace(SMALL, substeps=1, dt=3.0, t_end=3.0, viscosity=0.0, diffusivity=0.0)
    s0 = ad.initial_state(cfg)
    cfl = ad.cfl_number(s0, cfg.dt, cfg)
    assert 1.0 < cfl < 2.0
    with pytest.warns(RuntimeWarning, match=r"Increase substeps to at least \d+") as rec:
        ad.run_frames(cfg)
    needed = int(re.search(r"at least (\d+)", str(rec[0].message)).group(1))
    fixed = dataclasses.replace(cfg, substeps=needed)
    assert ad.cfl_number(s0, fixed.dt / fixed.substeps, fixed) <= 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ad.run_frames(fixed)


def test_unstable_run_raises_config_error() -> None:
    cfg = dataclasses.replace(SMALL, substeps=1, dt=3.0, t_end=90.0, diffusivity=20.0)
    with pytest.warns(RuntimeWarning, match="CFL number"), pytest.raises(
        ConfigError, match="simulation diverged.*increase substeps"
    ):
        ad.run_frames(cfg)


def test_default_config_is_the_paper_setting_and_is_stable() -> None:
    cfg = ad.AdvectionDiffusionConfig()
    assert (cfg.domain_size, cfg.t_end) == (500.0, 100.0)
    assert cfg.parcel_offset < cfg.domain_size / 2
    s0 = ad.initial_state(cfg)
    assert ad.cfl_number(s0, cfg.dt / cfg.substeps, cfg) < 0.9
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        field = ad.simulate(cfg, cache_dir=None)
    # The parcels travel towards each other: concentration-weighted distance from the centre
    # shrinks over the mission.
    gx, gy = np.meshgrid((np.arange(125) + 0.5) * 4.0, (np.arange(125) + 0.5) * 4.0)
    r = np.hypot(gx - 250.0, gy - 250.0)
    phys = field.to_physical(field.frames)
    dist = (phys * r).sum(axis=(1, 2)) / phys.sum(axis=(1, 2))
    assert dist[0] > 200 and dist[-1] < dist[0] - 60
    assert np.all(np.diff(dist[::10]) < 0)


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"output_resolution": 7}, r"output_resolution \(7\) must divide resolution \(64\)"),
        ({"viscosity": -1.0}, "viscosity must be a finite number >= 0, got -1.0"),
        ({"dt": 0.7}, r"dt \(0.7\) must divide t_end \(6.0\)"),
        ({"resolution": 4, "output_resolution": 4}, "resolution must be an integer >= 8, got 4"),
        ({"parcel_offset": 600.0}, r"parcel_offset \(600.0\) must be smaller than domain_size"),
        ({"seed": -1}, "seed must be a non-negative integer"),
    ],
)
def test_config_errors(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        dataclasses.replace(SMALL, **kwargs)


# Cache -------------------------------------------------------------------------------------


def test_simulate_caches_on_disk_by_config_hash(tmp_path: Path) -> None:
    f1 = ad.simulate(SMALL, cache_dir=tmp_path)
    path = tmp_path / "advection_diffusion" / f"{SMALL.cache_key()}.npz"
    assert path.is_file()
    stamp = path.stat().st_mtime_ns
    f2 = ad.simulate(SMALL, cache_dir=tmp_path)
    assert path.stat().st_mtime_ns == stamp
    np.testing.assert_array_equal(f1.frames, f2.frames)
    other = dataclasses.replace(SMALL, seed=3)
    assert other.cache_key() != SMALL.cache_key()
    ad.simulate(other, cache_dir=tmp_path)
    assert len(list((tmp_path / "advection_diffusion").glob("*.npz"))) == 2


def test_corrupt_cache_is_recomputed_with_a_warning(tmp_path: Path) -> None:
    ref = ad.simulate(SMALL, cache_dir=tmp_path)
    path = tmp_path / "advection_diffusion" / f"{SMALL.cache_key()}.npz"
    path.write_bytes(b"not a zip file")
    with pytest.warns(RuntimeWarning, match="ignoring unreadable advection-diffusion cache"):
        again = ad.simulate(SMALL, cache_dir=tmp_path)
    np.testing.assert_array_equal(again.frames, ref.frames)
    with np.load(path) as data:  # rewritten
        assert data["frames"].shape == (7, 32, 32)


def test_default_cache_dir_follows_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("STIPP_CACHE_DIR", str(tmp_path / "c"))
    assert ad.default_cache_dir() == tmp_path / "c"
    ad.simulate(SMALL)
    assert (tmp_path / "c" / "advection_diffusion" / f"{SMALL.cache_key()}.npz").is_file()
    monkeypatch.delenv("STIPP_CACHE_DIR")
    assert ad.default_cache_dir() == Path.home() / ".cache" / "stipp"


# Field interface ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_field() -> ad.AdvectionDiffusionField:
    return ad.simulate(SMALL, cache_dir=None)


def test_field_is_standardised_and_invertible(small_field: ad.AdvectionDiffusionField) -> None:
    _, phys = ad.run_frames(SMALL)
    fr = small_field.frames.astype(float)
    assert fr.mean() == pytest.approx(0.0, abs=1e-6)
    assert fr.std() == pytest.approx(1.0, rel=1e-6)
    np.testing.assert_allclose(small_field.to_physical(fr), phys, atol=1e-5)
    assert small_field.bounds == (0.0, 500.0, 0.0, 500.0)
    assert small_field.t_range == (0.0, 6.0)


def test_value_interpolates_frames(small_field: ad.AdvectionDiffusionField) -> None:
    f = small_field
    h = f.cell_size
    xc = (np.arange(32) + 0.5) * h
    gx, gy = np.meshgrid(xc, xc)
    np.testing.assert_allclose(f.value(gx, gy, 2.0), f.frames[2], atol=1e-6)
    np.testing.assert_allclose(
        f.value(gx, gy, 2.25), 0.75 * f.frames[2] + 0.25 * f.frames[3], atol=1e-6
    )
    # Bilinear between cell centres, periodic across the boundary (x = 0 is midway between
    # the last and first column centres).
    mid = f.value(gx[:, :1] + h / 2, gy[:, :1], 1.0)[:, 0]
    np.testing.assert_allclose(mid, 0.5 * (f.frames[1, :, 0] + f.frames[1, :, 1]), atol=1e-6)
    edge = f.value(np.zeros(32), xc, 1.0)
    np.testing.assert_allclose(edge, 0.5 * (f.frames[1, :, 0] + f.frames[1, :, -1]), atol=1e-6)


def test_snapshots_use_evaluation_grid_cell_centres(
    small_field: ad.AdvectionDiffusionField,
) -> None:
    f = small_field
    snaps = f.snapshots(np.array([0.0, 3.5, 6.0]), nx=25, ny=20)
    assert snaps.shape == (3, 20, 25)
    xs = (np.arange(25) + 0.5) * 20.0
    ys = (np.arange(20) + 0.5) * 25.0
    np.testing.assert_allclose(snaps[1, 4, 7], f.value(xs[7], ys[4], 3.5))
    np.testing.assert_allclose(f.snapshot(6.0, 25, 20), snaps[2])


def test_value_errors_and_outside_points(small_field: ad.AdvectionDiffusionField) -> None:
    f = small_field
    with pytest.raises(OutOfDomainError, match=r"time must lie in t_range \[0, 6\]"):
        f.value(10.0, 10.0, 6.5)
    with pytest.raises(InvalidInputError, match="must be finite"):
        f.value(np.nan, 10.0, 1.0)
    with pytest.raises(InvalidInputError, match="must broadcast together"):
        f.value(np.zeros(3), np.zeros(4), 1.0)
    out = f.value(np.array([-1.0, 250.0, 501.0]), 250.0, 1.0)
    assert np.isnan(out[0]) and np.isfinite(out[1]) and np.isnan(out[2])
    np.testing.assert_array_equal(f.is_valid([-1.0, 0.0, 500.0, np.nan], 1.0),
                                  [False, True, True, False])
