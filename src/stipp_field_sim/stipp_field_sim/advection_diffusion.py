r"""Advection-diffusion ground truth: two fluid parcels under incompressible Navier-Stokes.

Implements the synthetic environment of Booth & Carpin, Sec. IV-A "Experimental setting": "Two
fluid parcels are initialized with inversely-proportional velocities, at opposite corners of a
500 x 500-unit gridded environment. The fluid parcels advect and diffuse according to the
Navier-Stokes equations for an incompressible fluid, implemented as a forward-differencing
discretization without boundary conditions."

Model (velocity :math:`\mathbf{u} = (u, v)`, concentration :math:`c`):

.. math::

    \partial_t \mathbf{u} + (\mathbf{u}\cdot\nabla)\mathbf{u}
        = -\nabla p + \nu \nabla^2 \mathbf{u}, \qquad \nabla\cdot\mathbf{u} = 0, \qquad
    \partial_t c + \nabla\cdot(\mathbf{u} c) = \kappa \nabla^2 c .

Discretisation (one step of length ``dt``, :func:`step`):

* Staggered (MAC) grid of ``resolution x resolution`` square cells over the square domain
  (default 250 x 250 cells of 2 x 2 units; ``resolution=500`` gives 1-unit cells at about 8 times
  the cost, since the explicit step must also halve):
  ``c[j, i]`` at the centre of cell ``(i, j)``, ``u[j, i]`` on its right face, ``v[j, i]`` on its
  top face. Arrays are indexed ``[y, x]``.
* "Without boundary conditions" is read as periodic wrap-around (what ``np.roll`` stencils give):
  no walls, nothing enters or leaves, and the pressure solve is exact by FFT.
* Forward (explicit) Euler in time; first-order upwind advection (which adds a numerical
  diffusion of about :math:`|u|\Delta x/2`); 5-point Laplacian for viscosity :math:`\nu` and
  diffusivity :math:`\kappa`. The scalar is advanced in flux (conservative) form
  with the face velocities, so the total amount :math:`\sum c\,\Delta x^2` is conserved to
  round-off, a constant concentration stays constant and the centroid of a blob moves exactly
  with a uniform flow.
* Pressure projection (Chorin): solve :math:`D G p = D \mathbf{u}^*` with the face-to-centre
  divergence :math:`D` and centre-to-face gradient :math:`G` by FFT, then
  :math:`\mathbf{u} = \mathbf{u}^* - G p`. The discrete divergence :math:`D\mathbf{u}` is zero to
  round-off (relative ``1e-12`` in float64, ``1e-5`` in the float32 fast path).
* Stability: the explicit scheme is monotone when
  :math:`C = \Delta t\,(\max|u| + \max|v|)/\Delta x + 4\Delta t\max(\nu,\kappa)/\Delta x^2 \le 1`;
  :func:`check_cfl` warns (``RuntimeWarning``) with the number of substeps that fixes it.

Scalar convention: the stored concentration is standardised to mean 0 and standard deviation 1
over the whole stored space-time volume (all frames, all cells), so a zero-mean GP with unit prior
variance is a sensible prior; ``physical = value * scale + offset`` recovers the simulated
concentration (parcel peak = 1, background = 0, arbitrary concentration units).

:func:`simulate` runs a float32 fast path (preallocated buffers, ``scipy.fft``) of the same
scheme; :func:`step` is the plain float64 reference it is tested against. Results are cached on
disk keyed by a hash of the configuration (:func:`default_cache_dir`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import scipy.fft

from stipp_contract.errors import ConfigError, DataError, InvalidInputError
from stipp_field_sim.field import ScalarField

__all__ = [
    "SCHEME_VERSION",
    "AdvectionDiffusionConfig",
    "FluidState",
    "AdvectionDiffusionField",
    "ParcelLayout",
    "initial_state",
    "parcel_layout",
    "step",
    "project",
    "resolved_substeps",
    "divergence",
    "cfl_number",
    "check_cfl",
    "simulate",
    "default_cache_dir",
    "run_frames",
]

#: Bumped whenever the numerical scheme changes, so stale cache files are not reused.
SCHEME_VERSION = "advdiff-mac-upwind-v1"


@dataclass(frozen=True)
class AdvectionDiffusionConfig:
    r"""Parameters of the two-parcel advection-diffusion simulation (paper defaults).

    Attributes:
        domain_size: Side of the square domain ``[0, L] x [0, L]`` [map units] (paper: 500).
        resolution: Simulation cells per side (cell size ``L / resolution``; default 2 units).
        t_end: Simulated duration, from t = 0 [time units] (paper: time budget 100).
        dt: Interval between stored frames [time units]; must divide ``t_end``.
        substeps: Explicit solver steps per frame (solver step ``dt * time_scale / substeps``);
            0: sized automatically for this world's initial flow (:func:`resolved_substeps`),
            so seeded worlds of one configuration each get a stable step.
        viscosity: Kinematic viscosity :math:`\nu` [map units^2 / time unit].
        diffusivity: Scalar diffusivity :math:`\kappa` [map units^2 / time unit].
        parcel_radius: Gaussian standard deviation of each parcel [map units].
        parcel_offset: Distance of each parcel centre from its corner along x and y
            [map units]; parcel A sits at ``(offset, offset)``, parcel B at
            ``(L - offset, L - offset)``.
        parcel_speed: Initial speed of parcel A, heading to the domain centre
            [map units / time unit] (before the pressure projection, which roughly halves it).
        velocity_ratio: Parcel B's velocity is ``-velocity_ratio`` times parcel A's (the paper's
            "inversely-proportional velocities": equal and opposite by default).
        perturbation: Amplitude of a smooth random perturbation of the initial parcel velocity,
            relative to ``parcel_speed``; breaks the exact mirror symmetry (0 disables it).
        seed: Seed of the ``numpy.random.Generator`` drawing the perturbation.
        output_resolution: Cells per side of the stored frames (block means of the simulation
            grid); must divide ``resolution``.
        standardise: Scale stored values to mean 0, std 1 over the space-time volume.
        time_scale: Simulated time per survey time unit (the solver advances
            ``dt * time_scale`` per stored frame; frames stay at survey times). Equivalent to
            scaling speed, viscosity and diffusivity together; 1 is the paper's reading.
        world_seed: ``None``: the paper's fixed layout (parcels at the two corners of the
            main diagonal). An integer: a seeded world (:func:`parcel_layout`), whose parcel
            centres, radii, heading and velocity perturbation are drawn from
            ``numpy.random.default_rng(world_seed)`` (``seed`` is then unused).
    """

    domain_size: float = 500.0
    resolution: int = 250
    t_end: float = 100.0
    dt: float = 1.0
    substeps: int = 5
    viscosity: float = 0.2
    diffusivity: float = 0.2
    parcel_radius: float = 40.0
    parcel_offset: float = 100.0
    parcel_speed: float = 10.0
    velocity_ratio: float = 1.0
    perturbation: float = 0.05
    seed: int = 0
    output_resolution: int = 125
    standardise: bool = True
    time_scale: float = 1.0
    world_seed: int | None = None

    def __post_init__(self) -> None:
        """Validate the parameters.

        Raises:
            ConfigError: If a parameter is out of range; the message names it.
        """
        for name in ("domain_size", "t_end", "dt", "parcel_radius", "parcel_offset"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise ConfigError(f"{name} must be a finite number > 0, got {val!r}")
        scale = self.time_scale
        if isinstance(scale, bool) or not (isinstance(scale, (int, float))
                                           and math.isfinite(scale) and scale > 0):
            raise ConfigError(f"time_scale must be a finite number > 0, got {scale!r}")
        ws = self.world_seed
        if ws is not None and (isinstance(ws, bool) or not isinstance(ws, int) or ws < 0):
            raise ConfigError(f"world_seed must be None or a non-negative integer, got {ws!r}")
        for name in ("viscosity", "diffusivity", "parcel_speed", "perturbation"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val >= 0):
                raise ConfigError(f"{name} must be a finite number >= 0, got {val!r}")
        ratio = self.velocity_ratio
        if not (isinstance(ratio, (int, float)) and math.isfinite(ratio)):
            raise ConfigError(f"velocity_ratio must be finite, got {self.velocity_ratio!r}")
        for name, low in (("resolution", 8), ("substeps", 0), ("output_resolution", 1)):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int) or val < low:
                raise ConfigError(f"{name} must be an integer >= {low}, got {val!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {self.seed!r}")
        if self.resolution % self.output_resolution:
            raise ConfigError(
                f"output_resolution ({self.output_resolution}) must divide resolution "
                f"({self.resolution})"
            )
        n_frames = self.t_end / self.dt
        if abs(n_frames - round(n_frames)) > 1e-9 * n_frames:
            raise ConfigError(f"dt ({self.dt}) must divide t_end ({self.t_end}) into whole frames")
        if self.parcel_offset >= self.domain_size:
            raise ConfigError(
                f"parcel_offset ({self.parcel_offset}) must be smaller than domain_size "
                f"({self.domain_size})"
            )

    @property
    def cell_size(self) -> float:
        """Simulation cell side ``L / resolution`` [map units]."""
        return self.domain_size / self.resolution

    @property
    def n_frames(self) -> int:
        """Number of stored frames, ``t_end / dt + 1`` (t = 0 included)."""
        return int(round(self.t_end / self.dt)) + 1

    @property
    def solver_dt(self) -> float:
        """Simulated time per solver step, ``dt * time_scale / substeps`` [sim. time units].

        With ``substeps=0`` this is :func:`resolved_substeps`'s (it builds the initial state).
        """
        return self.dt * self.time_scale / resolved_substeps(self)

    def cache_key(self) -> str:
        """Hex SHA-256 of the parameters and :data:`SCHEME_VERSION` (the on-disk cache key)."""
        return hashlib.sha256(_config_json(self).encode()).hexdigest()


@dataclass(frozen=True)
class FluidState:
    """Simulation state on the staggered grid.

    Attributes:
        c: Concentration at cell centres, ``(n, n)`` [concentration units].
        u: x velocity on right cell faces, ``(n, n)`` [map units / time unit].
        v: y velocity on top cell faces, ``(n, n)`` [map units / time unit].
        t: Simulation time [time units].
    """

    c: np.ndarray
    u: np.ndarray
    v: np.ndarray
    t: float = 0.0


def _grid(config: AdvectionDiffusionConfig) -> np.ndarray:
    """Cell-centre coordinates along one axis, ``(n,)`` [map units]."""
    return (np.arange(config.resolution) + 0.5) * config.cell_size


def _gauss(x: np.ndarray, y: np.ndarray, cx: float, cy: float, s: float) -> np.ndarray:
    return np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * s * s))


def _smooth_noise(rng: np.random.Generator, n: int, length_cells: float) -> np.ndarray:
    """Periodic Gaussian-filtered white noise with unit standard deviation, ``(n, n)``."""
    white = rng.standard_normal((n, n))
    k = 2.0 * np.pi * np.fft.fftfreq(n)
    kr = 2.0 * np.pi * np.fft.rfftfreq(n)
    filt = np.exp(-0.5 * (k[:, None] ** 2 + kr[None, :] ** 2) * length_cells**2)
    out = np.fft.irfft2(np.fft.rfft2(white) * filt, s=(n, n))
    std = out.std()
    return out / std if std > 0 else out


@dataclass(frozen=True)
class ParcelLayout:
    """Where the two parcels start and how they move (:func:`parcel_layout`).

    Attributes:
        centres: ``((xa, ya), (xb, yb))`` [map units].
        radii: Gaussian standard deviations ``(ra, rb)`` [map units].
        velocity: Parcel A's velocity ``(u, v)`` [map units / sim. time unit]; parcel B's is
            ``-velocity_ratio`` times it.
        perturbation_seed: Seed of the velocity perturbation.
    """

    centres: tuple[tuple[float, float], tuple[float, float]]
    radii: tuple[float, float]
    velocity: tuple[float, float]
    perturbation_seed: int


#: Ranges of a seeded world's draws (:func:`parcel_layout`): each parcel's distance from its
#: corner per axis and its radius, as factors of ``parcel_offset`` and ``parcel_radius``, and
#: the heading's deviation from the line to the domain centre [deg].
WORLD_SEED_OFFSET_RANGE = (0.5, 1.5)
WORLD_SEED_RADIUS_RANGE = (0.75, 1.25)
WORLD_SEED_HEADING_DEG = 20.0


def parcel_layout(config: AdvectionDiffusionConfig) -> ParcelLayout:
    """The initial parcels of ``config``: the paper's fixed layout or a seeded one.

    Paper (``world_seed=None``): parcel A at ``(offset, offset)``, B at
    ``(L - offset, L - offset)``, both of radius ``parcel_radius``, A heading to the centre at
    ``parcel_speed``; the perturbation drawn from ``seed``. Seeded: the diagonal (main or
    anti), each parcel's distance from its corner along x and y (uniform in
    :data:`WORLD_SEED_OFFSET_RANGE` times ``parcel_offset``), each radius (uniform in
    :data:`WORLD_SEED_RADIUS_RANGE` times ``parcel_radius``), A's heading (the line to the
    centre turned by a uniform angle within :data:`WORLD_SEED_HEADING_DEG`) and the
    perturbation's seed, all from ``numpy.random.default_rng(world_seed)``. B still moves at
    ``-velocity_ratio`` times A (the paper's "inversely-proportional velocities").

    Args:
        config: Simulation parameters.

    Returns:
        The layout.
    """
    size, off, r = config.domain_size, config.parcel_offset, config.parcel_radius
    if config.world_seed is None:
        a, b = (off, off), (size - off, size - off)
        s = config.parcel_speed / math.sqrt(2.0)
        return ParcelLayout((a, b), (r, r), (s, s), config.seed)
    rng = np.random.default_rng(config.world_seed)
    anti = bool(rng.integers(2))
    da = rng.uniform(*WORLD_SEED_OFFSET_RANGE, size=2) * off
    db = rng.uniform(*WORLD_SEED_OFFSET_RANGE, size=2) * off
    radii = rng.uniform(*WORLD_SEED_RADIUS_RANGE, size=2) * r
    turn = math.radians(rng.uniform(-WORLD_SEED_HEADING_DEG, WORLD_SEED_HEADING_DEG))
    pseed = int(rng.integers(2**31))
    lim = 0.5 * size
    ax, ay = float(min(da[0], lim)), float(min(da[1], lim))
    bx, by = size - float(min(db[0], lim)), size - float(min(db[1], lim))
    if anti:  # mirror x: the parcels sit on the anti-diagonal
        ax, bx = size - ax, size - bx
    heading = math.atan2(0.5 * size - ay, 0.5 * size - ax) + turn
    vel = (config.parcel_speed * math.cos(heading), config.parcel_speed * math.sin(heading))
    return ParcelLayout(((ax, ay), (bx, by)), (float(radii[0]), float(radii[1])), vel, pseed)


def initial_state(config: AdvectionDiffusionConfig) -> FluidState:
    """Two Gaussian parcels at opposite corners moving towards each other, projected.

    The layout is :func:`parcel_layout`'s (the paper's: parcel A centred at
    ``(offset, offset)`` with velocity ``parcel_speed * (1, 1) / sqrt(2)``; parcel B at
    ``(L - offset, L - offset)`` with ``-velocity_ratio`` times that). Each parcel carries
    concentration with peak 1. The velocity (plus the seeded perturbation) is projected onto
    divergence-free fields.

    Args:
        config: Simulation parameters.

    Returns:
        The state at t = 0 (float64 arrays ``(n, n)``).
    """
    n, h = config.resolution, config.cell_size
    xc = _grid(config)
    xcc, ycc = np.meshgrid(xc, xc)
    lay = parcel_layout(config)
    (ax, ay), (bx, by) = lay.centres
    ra, rb = lay.radii
    c = _gauss(xcc, ycc, ax, ay, ra) + _gauss(xcc, ycc, bx, by, rb)
    ua, va = lay.velocity
    ub, vb = -config.velocity_ratio * ua, -config.velocity_ratio * va
    # Face positions: u on right faces (x + h/2), v on top faces (y + h/2).
    env_u = (_gauss(xcc + h / 2, ycc, ax, ay, ra), _gauss(xcc + h / 2, ycc, bx, by, rb))
    env_v = (_gauss(xcc, ycc + h / 2, ax, ay, ra), _gauss(xcc, ycc + h / 2, bx, by, rb))
    u = ua * env_u[0] + ub * env_u[1]
    v = va * env_v[0] + vb * env_v[1]
    if config.perturbation > 0:
        rng = np.random.default_rng(lay.perturbation_seed)
        amp = config.perturbation * config.parcel_speed
        length = 0.5 * config.parcel_radius / h
        u = u + amp * _smooth_noise(rng, n, length) * (env_u[0] + env_u[1])
        v = v + amp * _smooth_noise(rng, n, length) * (env_v[0] + env_v[1])
    u, v = project(u, v, h)
    return FluidState(c=c, u=u, v=v, t=0.0)


def _projection_symbols(n: int, h: float, dtype: type = np.complex128) -> tuple[np.ndarray, ...]:
    """Fourier symbols of the backward-difference divergence along x (rfft axis) and y."""
    kx = 2.0 * np.pi * np.fft.rfftfreq(n)
    ky = 2.0 * np.pi * np.fft.fftfreq(n)
    bx = ((1.0 - np.exp(-1j * kx)) / h)[None, :]
    by = ((1.0 - np.exp(-1j * ky)) / h)[:, None]
    b2 = np.abs(bx) ** 2 + np.abs(by) ** 2
    inv_b2 = np.zeros_like(b2)
    inv_b2[b2 > 0] = 1.0 / b2[b2 > 0]
    real = np.float32 if dtype == np.complex64 else np.float64
    return bx.astype(dtype), by.astype(dtype), inv_b2.astype(real)


def project(u: np.ndarray, v: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Project face velocities onto discretely divergence-free fields (periodic, by FFT).

    Solves :math:`DGp = D\mathbf{u}^*` and returns :math:`\mathbf{u}^* - Gp`, with :math:`D` the
    face-to-centre divergence of :func:`divergence` and :math:`G` the centre-to-face gradient.
    The mean flow (wavenumber 0) is untouched.

    Args:
        u: x velocity on right faces, ``(n, n)`` [map units / time unit].
        v: y velocity on top faces, ``(n, n)``.
        h: Cell size [map units].

    Returns:
        ``(u, v)`` projected, float64 ``(n, n)``.
    """
    n = u.shape[0]
    bx, by, inv_b2 = _projection_symbols(n, h)
    uh = np.fft.rfft2(u)
    vh = np.fft.rfft2(v)
    d = (bx * uh + by * vh) * inv_b2
    return (
        np.fft.irfft2(uh - np.conj(bx) * d, s=u.shape),
        np.fft.irfft2(vh - np.conj(by) * d, s=v.shape),
    )


