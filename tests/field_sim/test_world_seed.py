"""Seeded advection worlds and the time scale (issue 30, item 1).

A seeded world draws its parcels from ``world_seed``: the same seed gives the same field, another
seed another one, and ``world_seed=None`` stays the paper's layout and cache key. The time
scale is the Navier-Stokes scaling ``t -> t / s``: the same world as impulse, viscosity and
diffusivity all times ``s``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json

import numpy as np
import pytest

from stipp_contract.errors import ConfigError
from stipp_field_sim.advection_diffusion import (
    SCHEME_VERSION,
    AdvectionDiffusionConfig,
    initial_state,
    parcel_layout,
    simulate,
)
from stipp_field_sim.worlds import WorldSpec, make_world

# A small world: 40 x 40 cells of 12.5 units, 10 frames.
SMALL = AdvectionDiffusionConfig(resolution=40, output_resolution=20, t_end=10.0, substeps=2)


def _field(**kw):
    return make_world(WorldSpec("advection_diffusion",
                                advection=dataclasses.replace(SMALL, **kw), use_cache=False))


def test_the_same_seed_gives_the_same_field_and_another_seed_another() -> None:
    a, b, c = _field(world_seed=3), _field(world_seed=3), _field(world_seed=4)
    np.testing.assert_array_equal(a.frames, b.frames)
    assert not np.allclose(a.frames, c.frames, atol=0.05)
    assert parcel_layout(a.config) == parcel_layout(b.config) != parcel_layout(c.config)


def test_seeded_parcels_stay_near_their_corners_and_move_oppositely() -> None:
    size = SMALL.domain_size
    for seed in range(20):
        lay = parcel_layout(dataclasses.replace(SMALL, world_seed=seed))
        (ax, ay), (bx, by) = lay.centres
        # Opposite corners: the centres lie on either side of the domain centre.
        assert (ax - size / 2) * (bx - size / 2) < 0 and (ay - size / 2) * (by - size / 2) < 0
        assert all(0.75 * SMALL.parcel_radius <= r <= 1.25 * SMALL.parcel_radius
                   for r in lay.radii)
        # A heads within 20 degrees of the line to the centre.
        to_centre = np.array([size / 2 - ax, size / 2 - ay])
        v = np.array(lay.velocity)
        cos = v @ to_centre / (np.linalg.norm(v) * np.linalg.norm(to_centre))
        assert cos >= np.cos(np.radians(20.0)) - 1e-12
        assert np.linalg.norm(v) == pytest.approx(SMALL.parcel_speed)


def test_no_seed_is_the_papers_layout_and_keeps_the_cache_key() -> None:
    cfg = AdvectionDiffusionConfig()
    lay = parcel_layout(cfg)
    assert lay.centres == ((100.0, 100.0), (400.0, 400.0))
    assert lay.radii == (40.0, 40.0) and lay.perturbation_seed == cfg.seed
    assert lay.velocity == pytest.approx((10.0 / np.sqrt(2.0),) * 2)
    # The key of the fields before world_seed and time_scale existed.
    old = {k: v for k, v in dataclasses.asdict(cfg).items()
           if k not in ("world_seed", "time_scale")}
    want = hashlib.sha256(json.dumps({"scheme": SCHEME_VERSION, **old},
                                     sort_keys=True).encode()).hexdigest()
    assert cfg.cache_key() == want
    assert dataclasses.replace(cfg, world_seed=0).cache_key() != want
    assert dataclasses.replace(cfg, time_scale=2.0).cache_key() != want


def test_the_time_scale_is_impulse_viscosity_and_diffusivity_scaled_together() -> None:
    base = dataclasses.replace(SMALL, world_seed=5, substeps=4)
    scaled = simulate(dataclasses.replace(base, time_scale=2.0), cache_dir=None)
    same = simulate(dataclasses.replace(base, parcel_speed=2 * base.parcel_speed,
                                        viscosity=2 * base.viscosity,
                                        diffusivity=2 * base.diffusivity), cache_dir=None)
    np.testing.assert_allclose(scaled.frames, same.frames, atol=1e-4)
    slow = simulate(base, cache_dir=None)
    assert not np.allclose(scaled.frames[-1], slow.frames[-1], atol=0.05)


def test_a_seeded_world_conserves_its_mass() -> None:
    cfg = dataclasses.replace(SMALL, world_seed=8, standardise=False)
    field = simulate(cfg, cache_dir=None)
    mass = field.frames.sum(axis=(1, 2))
    np.testing.assert_allclose(mass, mass[0], rtol=1e-4)
    assert float(initial_state(cfg).c.max()) <= 2.0


@pytest.mark.parametrize(("kw", "text"), [
    ({"world_seed": -1}, "world_seed must be None or a non-negative integer, got -1"),
    ({"world_seed": 1.5}, "world_seed must be None or a non-negative integer, got 1.5"),
    ({"time_scale": 0.0}, "time_scale must be a finite number > 0, got 0.0"),
    ({"time_scale": float("inf")}, "time_scale must be a finite number > 0, got inf"),
])
def test_bad_world_seeds_and_time_scales_are_refused(kw, text) -> None:
    with pytest.raises(ConfigError, match=text.replace(".", r"\.")):
        AdvectionDiffusionConfig(**kw)


def test_automatic_substeps_size_each_seeded_world_for_its_own_flow() -> None:
    from stipp_field_sim.advection_diffusion import cfl_number, resolved_substeps

    auto = dataclasses.replace(SMALL, substeps=0, parcel_speed=30.0)
    counts = set()
    for seed in range(6):
        cfg = dataclasses.replace(auto, world_seed=seed)
        n = resolved_substeps(cfg)
        counts.add(n)
        assert 1.5 * cfl_number(initial_state(cfg), cfg.dt / n, cfg) <= 0.7 + 1e-12
        assert cfg.solver_dt == pytest.approx(cfg.dt / n)
    # The auto world equals the same world with its count written out.
    cfg = dataclasses.replace(auto, world_seed=2)
    fixed = dataclasses.replace(cfg, substeps=resolved_substeps(cfg))
    np.testing.assert_array_equal(simulate(cfg, cache_dir=None).frames,
                                  simulate(fixed, cache_dir=None).frames)
    assert resolved_substeps(SMALL) == SMALL.substeps
    with pytest.raises(ConfigError, match="substeps must be an integer >= 0, got -1"):
        dataclasses.replace(SMALL, substeps=-1)
