"""The compiled exact-gain kernel (gp.native) against the torch path and the dense reference."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from stipp_planner.errors import InvalidInputError
from stipp_planner.gp import native
from stipp_planner.gp.grid import QueryGrid
from stipp_planner.gp.hyperparameters import GPHyperparameters
from stipp_planner.gp.information import InformationModel, exact, native_adapter
from stipp_planner.gp.reference import dense_information_gain, dense_variance

# 7 x 5 = 35 spatial cells: four vectors of 8 cells and three single cells.
GRID = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 60.0), nx=7, ny=5, nt=12)
HYPERS = {
    "m32-rbf": GPHyperparameters(30.0, 20.0),
    "m32-rbf-long": GPHyperparameters(100.0, 100.0, outputscale=1.7, noise_variance=0.05),
    "rbf-rbf": GPHyperparameters(60.0, 8.0, spatial_kernel="rbf"),
    "m12-mat": GPHyperparameters(40.0, 15.0, spatial_nu=0.5, temporal_kernel="matern"),
    "iig": GPHyperparameters(30.0, 20.0).spatial_only(),
}


def _points(rng: np.random.Generator, k: int, t: tuple[float, float]) -> np.ndarray:
    return np.column_stack([rng.uniform(0, 200, k), rng.uniform(0, 160, k), rng.uniform(*t, k)])


def _expected_kernel(model: InformationModel) -> str:
    # Every rank goes to the kernel when it takes any (AVX2 + FMA or AVX-512 builds).
    return "compiled" if native.usable() else "torch"


def _rand(g: torch.Generator, *shape: int) -> torch.Tensor:
    return torch.rand(*shape, dtype=torch.float64, generator=g)


def _kernel_inputs(g: torch.Generator, *, k: int, nd: int, n_past: int, nt: int, ns: int,
                   r: int | None) -> dict:
    """Random kernel inputs; ``r=None``: the identity basis (rank nt)."""
    rank = nt if r is None else r
    return dict(
        ks_past=_rand(g, n_past, ns), ks_branch=_rand(g, nd - n_past, ns) if nd > n_past else None,
        f_a=_rand(g, nd, rank) * 0.3, lam=_rand(g, k, nd) * 0.1, ks_c=_rand(g, k, ns),
        f_c=_rand(g, k, rank) * 0.3, coef=_rand(g, k),
        basis=None if r is None else torch.linalg.qr(_rand(g, nt, r))[0].contiguous(),
        u=_rand(g, nt, ns) * 0.5 + 0.5)


def _products_by_torch(kw: dict, floor: float | None, group: int) -> torch.Tensor:
    """The kernel's arithmetic (csrc/exact_gain.cpp, header) as plain torch operations."""
    ks_a = kw["ks_past"] if kw["ks_branch"] is None else torch.cat([kw["ks_past"],
                                                                     kw["ks_branch"]])
    m = torch.einsum("ak,ba,ai->bki", kw["f_a"], kw["lam"], ks_a)
    m += kw["f_c"][:, :, None] * (kw["coef"][:, None] * kw["ks_c"])[:, None, :]
    c = m if kw["basis"] is None else torch.einsum("tk,bki->bti", kw["basis"], m)
    x = kw["u"][None] - c * c
    if floor is not None:
        x = x.clamp_min(floor)
    nt = x.shape[1]
    return torch.stack([x[:, t:t + group].prod(dim=1) for t in range(0, nt, group)], dim=1)