def divergence(u: np.ndarray, v: np.ndarray, h: float) -> np.ndarray:
    """Discrete divergence at cell centres of face velocities (periodic).

    Args:
        u: x velocity on right faces, ``(n, n)`` [map units / time unit].
        v: y velocity on top faces, ``(n, n)``.
        h: Cell size [map units].

    Returns:
        ``(u[j, i] - u[j, i-1] + v[j, i] - v[j-1, i]) / h``, shape ``(n, n)`` [1 / time unit].
    """
    return (u - np.roll(u, 1, axis=1) + v - np.roll(v, 1, axis=0)) / h


def _laplacian(q: np.ndarray, h: float) -> np.ndarray:
    return (
        np.roll(q, 1, 0) + np.roll(q, -1, 0) + np.roll(q, 1, 1) + np.roll(q, -1, 1) - 4.0 * q
    ) / (h * h)


def _upwind_advection(q: np.ndarray, a: np.ndarray, b: np.ndarray, h: float) -> np.ndarray:
    """First-order upwind ``a dq/dx + b dq/dy`` (advective form)."""
    dxm = q - np.roll(q, 1, 1)
    dxp = np.roll(q, -1, 1) - q
    dym = q - np.roll(q, 1, 0)
    dyp = np.roll(q, -1, 0) - q
    return (
        np.maximum(a, 0) * dxm + np.minimum(a, 0) * dxp
        + np.maximum(b, 0) * dym + np.minimum(b, 0) * dyp
    ) / h


