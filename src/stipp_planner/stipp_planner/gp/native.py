"""The compiled kernel of the exact information gain (``csrc/exact_gain.cpp``), through ctypes.

Booth & Carpin, Methods E (eq. 10): per candidate, the grid rows of the rank-one update, the
new variances and their products over time, fused in one pass over the grid (see the C++
source for the arithmetic). :class:`~stipp_planner.gp.information.InformationModel` uses it
whenever it is :func:`usable`; otherwise, or with ``STIPP_GP_KERNEL=torch`` in the environment,
it runs the same arithmetic as torch operations. The two agree to rounding
(``tests/gp/test_native_kernel.py``).

The library is an extension of the ``stipp_planner`` package (``setup.py``), built by
``colcon build`` for the CPU it is built on (``-march=native``; set ``STIPP_KERNEL_CFLAGS`` to
build for another). It has a plain C interface, so it needs no Python headers at run time.
How it runs depends on the instruction set it was built for (:func:`compiled_for`): time ranks
up to :func:`max_rank` stay in registers (24 with AVX-512, 10 with AVX2 + FMA, 16 registers),
larger ones and the full-rank (identity) time factor are taken in chunks of
:func:`chunk_rank` columns (16 and 10). Built for anything else it takes nothing (there it is not
faster than torch). A library built for instructions this CPU lacks is refused at load time
(:func:`cpu_mismatch`) instead of crashing the process.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

__all__ = ["available", "chunk_rank", "compiled_for", "cpu_mismatch", "describe",
           "exact_gain_products", "exact_gain_products_tree", "load_error", "max_rank",
           "pack_columns", "tile_variance", "untile_variance", "usable", "vector_cells"]

_LIB: ctypes.CDLL | None = None
_ERROR: str | None = None
# The build's constants, read once at load: usable() is asked on every evaluation.
_MAX_RANK = 0
_CHUNK_RANK = 0
_VECTOR_CELLS = 0
_P = ctypes.c_void_p
_L = ctypes.c_long


def _load() -> ctypes.CDLL | None:
    global _LIB, _ERROR, _MAX_RANK, _CHUNK_RANK, _VECTOR_CELLS
    if _LIB is not None or _ERROR is not None:
        return _LIB
    if os.environ.get("STIPP_GP_KERNEL", "").strip().lower() == "torch":
        _ERROR = "disabled by STIPP_GP_KERNEL=torch"
        return None
    here = Path(__file__).resolve().parent
    found = [here / f"_exact_gain{s}" for s in importlib.machinery.EXTENSION_SUFFIXES]
    found = [p for p in found if p.is_file()]
    if not found:
        _ERROR = f"not built (no _exact_gain extension in {here})"
        return None
    try:
        lib = ctypes.CDLL(str(found[0]))
        lib.stipp_exact_gain_isa.restype = ctypes.c_char_p
        lib.stipp_exact_gain_cpu_ok.restype = ctypes.c_int
        lib.stipp_exact_gain_max_rank.restype = ctypes.c_int
        lib.stipp_exact_gain_chunk_rank.restype = ctypes.c_int
        lib.stipp_exact_gain_vector_cells.restype = ctypes.c_int
        lib.stipp_exact_gain_products.restype = ctypes.c_int
        lib.stipp_exact_gain_products.argtypes = [
            _L, _L, _L, _L, _L, _L, _L,  # r, n_past, nd, nt, ns, k, group
            _P, _P, _P, _P, _P, _P, _P, _P, _P, _P,  # ks_past, ks_past_tiles, ... u
            ctypes.c_double, _P, _P, ctypes.c_int,  # floor, prods, u_kids, threads
        ]
        lib.stipp_exact_gain_products_tree.restype = ctypes.c_int
        lib.stipp_exact_gain_products_tree.argtypes = [
            _L, _L, _L, _L, _L, _L, _L,  # r, n_past, D, nt, ns, k, group
            _P, _P, _P, _P, _P, _P, _P,  # ks_past, ks_past_tiles, f_a, stores, idx, depth
            _P, _P, _P, _P, _P, _P,  # lam, ks_c, f_c, coef, basis, u_c
            ctypes.c_double, _P, _P, _P, _P,  # floor, prods, kids, sums
            _P, _P, ctypes.c_int,  # parent products, ratios, threads
        ]
    except (OSError, AttributeError) as exc:
        _ERROR = f"could not load {found[0].name}: {exc}"
        return None
    _ERROR = cpu_mismatch(lib)
    if _ERROR is None:
        _LIB = lib
        _MAX_RANK = int(lib.stipp_exact_gain_max_rank())
        _CHUNK_RANK = int(lib.stipp_exact_gain_chunk_rank())
        _VECTOR_CELLS = int(lib.stipp_exact_gain_vector_cells())
    return _LIB


def cpu_mismatch(lib: Any) -> str | None:
    """Why this CPU cannot run the loaded library's code, or ``None`` when it can.

    The library is built for the build machine (``-march=native``); calling its kernel on a CPU
    without those instructions would kill the process (SIGILL), so it is checked first.
    """
    if int(lib.stipp_exact_gain_cpu_ok()) == 1:
        return None
    isa = lib.stipp_exact_gain_isa().decode().strip() or "?"
    return (f"built for instructions this CPU lacks ({isa}); rebuild it on this machine "
            "(colcon build) or set STIPP_KERNEL_CFLAGS, e.g. -march=x86-64-v3")


def available() -> bool:
    """Whether the compiled kernel is loaded (see :func:`load_error` when not)."""
    return _load() is not None


def load_error() -> str | None:
    """Why the kernel is not available, or ``None`` when it is."""
    _load()
    return _ERROR


def usable() -> bool:
    """Whether the kernel is loaded and takes work (not on builds without AVX2 + FMA)."""
    _load()
    return _MAX_RANK > 0


def describe() -> str:
    """One line for logs: which path the exact gain takes, and why when it is not compiled."""
    if not available():
        return f"torch operations (compiled kernel {load_error()})"
    isa = compiled_for() or "baseline ISA"
    if not usable():
        return (f"torch operations (the compiled kernel, built for {isa}, is not faster than "
                "torch without AVX2 + FMA)")
    return (f"compiled kernel ({isa}; time ranks <= {max_rank()} in registers, larger ones in "
            f"chunks of {chunk_rank()})")


def compiled_for() -> str:
    """Instruction sets the loaded kernel was compiled for (empty when it is not loaded)."""
    lib = _load()
    return "" if lib is None else lib.stipp_exact_gain_isa().decode().strip()


def vector_cells() -> int:
    """Grid cells per vector of the kernel (the column width of ``ks_past_tiles``; 0 if absent)."""
    _load()
    return _VECTOR_CELLS


def pack_columns(rows: torch.Tensor) -> torch.Tensor | None:
    """Rows ``(n, ns)`` packed per vector of columns, ``(ns // W, n, W)``, for ``ks_past_tiles``.

    The kernel reads a vector of columns row after row; in this layout those reads are
    contiguous instead of one page apart. ``None`` when the kernel is not available.
    """
    w = vector_cells()
    if w == 0:
        return None
    n, ns = rows.shape
    full = (ns // w) * w
    return rows[:, :full].reshape(n, ns // w, w).permute(1, 0, 2).contiguous()


def tile_variance(u: torch.Tensor, out: torch.Tensor | None = None) -> torch.Tensor:
    """A grid variance ``(nt, ns)`` in the tiled layout the tree form reads and writes.

    The ``nt`` rows of each vector of ``W`` columns contiguous, ``(ns // W, nt, W)``, then the
    last ``ns % W`` columns as ``(nt, ns % W)``: ``nt * ns`` values, returned (or written into
    ``out``) as an ``(nt, ns)`` tensor whose memory holds that order. A candidate then streams
    its parent's variance and its child's sequentially. The kernel must be available.
    """
    nt, ns = u.shape
    w = vector_cells()
    full = (ns // w) * w
    out = torch.empty_like(u) if out is None else out
    flat = out.view(-1)
    flat[: nt * full].view(ns // w, nt, w).copy_(u[:, :full].reshape(nt, ns // w, w)
                                                 .permute(1, 0, 2))
    flat[nt * full :].view(nt, ns - full).copy_(u[:, full:])
    return out


def untile_variance(tiled: torch.Tensor) -> torch.Tensor:
    """The ``(nt, ns)`` row-major grid variance of a :func:`tile_variance` tensor (a copy)."""
    nt, ns = tiled.shape
    w = vector_cells()
    full = (ns // w) * w
    flat = tiled.reshape(-1)
    out = torch.empty((nt, ns), dtype=tiled.dtype)
    out[:, :full].view(nt, ns // w, w).copy_(flat[: nt * full].view(ns // w, nt, w)
                                             .permute(1, 0, 2))
    out[:, full:] = flat[nt * full :].view(nt, ns - full)
    return out


def max_rank() -> int:
    """Largest time-basis rank the kernel keeps in registers (0: takes none, or is absent)."""
    _load()
    return _MAX_RANK


def chunk_rank() -> int:
    """Rank columns per chunk for ranks above :func:`max_rank` (0 when the kernel takes none)."""
    _load()
    return _CHUNK_RANK


def _ptr(t: torch.Tensor | None, name: str, shape: tuple[int, ...] | None = None) -> int | None:
    if t is None:
        return None
    # One test for the usual case (a batch passes a hundred buffers per call), then the reason.
    if t.dtype is torch.float64 and (shape is None or t.shape == shape) and t.is_contiguous():
        return t.data_ptr()
    if t.dtype != torch.float64 or not t.is_contiguous():
        raise ValueError(f"exact_gain_products: {name} must be contiguous float64")
    # The kernel reads by these sizes: a wrong shape would read past the end.
    raise ValueError(f"exact_gain_products: {name} must have shape {shape}, "
                     f"got {tuple(t.shape)}")


def _ptrs(ts: Sequence[torch.Tensor | None], name: str, shape: tuple[int, ...]) -> np.ndarray:
    """Data pointers of arrays (0 for ``None``) as a uint64 array, each array checked."""
    return np.array([0 if t is None else _ptr(t, name, shape) for t in ts], dtype=np.uint64)


def exact_gain_products(
    *,
    ks_past: torch.Tensor,
    ks_past_tiles: torch.Tensor | None = None,
    ks_branch: torch.Tensor | None,
    f_a: torch.Tensor,
    lam: torch.Tensor,
    ks_c: torch.Tensor,
    f_c: torch.Tensor,
    coef: torch.Tensor,
    basis: torch.Tensor | None,
    u: torch.Tensor,
    floor: float | None,
    group: int,
    u_kids: list[torch.Tensor] | None,
    threads: int,
) -> torch.Tensor:
    """Products over time of each candidate's new normalised grid variances.

    Args:
        ks_past: Spatial grid-factor rows of the past observations, ``(n, ns)``.
        ks_past_tiles: The same rows as :func:`pack_columns` makes them, or ``None``.
        ks_branch: Those of the branch's planned observations, ``(d, ns)``, or ``None``.
        f_a: Projected temporal rows of ``A`` (past then branch), ``(n + d, r)``.
        lam: Coefficients over ``A`` of each candidate, ``(k, n + d)`` (times sigma).
        ks_c: The candidates' spatial rows, ``(k, ns)``.
        f_c: Their projected temporal rows, ``(k, r)``.
        coef: Their own coefficients, ``(k,)`` (times sigma).
        basis: Orthonormal time basis ``(nt, r)``, or ``None`` for the identity (``r = nt``).
        u: The parent's normalised grid variance ``(nt, ns)``.
        floor: Lower clamp of the new variances, or ``None``.
        group: Time steps per product group.
        u_kids: ``k`` arrays ``(nt, ns)`` that receive the new variances, or ``None``.
        threads: Threads to share the spatial columns among.

    Returns:
        ``(k, G, ns)`` products, ``G = ceil(nt / group)``.

    Raises:
        ValueError: If an array is not contiguous float64 or its shape does not match the others.
        RuntimeError: If the kernel is not available or rejects the sizes.
    """
    lib = _load()
    if lib is None:
        raise RuntimeError(f"exact-gain kernel unavailable: {_ERROR}")
    if u.ndim != 2 or lam.ndim != 2 or ks_past.ndim != 2:
        raise ValueError("exact_gain_products: u, lam and ks_past must be matrices")
    if group < 1:
        raise ValueError(f"exact_gain_products: group must be at least 1, got {group}")
    nt, ns = u.shape
    k, nd = lam.shape
    n_past = ks_past.shape[0]
    r = nt if basis is None else basis.shape[-1]
    n_groups = -(-nt // group)
    prods = torch.empty((k, n_groups, ns), dtype=torch.float64)
    kids = None
    if u_kids is not None:
        if len(u_kids) != k:
            raise ValueError(f"exact_gain_products: {k} u_kids expected, got {len(u_kids)}")
        for t in u_kids:
            _ptr(t, "u_kids", (nt, ns))
        kids = (ctypes.c_void_p * k)(*[t.data_ptr() for t in u_kids])
    w = vector_cells()
    tiles = (ns // w, n_past, w) if w else None
    branch = ks_branch if ks_branch is None or ks_branch.numel() else None
    if branch is None and nd > n_past:
        raise ValueError(f"exact_gain_products: ks_branch must hold {nd - n_past} rows, got none")
    status = lib.stipp_exact_gain_products(
        r, n_past, nd, nt, ns, k, group,
        _ptr(ks_past, "ks_past", (n_past, ns)), _ptr(ks_past_tiles, "ks_past_tiles", tiles),
        _ptr(branch, "ks_branch", (nd - n_past, ns)), _ptr(f_a, "f_a", (nd, r)),
        _ptr(lam, "lam"), _ptr(ks_c, "ks_c", (k, ns)), _ptr(f_c, "f_c", (k, r)),
        _ptr(coef, "coef", (k,)), _ptr(basis, "basis", (nt, r)), _ptr(u, "u"),
        -float("inf") if floor is None else float(floor), prods.data_ptr(), kids, int(threads),
    )
    if status != 0:
        raise RuntimeError(f"exact-gain kernel rejected r={r}, nd={nd}, nt={nt}, ns={ns}")
    return prods


def exact_gain_products_tree(
    *,
    ks_past: torch.Tensor,
    ks_past_tiles: torch.Tensor | None,
    f_past: torch.Tensor,
    ks_store: torch.Tensor,
    f_store: torch.Tensor,
    branch_idx: np.ndarray,
    depth: np.ndarray,
    lam: torch.Tensor,
    ks_c: torch.Tensor,
    f_c: torch.Tensor,
    coef: torch.Tensor,
    basis: torch.Tensor | None,
    u_c: Sequence[torch.Tensor],
    floor: float | None,
    group: int,
    u_kids: Sequence[torch.Tensor | None] | None,
    vsum: torch.Tensor | None,
    vmin: torch.Tensor | None,
    threads: int,
    parent_idx: np.ndarray | None = None,
    parent_prods: Sequence[torch.Tensor] | None = None,
    ratios: torch.Tensor | None = None,
) -> torch.Tensor:
    """Like :func:`exact_gain_products`, each candidate extending a parent of its own.

    The planning tree's batched form (Booth & Carpin, Algorithm 1, evaluated for the near-node
    extensions of several iterations at once): candidate ``b``'s parent has ``depth[b]`` planned
    observations, rows ``branch_idx[b, :depth[b]]`` of the node stores, and normalised grid
    variance ``u_c[b]``.

    Args:
        ks_past: Spatial grid-factor rows of the past observations, ``(n, ns)``.
        ks_past_tiles: The same rows as :func:`pack_columns` makes them, or ``None``.
        f_past: Their projected temporal rows, ``(n, r)``.
        ks_store: Spatial rows of the planned observations of every node, ``(cap, ns)``.
        f_store: Their projected temporal rows, ``(cap, r)``.
        branch_idx: Store rows of each candidate's parent branch, ``(k, D)`` int64.
        depth: Rows used per candidate, ``(k,)`` int64, each in ``[0, D]``.
        lam: Coefficients over past and branch, ``(k, n + D)`` (times sigma).
        ks_c: The candidates' spatial rows, ``(k, ns)``.
        f_c: Their projected temporal rows, ``(k, r)``.
        coef: Their own coefficients, ``(k,)`` (times sigma).
        basis: Orthonormal time basis ``(nt, r)``, or ``None`` for the identity.
        u_c: Each candidate's parent variance, ``k`` arrays ``(nt, ns)`` in the tiled layout
            of :func:`tile_variance`; with ``parent_idx``, the distinct parents' variances.
        floor: Lower clamp of the new variances, or ``None``.
        group: Time steps per product group.
        u_kids: ``k`` arrays ``(nt, ns)`` or ``None`` entries receiving the new variances
            (tiled, as ``u_c``), or ``None``.
        vsum: ``(k, ns)`` receiving the sum over time of the new variances, or ``None``.
        vmin: ``(k, ns)`` receiving their minimum over time, or ``None``.
        threads: Threads to share the spatial columns among.
        parent_idx: Index into ``u_c`` of each candidate's parent, ``(k,)`` int64, or
            ``None`` (``u_c`` then holds one array per candidate).
        parent_prods: The parents' products ``(G, ns)``, one per entry of ``u_c`` (indexed
            as it is), or ``None``; given with ``ratios``.
        ratios: ``(k, G, ns)`` receiving each candidate's products divided by its parent's
            (the ratio whose logarithm is the gain), or ``None``.

    Returns:
        ``(k, G, ns)`` products, ``G = ceil(nt / group)``.

    Raises:
        ValueError: If an array is not contiguous float64 or its shape does not match.
        RuntimeError: If the kernel is not available or rejects the sizes.
    """
    lib = _load()
    if lib is None:
        raise RuntimeError(f"exact-gain kernel unavailable: {_ERROR}")
    if group < 1:
        raise ValueError(f"exact_gain_products_tree: group must be at least 1, got {group}")
    k = int(ks_c.shape[0])
    n_past, ns = ks_past.shape
    nt = u_c[0].shape[0] if k and len(u_c) else 1
    r = nt if basis is None else basis.shape[-1]
    d_max = int(branch_idx.shape[1]) if branch_idx.ndim == 2 else 0
    n_parents = k if parent_idx is None else int(parent_idx.shape[0])
    if n_parents != k or branch_idx.shape[0] != k or depth.shape != (k,):
        raise ValueError(f"exact_gain_products_tree: {k} candidates, got {n_parents} parents, "
                         f"branch_idx {branch_idx.shape}, depth {depth.shape}")
    if parent_idx is None and len(u_c) != k:
        raise ValueError(f"exact_gain_products_tree: {k} candidates, got {len(u_c)} parents")
    if parent_idx is not None and k and (
            parent_idx.dtype != np.int64 or parent_idx.min() < 0
            or parent_idx.max() >= len(u_c)):
        raise ValueError(f"exact_gain_products_tree: parent_idx must be int64 in "
                         f"[0, {len(u_c)})")
    if branch_idx.dtype != np.int64 or depth.dtype != np.int64:
        raise ValueError("exact_gain_products_tree: branch_idx and depth must be int64")
    branch_idx = np.ascontiguousarray(branch_idx)
    if k and (depth.min() < 0 or depth.max() > d_max):
        raise ValueError(f"exact_gain_products_tree: depth must be in [0, {d_max}]")
    used = branch_idx[np.arange(d_max)[None, :] < depth[:, None]]
    if used.size and (used.min() < 0 or used.max() >= ks_store.shape[0]):
        raise ValueError("exact_gain_products_tree: branch_idx outside the node stores")
    n_groups = -(-nt // group)
    prods = torch.empty((k, n_groups, ns), dtype=torch.float64)
    if k == 0:
        return prods
    # Pointer arrays built once per call (numpy), each distinct buffer checked once.
    parents = _ptrs(u_c, "u_c", (nt, ns))
    if parent_idx is not None:
        parents = np.ascontiguousarray(parents[parent_idx])
    kids = None
    if u_kids is not None:
        if len(u_kids) != k:
            raise ValueError(f"exact_gain_products_tree: {k} u_kids expected, got {len(u_kids)}")
        kids = _ptrs(u_kids, "u_kids", (nt, ns))
    if (parent_prods is None) != (ratios is None):
        raise ValueError("exact_gain_products_tree: parent_prods and ratios go together")
    old = None
    if parent_prods is not None:
        if len(parent_prods) != len(u_c):
            raise ValueError(f"exact_gain_products_tree: {len(u_c)} parent_prods expected, "
                             f"got {len(parent_prods)}")
        old = _ptrs(parent_prods, "parent_prods", (n_groups, ns))
        if parent_idx is not None:
            old = np.ascontiguousarray(old[parent_idx])
    w = vector_cells()
    tiles = (ns // w, n_past, w) if w else None
    status = lib.stipp_exact_gain_products_tree(
        r, n_past, d_max, nt, ns, k, group,
        _ptr(ks_past, "ks_past", (n_past, ns)), _ptr(ks_past_tiles, "ks_past_tiles", tiles),
        _ptr(f_past, "f_a", (n_past, r)), _ptr(ks_store, "ks_store", (ks_store.shape[0], ns)),
        _ptr(f_store, "f_store", (f_store.shape[0], r)), branch_idx.ctypes.data,
        depth.ctypes.data, _ptr(lam, "lam", (k, n_past + d_max)), _ptr(ks_c, "ks_c", (k, ns)),
        _ptr(f_c, "f_c", (k, r)), _ptr(coef, "coef", (k,)), _ptr(basis, "basis", (nt, r)),
        parents.ctypes.data, -float("inf") if floor is None else float(floor),
        prods.data_ptr(), None if kids is None else kids.ctypes.data,
        _ptr(vsum, "vsum", (k, ns)), _ptr(vmin, "vmin", (k, ns)),
        None if old is None else old.ctypes.data, _ptr(ratios, "ratios", (k, n_groups, ns)),
        int(threads),
    )
    if status != 0:
        raise RuntimeError(f"exact-gain kernel rejected r={r}, D={d_max}, nt={nt}, ns={ns}")
    return prods