def test_kernel_is_built_and_chosen_by_default() -> None:
    # The workspace build compiles it (setup.py); a silent fallback would hide a broken build.
    assert native.available(), native.load_error()
    assert native.load_error() is None
    built_for = native.compiled_for() or "baseline ISA"
    assert native.describe().startswith(
        f"compiled kernel ({built_for}" if native.usable()
        else f"torch operations (the compiled kernel, built for {built_for}, is not faster")
    # What fits in registers: r accumulators and 4 time rows (32 zmm with AVX-512, 16 with AVX2);
    # on other instruction sets the kernel is not faster than torch and takes no rank.
    isa = native.compiled_for().split()
    assert native.max_rank() == (24 if "avx512f" in isa else 10 if "avx2" in isa else 0)
    # Larger ranks in chunks of what leaves room for the time rows' accumulators.
    assert native.chunk_rank() == (16 if "avx512f" in isa else 10 if "avx2" in isa else 0)
    assert native.usable() == (native.max_rank() > 0)
    past = _points(np.random.default_rng(1), 10, (0.0, 30.0))
    model = InformationModel(HYPERS["m32-rbf-long"], past, GRID)  # time rank 7
    assert model.kernel == ("compiled" if native.max_rank() else "torch")
    assert InformationModel(HYPERS["m32-rbf"], past, GRID, kernel="torch").kernel == "torch"


@pytest.mark.parametrize("name", list(HYPERS))
def test_compiled_matches_torch_and_dense(name: str) -> None:
    hyper = HYPERS[name]
    rng = np.random.default_rng(2)
    past = _points(rng, 25, (0.0, 30.0))
    cand = _points(rng, 9, (30.0, 60.0))
    pts = GRID.points()
    comp = InformationModel(hyper, past, GRID, kernel="compiled")
    ref_model = InformationModel(hyper, past, GRID, kernel="torch")
    assert comp.kernel == _expected_kernel(comp)
    ref = [dense_information_gain(hyper, past, c[None, :], pts) for c in cand]
    g = comp.gains(comp.root(), cand)
    np.testing.assert_allclose(g, ref, rtol=1e-10)
    np.testing.assert_allclose(g, ref_model.gains(ref_model.root(), cand), rtol=1e-12)
    # Along a branch: one-candidate extends (the planner's call), then several at once.
    state, other, planned = comp.root(), ref_model.root(), []
    for depth in range(3):
        (state,) = comp.extend(state, cand[depth : depth + 1])
        (other,) = ref_model.extend(other, cand[depth : depth + 1])
        planned.append(cand[depth])
        v = dense_variance(hyper, np.vstack([past, planned]), pts)
        np.testing.assert_allclose(comp.variance(state).ravel(), v, rtol=1e-10, atol=1e-14)
        assert state.gain == pytest.approx(other.gain, rel=1e-12)
        assert state.mean_variance == pytest.approx(other.mean_variance, rel=1e-12)
    kids = comp.extend(state, cand[3:])
    ref_kids = ref_model.extend(other, cand[3:])
    for i, (kid, ref_kid) in enumerate(zip(kids, ref_kids, strict=True)):
        assert kid.gain == pytest.approx(ref_kid.gain, rel=1e-12)
        v = dense_variance(hyper, np.vstack([past, planned, cand[3 + i]]), pts)
        np.testing.assert_allclose(comp.variance(kid).ravel(), v, rtol=1e-10, atol=1e-14)
    # A grandchild of a multi-candidate extend uses that child's cached time products.
    grand = comp.extend(kids[2], cand[:2])
    ref_grand = ref_model.extend(ref_kids[2], cand[:2])
    np.testing.assert_allclose([s.gain for s in grand], [s.gain for s in ref_grand], rtol=1e-12)


@pytest.mark.parametrize("threads,workers", [(2, None), (1, 2)])
def test_threads_share_columns_to_rounding(
    monkeypatch: pytest.MonkeyPatch, threads: int, workers: int | None
) -> None:
    grid = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 60.0), nx=21, ny=9, nt=10)
    hyper = HYPERS["m32-rbf"]
    rng = np.random.default_rng(3)
    past = _points(rng, 20, (0.0, 30.0))
    cand = _points(rng, 6, (30.0, 60.0))
    caller = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        single = InformationModel(hyper, past, grid)
        g1 = single.gains(single.root(), cand)
        kid1 = single.extend(single.root(), cand[2:3])[0]
        monkeypatch.setattr(native_adapter, "NATIVE_THREAD_FLOPS", 0.0)  # always split
        torch.set_num_threads(threads)
        multi = InformationModel(hyper, past, grid, workers=workers)
        # The root variance comes from torch products, whose rounding may follow the threads;
        # the kernel's own arithmetic per cell does not.
        np.testing.assert_allclose(multi.variance(multi.root()), single.variance(single.root()),
                                   rtol=1e-14)
        np.testing.assert_allclose(multi.gains(multi.root(), cand), g1, rtol=1e-13)
        kid2 = multi.extend(multi.root(), cand[2:3])[0]
        assert kid2.gain == pytest.approx(kid1.gain, rel=1e-13)
        np.testing.assert_allclose(multi.variance(kid2), single.variance(kid1), rtol=1e-14)
        assert torch.get_num_threads() == threads
    finally:
        torch.set_num_threads(caller)