def step(state: FluidState, dt: float, config: AdvectionDiffusionConfig) -> FluidState:
    """Advance the state by one explicit step (pure; plain float64 reference implementation).

    Order: scalar transport with the current (divergence-free) velocity, velocity
    self-advection and viscosity, then pressure projection.

    Args:
        state: Current state; ``u, v`` should be divergence-free (as from
            :func:`initial_state` or a previous :func:`step`).
        dt: Step length [time units]; see :func:`cfl_number` for stability.
        config: Parameters (cell size, viscosity, diffusivity).

    Returns:
        A new :class:`FluidState` at ``state.t + dt``; the input is not modified.

    Raises:
        InvalidInputError: If ``dt`` is not a finite positive number.
    """
    if not (math.isfinite(dt) and dt > 0):
        raise InvalidInputError(f"dt must be a finite number > 0, got {dt!r}")
    h = config.cell_size
    c, u, v = state.c, state.u, state.v
    # Scalar, flux form with upwind face values.
    fx = np.maximum(u, 0) * c + np.minimum(u, 0) * np.roll(c, -1, 1)
    fy = np.maximum(v, 0) * c + np.minimum(v, 0) * np.roll(c, -1, 0)
    div_f = (fx - np.roll(fx, 1, 1) + fy - np.roll(fy, 1, 0)) / h
    c_new = c + dt * (config.diffusivity * _laplacian(c, h) - div_f)
    # Velocity at the other component's faces (4-point averages).
    v_at_u = 0.25 * (v + np.roll(v, -1, 1) + np.roll(v, 1, 0) + np.roll(np.roll(v, -1, 1), 1, 0))
    u_at_v = 0.25 * (u + np.roll(u, 1, 1) + np.roll(u, -1, 0) + np.roll(np.roll(u, 1, 1), -1, 0))
    u_star = u + dt * (config.viscosity * _laplacian(u, h) - _upwind_advection(u, u, v_at_u, h))
    v_star = v + dt * (config.viscosity * _laplacian(v, h) - _upwind_advection(v, u_at_v, v, h))
    u_new, v_new = project(u_star, v_star, h)
    return FluidState(c=c_new, u=u_new, v=v_new, t=state.t + dt)


def cfl_number(state: FluidState, dt: float, config: AdvectionDiffusionConfig) -> float:
    r"""Stability number of the explicit scheme for step ``dt``.

    :math:`C = \Delta t\,(\max|u| + \max|v|)/\Delta x + 4\,\Delta t\,\max(\nu,\kappa)/\Delta x^2`;
    forward Euler with upwind advection and the 5-point Laplacian is monotone for
    :math:`C \le 1`.

    Args:
        state: Current state.
        dt: Solver step [time units].
        config: Parameters (cell size, viscosity, diffusivity).

    Returns:
        The number :math:`C` (dimensionless).
    """
    h = config.cell_size
    speed = float(np.max(np.abs(state.u)) + np.max(np.abs(state.v)))
    return dt * speed / h + 4.0 * dt * max(config.viscosity, config.diffusivity) / (h * h)


#: CFL number an automatic step count (``substeps=0``) is sized for, and its margin over the
#: initial flow's (the local maxima of the upwind stencil can grow a little).
AUTO_CFL_TARGET = 0.7
AUTO_CFL_MARGIN = 1.5


def resolved_substeps(config: AdvectionDiffusionConfig) -> int:
    """Solver steps per frame: ``config.substeps``, or for 0 the automatic count.

    The automatic count keeps ``AUTO_CFL_MARGIN`` times the initial CFL number below
    :data:`AUTO_CFL_TARGET` (the initial flow is the fastest: nothing forces it later). It
    depends on the world's layout, so each seeded world gets its own.

    Args:
        config: Simulation parameters.

    Returns:
        Steps per frame (at least 1).
    """
    if config.substeps > 0:
        return config.substeps
    per_frame = cfl_number(initial_state(config), config.dt * config.time_scale, config)
    return max(1, math.ceil(AUTO_CFL_MARGIN * per_frame / AUTO_CFL_TARGET))