def test_underflow_groups_and_variance_floor_match_torch() -> None:
    # Tiny noise and repeated readings: the variance ratios get so small that the product over
    # 40 time steps would underflow (time split into groups) and the floor clamps apply.
    grid = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 60.0), nx=6, ny=5, nt=40)
    hyper = GPHyperparameters(80.0, 40.0, noise_variance=1e-10)
    rng = np.random.default_rng(4)
    base = _points(rng, 6, (0.0, 60.0))
    past = np.vstack([base, base + 1e-3])
    cand = np.vstack([base[:3] + 2e-3, _points(rng, 4, (0.0, 60.0))])
    comp = InformationModel(hyper, past, grid, kernel="compiled")
    tor = InformationModel(hyper, past, grid, kernel="torch")
    u_min = float(comp.variance(comp.root()).min()) / hyper.outputscale
    assert np.log(u_min * hyper.noise_variance) * grid.nt < exact.LOG_UNDERFLOW
    np.testing.assert_allclose(comp.gains(comp.root(), cand), tor.gains(tor.root(), cand),
                               rtol=1e-9)
    a = comp.extend(comp.root(), cand[5:6])[0]
    b = tor.extend(tor.root(), cand[5:6])[0]
    # cand[5] again at its own child: a gain of about 1e-8 nats, equal to cancellation noise.
    np.testing.assert_allclose(comp.gains(a, cand), tor.gains(b, cand), rtol=1e-9, atol=1e-12)


@pytest.mark.skipif(not native.usable() or native.max_rank() < 24,
                    reason="needs the AVX-512 build's 24 register ranks")
def test_compiled_kernel_prefers_a_rank_it_holds_in_registers() -> None:
    # A survey of 11 samples at l_t = 20 on 50 grid times: counted in multiply-adds the full
    # time form is cheaper (r (n + nt) >= n nt), which the torch path keeps; the compiled
    # kernel holds the rank-19 basis in registers and is faster with it in the tree
    # (time_basis). Either way the gains are the dense model's.
    past = _points(np.random.default_rng(3), 11, (0.0, 50.0))
    hyper = GPHyperparameters(30.0, 20.0)
    grid = QueryGrid.regular((0.0, 500.0, 0.0, 500.0), (0.0, 100.0), nx=6, ny=5, nt=50)
    comp = InformationModel(hyper, past, grid, kernel="compiled")
    tor = InformationModel(hyper, past, grid, kernel="torch")
    assert comp.time_rank <= native.max_rank() < grid.nt == tor.time_rank
    cand = _points(np.random.default_rng(4), 5, (50.0, 80.0))
    ref = [dense_information_gain(hyper, past, c[None, :], grid.points()) for c in cand]
    np.testing.assert_allclose(comp.gains(comp.root(), cand), ref, rtol=1e-10)
    np.testing.assert_allclose(tor.gains(tor.root(), cand), ref, rtol=1e-10)