def check_cfl(
    state: FluidState, dt: float, config: AdvectionDiffusionConfig, limit: float = 1.0
) -> float:
    """Warn with a ``RuntimeWarning`` when the step violates the stability limit.

    Args:
        state: Current state.
        dt: Solver step [time units].
        config: Parameters.
        limit: Largest acceptable :func:`cfl_number`.

    Returns:
        The CFL number.

    Warns:
        RuntimeWarning: If the number exceeds ``limit``; the message gives the ``substeps``
        value that restores stability.
    """
    cfl = cfl_number(state, dt, config)
    if cfl > limit:
        per_frame = max(1, round(config.dt * config.time_scale / dt))  # the steps in use
        needed = math.ceil(per_frame * cfl / limit * 1.1)
        warnings.warn(
            f"CFL number {cfl:.3g} exceeds {limit:g} at t={state.t:g} (solver step {dt:g}, cell "
            f"size {config.cell_size:g}, max |u|+|v| = "
            f"{float(np.max(np.abs(state.u)) + np.max(np.abs(state.v))):.3g}, "
            f"viscosity {config.viscosity:g}, diffusivity {config.diffusivity:g}); the explicit "
            f"scheme is unstable. Increase substeps to at least {needed} (or reduce dt, "
            f"parcel_speed, viscosity or diffusivity).",
            RuntimeWarning,
            stacklevel=3,
        )
    return cfl


def _dm(q: np.ndarray, axis: int, out: np.ndarray) -> np.ndarray:
    """Periodic backward difference ``q[i] - q[i-1]`` along ``axis`` (0 = y, 1 = x)."""
    if axis == 1:
        np.subtract(q[:, 1:], q[:, :-1], out=out[:, 1:])
        np.subtract(q[:, 0], q[:, -1], out=out[:, 0])
    else:
        np.subtract(q[1:], q[:-1], out=out[1:])
        np.subtract(q[0], q[-1], out=out[0])
    return out