@pytest.mark.parametrize("case", ["matern-nt30", "rbf-rank-above-registers"])
def test_large_and_full_ranks_are_taken_in_chunks(case: str) -> None:
    # Ranks above the registers' (24 / 10) and the full-rank Matern time factor (identity
    # basis) go through the chunked form: same gains and variances as torch and the dense model.
    if case == "matern-nt30":
        past = _points(np.random.default_rng(5), 10, (0.0, 30.0))
        hyper = GPHyperparameters(40.0, 15.0, temporal_kernel="matern")
        grid = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 60.0), nx=5, ny=3, nt=30)
    else:  # 40 observations: a basis of rank 27 is cheaper than the full 120 (r (n + nt) < n nt)
        past = _points(np.random.default_rng(5), 40, (0.0, 30.0))
        hyper = GPHyperparameters(30.0, 25.0)
        grid = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 200.0), nx=5, ny=3, nt=120)
    comp = InformationModel(hyper, past, grid, kernel="compiled")
    tor = InformationModel(hyper, past, grid, kernel="torch")
    assert comp.kernel == _expected_kernel(comp)
    if case == "matern-nt30":
        assert comp.time_rank == grid.nt == 30  # full rank, above 24: chunks of the identity
    else:
        assert native.max_rank() < comp.time_rank < grid.nt  # a basis, chunks of it
        if native.usable():  # and a last, partial chunk
            assert comp.time_rank % native.chunk_rank() != 0
    cand = _points(np.random.default_rng(6), 6, (30.0, 60.0))
    pts = grid.points()
    ref = [dense_information_gain(hyper, past, c[None, :], pts) for c in cand]
    np.testing.assert_allclose(comp.gains(comp.root(), cand), ref, rtol=1e-10)
    np.testing.assert_allclose(comp.gains(comp.root(), cand), tor.gains(tor.root(), cand),
                               rtol=1e-12)
    state = comp.root()
    for depth in range(2):
        (state,) = comp.extend(state, cand[depth : depth + 1])
    v = dense_variance(hyper, np.vstack([past, cand[:2]]), pts)
    np.testing.assert_allclose(comp.variance(state).ravel(), v, rtol=1e-10, atol=1e-14)
    kids = comp.extend(state, cand[2:])
    v = dense_variance(hyper, np.vstack([past, cand[:2], cand[5]]), pts)
    np.testing.assert_allclose(comp.variance(kids[3]).ravel(), v, rtol=1e-10, atol=1e-14)
    with pytest.raises(InvalidInputError, match="kernel"):
        InformationModel(HYPERS["m32-rbf"], past, GRID, kernel="fortran")


@pytest.mark.parametrize("r", [None, 3, 16, 37])
@pytest.mark.parametrize("k", [1, 4])
def test_kernel_arithmetic_at_any_rank(r: int | None, k: int) -> None:
    # Every rank (the identity too, r = nt = 45) against the header's formulas in torch: in
    # registers up to max_rank, in full and partial chunks above it; vector and tail columns.
    if not native.usable():
        pytest.skip("this build's kernel takes no rank (not an AVX2 or AVX-512 build)")
    g = torch.Generator().manual_seed(11)
    nt, ns = 45, 37
    kw = _kernel_inputs(g, k=k, nd=14, n_past=11, nt=nt, ns=ns, r=r)
    for floor, group in [(None, 5), (0.3, nt)]:
        kids = [torch.empty(nt, ns, dtype=torch.float64) for _ in range(k)]
        got = native.exact_gain_products(**kw, floor=floor, group=group, u_kids=kids,
                                         threads=2)
        want = _products_by_torch(kw, floor, group)
        np.testing.assert_allclose(got.numpy(), want.numpy(), rtol=1e-13)
        kids_1 = [torch.empty(nt, ns, dtype=torch.float64) for _ in range(k)]
        alone = native.exact_gain_products(**kw, floor=floor, group=group, u_kids=kids_1,
                                           threads=1)
        np.testing.assert_array_equal(alone.numpy(), got.numpy())  # threads change nothing
        np.testing.assert_array_equal(kids_1[-1].numpy(), kids[-1].numpy())
        np.testing.assert_allclose(kids[-1].prod(dim=0).numpy(),
                                   got[-1].prod(dim=0).numpy(), rtol=1e-13)
    # A small identity basis given as a matrix (registers) and as None (chunks) agree.
    if r is None:
        kw = _kernel_inputs(g, k=k, nd=14, n_past=11, nt=6, ns=ns, r=None)
        eye = native.exact_gain_products(**{**kw, "basis": torch.eye(6, dtype=torch.float64)},
                                         floor=None, group=5, u_kids=None, threads=1)
        chunks = native.exact_gain_products(**kw, floor=None, group=5, u_kids=None, threads=1)
        np.testing.assert_allclose(eye.numpy(), chunks.numpy(), rtol=1e-14)


def test_disabled_by_environment_falls_back_or_refuses() -> None:
    code = (
        "import numpy as np\n"
        "from stipp_planner.errors import InvalidInputError\n"
        "from stipp_planner.gp import native\n"
        "from stipp_planner.gp.grid import QueryGrid\n"
        "from stipp_planner.gp.hyperparameters import GPHyperparameters\n"
        "from stipp_planner.gp.information import InformationModel\n"
        "g = QueryGrid.regular((0, 100, 0, 100), (0, 10), nx=3, ny=3, nt=4)\n"
        "h, x = GPHyperparameters(30.0, 5.0), np.array([[1.0, 2.0, 3.0]])\n"
        "assert not native.available() and 'STIPP_GP_KERNEL' in native.load_error()\n"
        "assert native.describe().startswith('torch operations (compiled kernel disabled')\n"
        "m = InformationModel(h, x, g)\n"
        "assert m.kernel == 'torch' and m.gains(m.root(), x + 5.0)[0] > 0\n"
        "try:\n"
        "    InformationModel(h, x, g, kernel='compiled')\n"
        "except InvalidInputError as e:\n"
        "    print('refused:', e)\n"
    )
    env = dict(os.environ, STIPP_GP_KERNEL="torch")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=120, check=True)
    assert "refused:" in out.stdout and "STIPP_GP_KERNEL=torch" in out.stdout


def test_kernel_inputs_are_checked() -> None:
    # nt = 4 times, ns = 3 cells, k = 2 candidates, nd = n_past = 3 observations, rank 3.
    a = torch.zeros((4, 3), dtype=torch.float64)
    b, c = a[:3].contiguous(), a[:2].contiguous()
    kw = dict(ks_past=b, ks_branch=None, f_a=b, lam=c, ks_c=c, f_c=c, coef=a[0, :2], basis=a,
              u=a, floor=None, group=1, u_kids=None, threads=1)
    if native.usable():
        assert native.exact_gain_products(**kw).shape == (2, 4, 3)
    with pytest.raises(ValueError, match="contiguous float64"):
        native.exact_gain_products(**{**kw, "lam": torch.zeros((3, 2), dtype=torch.float64).T})
    with pytest.raises(ValueError, match="contiguous float64"):
        native.exact_gain_products(**{**kw, "u": a.float()})
    # The kernel reads by the sizes it is given: shapes that do not agree are refused first.
    with pytest.raises(ValueError, match=r"f_a must have shape \(3, 5\)"):
        native.exact_gain_products(**{**kw, "basis": torch.zeros((4, 5), dtype=torch.float64)})
    with pytest.raises(ValueError, match=r"basis must have shape \(4, 3\)"):
        native.exact_gain_products(**{**kw, "basis": torch.zeros((5, 3), dtype=torch.float64)})
    with pytest.raises(ValueError, match=r"f_a must have shape \(3, 4\)"):
        native.exact_gain_products(**{**kw, "basis": None})  # identity: r = nt = 4
    with pytest.raises(ValueError, match="ks_branch must hold 2 rows"):
        native.exact_gain_products(**{**kw, "ks_past": a[:1]})
    with pytest.raises(ValueError, match="2 u_kids expected"):
        native.exact_gain_products(**{**kw, "u_kids": [a, a, a]})
    with pytest.raises(ValueError, match="group must be at least 1"):
        native.exact_gain_products(**{**kw, "group": 0})
    with pytest.raises(RuntimeError, match="rejected"):  # more past rows than rows of A
        native.exact_gain_products(**{**kw, "ks_past": a})