def _mul_next(w: np.ndarray, q: np.ndarray, axis: int, out: np.ndarray) -> np.ndarray:
    """Periodic ``w[i] * q[i+1]`` along ``axis``."""
    if axis == 1:
        np.multiply(w[:, :-1], q[:, 1:], out=out[:, :-1])
        np.multiply(w[:, -1], q[:, 0], out=out[:, -1])
    else:
        np.multiply(w[:-1], q[1:], out=out[:-1])
        np.multiply(w[-1], q[0], out=out[-1])
    return out


def _pair_sum(q: np.ndarray, axis: int, forward: bool, out: np.ndarray) -> np.ndarray:
    """Periodic ``q[i] + q[i+1]`` (``forward``) or ``q[i] + q[i-1]`` along ``axis``."""
    if axis == 1:
        lo, hi, first, last = (slice(None), slice(None, -1)), (slice(None), slice(1, None)), (
            slice(None), 0), (slice(None), -1)
    else:
        lo, hi, first, last = slice(None, -1), slice(1, None), 0, -1
    if forward:
        np.add(q[lo], q[hi], out=out[lo])
        np.add(q[last], q[first], out=out[last])
    else:
        np.add(q[hi], q[lo], out=out[hi])
        np.add(q[first], q[last], out=out[first])
    return out


class _FastStepper:
    """Float32 in-place form of :func:`step` with preallocated buffers (used by simulate).

    Same scheme, regrouped so that each term costs one pass over memory: the scalar update is
    ``c -= D_x G_x + D_y G_y`` with the total face flux ``G = (a u+ + b) c + (a u- - b) c_next``,
    and each momentum component is ``q += (-a A+ - b) D- q + (b - a A-) D+ q`` per axis, with
    ``a = dt / h`` and ``b = dt * diffusion / h^2`` (upwind advection plus the 5-point
    Laplacian written through the same one-sided differences).
    """

    def __init__(self, state: FluidState, config: AdvectionDiffusionConfig, workers: int) -> None:
        n = config.resolution
        f32 = np.float32
        self.h = config.cell_size
        self.nu, self.kappa = config.viscosity, config.diffusivity
        self.workers = workers
        self.c = state.c.astype(f32)
        self.u = state.u.astype(f32)
        self.v = state.v.astype(f32)
        self.bx, self.by, self.inv_b2 = _projection_symbols(n, self.h, np.complex64)
        self.cbx, self.cby = np.conj(self.bx), np.conj(self.by)
        self.bufs = [np.empty((n, n), dtype=f32) for _ in range(7)]

    def _transport(
        self, q: np.ndarray, vel: np.ndarray, axis: int, a: float, b: float, acc: np.ndarray
    ) -> None:
        """Accumulate ``acc -= D-(G)`` with the conservative upwind + diffusive face flux G."""
        w, g, t = self.bufs[4], self.bufs[5], self.bufs[6]
        np.maximum(vel, 0, out=w)
        w *= a
        w += b
        np.multiply(w, q, out=g)
        np.minimum(vel, 0, out=w)
        w *= a
        w -= b
        g += _mul_next(w, q, axis, t)
        acc -= _dm(g, axis, t)

    def _momentum(
        self, q: np.ndarray, vel: np.ndarray, axis: int, a: float, b: float, acc: np.ndarray
    ) -> None:
        """Accumulate ``acc += (-a vel+ - b) D-q + (b - a vel-) D+q`` along ``axis``."""
        d, w, t = self.bufs[4], self.bufs[5], self.bufs[6]
        _dm(q, axis, d)
        np.maximum(vel, 0, out=w)
        w *= -a
        w -= b
        acc += np.multiply(w, d, out=t)
        np.minimum(vel, 0, out=w)
        w *= -a
        w += b
        acc += _mul_next(w, d, axis, t)

    def advance(self, dt: float, nsteps: int) -> None:
        """Run ``nsteps`` explicit steps of length ``dt`` in place."""
        h = self.h
        a = dt / h
        b_c = dt * self.kappa / (h * h)
        b_u = dt * self.nu / (h * h)
        c_new, us, vs, avg = self.bufs[0], self.bufs[1], self.bufs[2], self.bufs[3]
        for _ in range(nsteps):
            c, u, v = self.c, self.u, self.v
            np.copyto(c_new, c)
            self._transport(c, u, 1, a, b_c, c_new)
            self._transport(c, v, 0, a, b_c, c_new)
            self.c, self.bufs[0] = c_new, c
            c_new = c
            # u*: x-advection by u, y-advection by 4 v's around the u face (sum; a / 4).
            np.copyto(us, u)
            self._momentum(u, u, 1, a, b_u, us)
            _pair_sum(v, 1, True, self.bufs[4])
            _pair_sum(self.bufs[4], 0, False, avg)
            self._momentum(u, avg, 0, a / 4.0, b_u, us)
            np.copyto(vs, v)
            self._momentum(v, v, 0, a, b_u, vs)
            _pair_sum(u, 1, False, self.bufs[4])
            _pair_sum(self.bufs[4], 0, True, avg)
            self._momentum(v, avg, 1, a / 4.0, b_u, vs)
            # Pressure projection by FFT.
            uh = scipy.fft.rfft2(us, workers=self.workers)
            vh = scipy.fft.rfft2(vs, workers=self.workers)
            d = self.bx * uh
            d += self.by * vh
            d *= self.inv_b2
            uh -= self.cbx * d
            vh -= self.cby * d
            self.u = scipy.fft.irfft2(uh, s=us.shape, workers=self.workers, overwrite_x=True)
            self.v = scipy.fft.irfft2(vh, s=vs.shape, workers=self.workers, overwrite_x=True)

    def state(self, t: float) -> FluidState:
        """Current state as float32 arrays (copies)."""
        return FluidState(c=self.c.copy(), u=self.u.copy(), v=self.v.copy(), t=t)


def default_cache_dir() -> Path:
    """Cache directory: ``$STIPP_CACHE_DIR`` if set, else ``~/.cache/stipp``."""
    env = os.environ.get("STIPP_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "stipp"


def _block_mean(c: np.ndarray, m: int) -> np.ndarray:
    n = c.shape[0]
    f = n // m
    return c.reshape(m, f, m, f).mean(axis=(1, 3), dtype=np.float64).astype(np.float32)


def run_frames(
    config: AdvectionDiffusionConfig, workers: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Run the simulation (no cache) and return the stored frames.

    Args:
        config: Simulation parameters.
        workers: Threads for ``scipy.fft``.

    Returns:
        ``(times, frames)``: times ``(nt,)`` [time units] and physical concentration frames
        ``(nt, m, m)`` float32 at output cell centres (``m = output_resolution``).

    Warns:
        RuntimeWarning: If the CFL number exceeds 1 (once per run; see :func:`check_cfl`).

    Raises:
        ConfigError: If the scheme diverged (concentration non-finite or more than twice its
            initial maximum, which a stable step cannot produce).
    """
    state = initial_state(config)
    nsub = resolved_substeps(config)
    h = config.dt * config.time_scale / nsub
    times = np.arange(config.n_frames, dtype=float) * config.dt
    frames = np.empty((config.n_frames, config.output_resolution, config.output_resolution),
                      dtype=np.float32)
    stepper = _FastStepper(state, config, workers)
    frames[0] = _block_mean(stepper.c, config.output_resolution)
    warned = check_cfl(state, h, config) > 1.0
    # A stable (monotone) step keeps c inside its initial range; far outside means blow-up.
    c_limit = 2.0 * float(np.abs(state.c).max()) + 1e-30
    for k in range(1, config.n_frames):
        stepper.advance(h, nsub)
        frames[k] = _block_mean(stepper.c, config.output_resolution)
        c_max = float(np.abs(stepper.c).max())
        if not (math.isfinite(c_max) and c_max <= c_limit):
            raise ConfigError(
                f"advection-diffusion simulation diverged (max |c| = {c_max:.3g} at "
                f"t={times[k]:g}, initially {c_limit / 2:.3g}); "
                f"the explicit scheme is unstable: increase substeps (now {nsub}) or "
                f"reduce dt, parcel_speed, viscosity or diffusivity"
            )
        if not warned:
            st = FluidState(stepper.c, stepper.u, stepper.v, float(times[k]))
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                check_cfl(st, h, config)
            if caught:
                warnings.warn(caught[0].message, RuntimeWarning, stacklevel=2)
                warned = True
    return times, frames


def simulate(
    config: AdvectionDiffusionConfig | None = None,
    cache_dir: Path | str | None | Literal["default"] = "default",
    workers: int = 1,
) -> AdvectionDiffusionField:
    """Simulate (or load from the disk cache) the advection-diffusion field.

    The cache file is ``<cache_dir>/advection_diffusion/<sha256 of config>.npz``; it stores the
    physical frames and the configuration, and is written atomically. A cache file that cannot
    be read or belongs to another configuration is recomputed (with a ``RuntimeWarning``).

    Args:
        config: Parameters; ``None`` means the paper defaults ``AdvectionDiffusionConfig()``.
        cache_dir: Cache root; ``"default"`` uses :func:`default_cache_dir`, ``None`` disables
            caching.
        workers: Threads for ``scipy.fft`` (the rest of the solver is single-threaded numpy).

    Returns:
        The field, defined on ``[0, L]^2 x [0, t_end]``.

    Warns:
        RuntimeWarning: On a CFL violation (see :func:`check_cfl`) or an unreadable cache file.

    Raises:
        ConfigError: If the simulation diverges.
        InvalidInputError: If ``workers`` is not a positive integer.
    """
    config = AdvectionDiffusionConfig() if config is None else config
    if not isinstance(config, AdvectionDiffusionConfig):
        raise InvalidInputError(
            f"config must be an AdvectionDiffusionConfig, got {type(config).__name__}"
        )
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInputError(f"workers must be a positive integer, got {workers!r}")
    root = default_cache_dir() if cache_dir == "default" else cache_dir
    path = None
    if root is not None:
        path = Path(root) / "advection_diffusion" / f"{config.cache_key()}.npz"
        loaded = _load_cache(path, config)
        if loaded is not None:
            return AdvectionDiffusionField(loaded[1], loaded[0], config)
    times, frames = run_frames(config, workers)
    if path is not None:
        _save_cache(path, config, times, frames)
    return AdvectionDiffusionField(frames, times, config)


#: Fields added after caches were written, left out of the key at their defaults so the paper
#: world's cache files (and their keys) stay as they were.
_LATER_FIELDS: dict[str, object] = {"time_scale": 1.0, "world_seed": None}


def _config_json(config: AdvectionDiffusionConfig) -> str:
    doc = dataclasses.asdict(config)
    for key, default in _LATER_FIELDS.items():
        if doc[key] == default:
            del doc[key]
    return json.dumps({"scheme": SCHEME_VERSION, **doc}, sort_keys=True)


def _load_cache(
    path: Path, config: AdvectionDiffusionConfig
) -> tuple[np.ndarray, np.ndarray] | None:
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["config_json"]) != _config_json(config):
                raise DataError("configuration in the cache file differs")
            times, frames = data["times"], data["frames"]
        m = config.output_resolution
        if times.shape != (config.n_frames,) or frames.shape != (config.n_frames, m, m):
            raise DataError(f"unexpected array shapes {times.shape}, {frames.shape}")
    except (OSError, ValueError, KeyError, DataError) as exc:
        warnings.warn(
            f"ignoring unreadable advection-diffusion cache file {path} ({exc}); recomputing. "
            f"Delete the file or set STIPP_CACHE_DIR to silence this.",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
    return times, frames


def _save_cache(
    path: Path, config: AdvectionDiffusionConfig, times: np.ndarray, frames: np.ndarray
) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    np.savez(tmp, times=times, frames=frames, config_json=np.array(_config_json(config)))
    os.replace(tmp, path)


class AdvectionDiffusionField(ScalarField):
    """Stored frames of the advection-diffusion simulation, interpolated in space and time.

    Spatial interpolation is bilinear between output cell centres with periodic wrap-around
    (the simulation is periodic); temporal interpolation is linear between frames. There is no
    mask: every point of ``bounds`` is valid.

    Attributes:
        config: The simulation parameters.
        frames: Standardised frames, ``(nt, m, m)`` float32 (``m = output_resolution``).
        offset: Physical concentration of value 0 [concentration units].
        scale: Physical concentration per unit value [concentration units].
    """

    def __init__(
        self, frames: np.ndarray, times: np.ndarray, config: AdvectionDiffusionConfig
    ) -> None:
        """Wrap physical frames ``(nt, m, m)`` at ``times`` ``(nt,)``; standardises them (float32).

        Raises:
            InvalidInputError: If the shapes do not match or values are not finite.
        """
        fr = np.asarray(frames, dtype=np.float32)
        ts = np.asarray(times, dtype=float)
        if fr.ndim != 3 or fr.shape[1] != fr.shape[2] or ts.shape != (fr.shape[0],) or len(ts) < 2:
            raise InvalidInputError(
                f"frames must be (nt, m, m) with nt >= 2 matching times (nt,), got {fr.shape} "
                f"and {ts.shape}"
            )
        if not np.all(np.isfinite(fr)):
            raise InvalidInputError("frames must be finite")
        self.config = config
        if config.standardise:
            # float64 accumulation; the float32 frames are not copied to float64.
            self.offset = float(fr.mean(dtype=np.float64))
            std = float(np.sqrt(sum(float(np.square(f - np.float32(self.offset),
                                                    dtype=np.float64).sum()) for f in fr)
                                / fr.size))
            self.scale = std if std > 0 else 1.0
        else:
            self.offset, self.scale = 0.0, 1.0
        self.frames = (fr - np.float32(self.offset)) / np.float32(self.scale)
        self.times = ts
        size = config.domain_size
        self.bounds = (0.0, size, 0.0, size)
        self.t_range = (float(ts[0]), float(ts[-1]))
        self.units = "1 (standardised)" if config.standardise else "concentration"
        self.name = "advection-diffusion concentration"
        self.cell_size = size / fr.shape[1]

    def to_physical(self, values: np.ndarray) -> np.ndarray:
        """Convert field values to physical concentration, ``values * scale + offset``."""
        return np.asarray(values, dtype=float) * self.scale + self.offset

    def _valid_cells(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.ones(x.shape, dtype=bool)

    def value(self, x: np.ndarray, y: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Trilinear (periodic bilinear in space, linear in time) interpolation of the frames.

        Args:
            x: x coordinates [map units], broadcastable with ``y`` and ``t``.
            y: y coordinates [map units].
            t: Times [time units] in ``t_range``.

        Returns:
            Values of shape ``broadcast(x, y, t).shape`` [standardised units]; NaN outside
            ``bounds``.

        Raises:
            InvalidInputError: For non-finite or non-broadcastable input.
            OutOfDomainError: If a time lies outside ``t_range``.
        """
        xa, ya, ta = self._broadcast_xyt(x, y, t)
        m = self.frames.shape[1]
        h = self.cell_size
        fx = xa / h - 0.5
        fy = ya / h - 0.5
        ix0 = np.floor(fx)
        iy0 = np.floor(fy)
        wx = fx - ix0
        wy = fy - iy0
        ix0 = ix0.astype(np.intp) % m
        iy0 = iy0.astype(np.intp) % m
        ix1 = (ix0 + 1) % m
        iy1 = (iy0 + 1) % m
        dt = self.times[1] - self.times[0]
        ft = (ta - self.times[0]) / dt
        k0 = np.clip(np.floor(ft).astype(np.intp), 0, len(self.times) - 2)
        wt = ft - k0
        out = np.zeros(xa.shape)
        for k, w in ((k0, 1.0 - wt), (k0 + 1, wt)):
            fr = self.frames
            out += w * (
                (1 - wy) * ((1 - wx) * fr[k, iy0, ix0] + wx * fr[k, iy0, ix1])
                + wy * ((1 - wx) * fr[k, iy1, ix0] + wx * fr[k, iy1, ix1])
            )
        return np.where(self.is_valid(xa, ya), out, np.nan)