def test_a_build_for_another_cpu_is_refused_not_run() -> None:
    # -march=native builds for the build machine; on a CPU without those instructions the
    # kernel would die of SIGILL, so the loader asks the library first (compiled for baseline).
    assert native.cpu_mismatch(native._load()) is None

    class OtherCpu:
        def stipp_exact_gain_cpu_ok(self) -> int:
            return 0

        def stipp_exact_gain_isa(self) -> bytes:
            return b"avx512f avx2 fma "

    why = native.cpu_mismatch(OtherCpu())
    assert why is not None
    assert "avx512f avx2 fma" in why and "STIPP_KERNEL_CFLAGS" in why


@pytest.mark.parametrize("nx,ny,nt", [(2, 3, 5), (1, 1, 3), (9, 1, 1)])
def test_grids_narrower_than_a_vector_and_single_times(nx: int, ny: int, nt: int) -> None:
    grid = QueryGrid.regular((0.0, 200.0, 0.0, 160.0), (0.0, 60.0), nx=nx, ny=ny, nt=nt)
    hyper = HYPERS["m32-rbf"]
    rng = np.random.default_rng(6)
    past = _points(rng, 8, (0.0, 30.0))
    cand = _points(rng, 3, (0.0, 60.0))
    model = InformationModel(hyper, past, grid, kernel="compiled")
    expected = "compiled" if native.max_rank() else "torch"
    assert model.kernel == _expected_kernel(model) == expected
    pts = grid.points()
    ref = [dense_information_gain(hyper, past, c[None, :], pts) for c in cand]
    np.testing.assert_allclose(model.gains(model.root(), cand), ref, rtol=1e-10)
    kid = model.extend(model.root(), cand[1:2])[0]
    v = dense_variance(hyper, np.vstack([past, cand[1]]), pts)
    np.testing.assert_allclose(model.variance(kid).ravel(), v, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("k", [1, 3])
def test_packed_past_rows_change_nothing(k: int) -> None:
    # The past rows packed per vector of columns (pack_columns) are the same numbers read in
    # the same order: bit-identical products, for one candidate (strided reads otherwise) and
    # several (packed per call otherwise).
    nd, nt, ns, r = 13, 6, 37, 4
    if native.max_rank() < r:
        pytest.skip("this build's kernel takes no rank (not an AVX2 or AVX-512 build)")
    g = torch.Generator().manual_seed(7)
    kw = dict(_kernel_inputs(g, k=k, nd=nd, n_past=nd - 2, nt=nt, ns=ns, r=r), floor=None,
              group=4, threads=2)
    ks_past = kw["ks_past"]
    kids_a = [torch.empty(nt, ns, dtype=torch.float64) for _ in range(k)]
    kids_b = [torch.empty(nt, ns, dtype=torch.float64) for _ in range(k)]
    plain = native.exact_gain_products(**kw, u_kids=kids_a)
    tiles = native.pack_columns(ks_past)
    assert tiles.shape == (ns // native.vector_cells(), nd - 2, native.vector_cells())
    packed = native.exact_gain_products(**kw, ks_past_tiles=tiles, u_kids=kids_b)
    np.testing.assert_array_equal(packed.numpy(), plain.numpy())
    for a, b in zip(kids_a, kids_b, strict=True):
        np.testing.assert_array_equal(a.numpy(), b.numpy())


@pytest.mark.skipif(not native.usable(), reason="compiled kernel not built for this CPU")
def test_tree_form_parent_index_equals_one_parent_per_candidate() -> None:
    # Distinct parents passed once with an index give the very products and children of one
    # parent array per candidate (same pointers to the kernel); a bad index is refused.
    g = torch.Generator().manual_seed(12)
    nt, ns, n_past, k, r, d = 6, 20, 3, 7, 4, 2
    w = native.vector_cells()
    ks_past = _rand(g, n_past, ns)
    parents = [_rand(g, nt, ns) * 0.5 + 0.5 for _ in range(3)]
    pidx = np.array([2, 0, 0, 1, 2, 2, 0], dtype=np.int64)
    kw = dict(
        ks_past=ks_past, ks_past_tiles=native.pack_columns(ks_past) if w else None,
        f_past=_rand(g, n_past, r) * 0.3, ks_store=_rand(g, 5, ns), f_store=_rand(g, 5, r) * 0.3,
        branch_idx=np.array([[1, 2], [3, 0], [0, 0], [4, 1], [2, 3], [1, 0], [0, 0]],
                            dtype=np.int64),
        depth=np.array([2, 1, 0, 2, 2, 1, 0], dtype=np.int64), lam=_rand(g, k, n_past + d) * 0.1,
        ks_c=_rand(g, k, ns), f_c=_rand(g, k, r) * 0.3, coef=_rand(g, k),
        basis=torch.linalg.qr(_rand(g, nt, r))[0].contiguous(), floor=None, group=2,
        threads=1,
    )

    def run(**extra: object) -> tuple[torch.Tensor, list[torch.Tensor], torch.Tensor]:
        kids = [torch.empty((nt, ns), dtype=torch.float64) for _ in range(k)]
        vsum = torch.empty((k, ns), dtype=torch.float64)
        vmin = torch.empty((k, ns), dtype=torch.float64)
        prods = native.exact_gain_products_tree(**kw, u_kids=kids, vsum=vsum, vmin=vmin,
                                                **extra)
        return prods, kids, vsum

    p1, kids1, s1 = run(u_c=[parents[j] for j in pidx])
    p2, kids2, s2 = run(u_c=parents, parent_idx=pidx)
    assert torch.equal(p1, p2) and torch.equal(s1, s2)
    assert all(torch.equal(a, b) for a, b in zip(kids1, kids2, strict=True))
    with pytest.raises(ValueError, match="parent_idx must be int64"):
        run(u_c=parents, parent_idx=np.array([3, 0, 0, 1, 2, 2, 0], dtype=np.int64))
    with pytest.raises(ValueError, match="7 candidates, got 2 parents"):
        run(u_c=parents, parent_idx=np.array([0, 1], dtype=np.int64))
    with pytest.raises(ValueError, match=r"u_c must have shape"):
        run(u_c=[parents[0], parents[1][:3].contiguous(), parents[2]], parent_idx=pidx)

    # The ratios to the parents' products (what the gain takes the log of), written by the
    # kernel, are exactly the division of the products by the gathered parents' products; the
    # products and children do not change.
    g_rows = -(-nt // 2)
    old = [_rand(g, g_rows, ns) * 0.5 + 0.5 for _ in range(3)]
    ratios = torch.empty((k, g_rows, ns), dtype=torch.float64)
    p3, kids3, s3 = run(u_c=parents, parent_idx=pidx, parent_prods=old, ratios=ratios)
    assert torch.equal(p3, p1) and torch.equal(s3, s1)
    assert all(torch.equal(a, b) for a, b in zip(kids1, kids3, strict=True))
    assert torch.equal(ratios, p1 / torch.stack(old)[torch.from_numpy(pidx)])
    with pytest.raises(ValueError, match="go together"):
        run(u_c=parents, parent_idx=pidx, parent_prods=old)
    with pytest.raises(ValueError, match="parent_prods must have shape"):
        run(u_c=parents, parent_idx=pidx, parent_prods=[o[:1].contiguous() for o in old],
            ratios=ratios)


@pytest.mark.skipif(not native.usable(), reason="the compiled kernel is not available")
@pytest.mark.parametrize("nt,ns", [(12, 35), (3, 5), (50, 625)])
def test_tiled_variances_hold_each_vectors_rows_contiguously(nt: int, ns: int) -> None:
    u = torch.arange(nt * ns, dtype=torch.float64).reshape(nt, ns)
    tiled = native.tile_variance(u)
    w = native.vector_cells()
    full = (ns // w) * w
    flat = tiled.reshape(-1)
    for t in (0, nt - 1):
        for i in range(ns):
            at = (i // w) * nt * w + t * w + i % w if i < full else full * nt + t * (ns - full) \
                + i - full
            assert flat[at] == u[t, i]
    assert torch.equal(native.untile_variance(tiled), u)
