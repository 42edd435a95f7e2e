// Fused kernel of the exact information gain (stipp_planner.gp.information, backend "exact").
//
// Booth & Carpin, Methods E, eq. 9-10 and Algorithm 1. For each candidate b and each spatial
// cell i of the query grid it computes, for every grid time t,
//
//   M[k]    = sum_a F[a, k] lam[b, a] Ks[a, i] + f_c[b, k] coef[b] ks_c[b, i]   (first product)
//   c[t]    = sum_k V[t, k] M[k]                                               (second product)
//   x[t]    = max(u[t, i] - c[t]^2, floor)          (the candidate's new normalised variance)
//   P[g, i] = prod over the t of group g of x[t]    (the log is taken by the caller)
//
// i.e. the same arithmetic as the torch path of InformationModel._evaluate_exact, in one pass:
// M stays in registers (W spatial cells per vector, 8 with AVX-512), nothing of size r x B x n_s
// or nt x B x n_s is written to memory, and the work of one call is shared by one OpenMP team
// with one join per call (no interpreter lock between the steps). Plain C ABI, loaded by ctypes.
//
// Threads do not change the result: each cell's arithmetic is the same whichever thread does it.
//
// Layouts (row-major, float64): the spatial rows of A in two parts, ks_past (n_past, ns) and
// ks_branch (nd - n_past, ns); optionally ks_past_tiles (ns / W, n_past, W), the same past rows
// packed per vector of W columns (stipp_exact_gain_vector_cells()); f_a (nd, R), lam (k, nd),
// ks_c (k, ns), f_c (k, R), coef (k), basis (nt, R) or NULL for the identity (R = nt: the
// full-rank time factor), u (nt, ns);
// outputs prods (k, G, ns), G = ceil(nt / group), and optionally one (nt, ns) array per
// candidate, u_kids[b]. The tree form takes its variances (u_c, u_kids) tiled instead
// (tiled_offset below: the nt rows of each vector of columns contiguous).
//
// Ranks up to kMaxRank keep M in registers. Larger ones, and the identity basis, are taken in
// chunks of kChunk: each chunk's part of M is formed in registers and expanded into c, which
// waits in a per-thread buffer of nt x W doubles (L1) until the last chunk has been added.
#include <omp.h>

#include <cstring>
#include <vector>

namespace {

// The vector width and the register file decide how large a rank fits in registers: r
// accumulators plus T time rows at a time (r + 4 + 2 temporaries); wider vectors spill. Larger
// ranks go in chunks of kChunk. On other instruction sets the kernel takes no rank at all
// (kMaxRank 0): there it is slower than torch's vectorised operations. The measurements behind
// these constants: docs/performance.md, "Design measurements".
#if defined(__AVX512F__)
constexpr int kVectorBytes = 64, kMaxRank = 24, kChunk = 16;  // 32 zmm registers
#elif defined(__AVX2__) && defined(__FMA__)
constexpr int kVectorBytes = 32, kMaxRank = 10, kChunk = 10;  // 16 ymm registers
#else
constexpr int kVectorBytes = 16, kMaxRank = 0, kChunk = 1;
#endif
constexpr int kRegisters = kVectorBytes == 64 ? 32 : 16;

// Time rows expanded per step next to `accumulators` live vectors: independent FMA chains, as
// many as the registers left over hold.
constexpr int time_rows(int accumulators) { return accumulators + 10 <= kRegisters ? 8 : 4; }
constexpr int W = kVectorBytes / 8;  // cells per vector
typedef double vec __attribute__((vector_size(kVectorBytes)));

// The accumulators must live in registers: unroll every loop over the rank and the time rows.
#define UNROLL _Pragma("GCC unroll 32")

template <typename V>
inline V load(const double *p) {
  V x;
  std::memcpy(&x, p, sizeof(V));
  return x;
}

template <typename V>
inline void store(double *p, V x) {
  std::memcpy(p, &x, sizeof(V));
}

struct Args {
  long r, n_past, nd, nt, ns, k, group;
  const double *ks_past, *ks_past_tiles, *ks_branch, *f_a, *lam, *ks_c, *f_c, *coef, *basis, *u;
  double floor_;
  double *prods;
  double *const *u_kids;
  // Tree form (stipp_exact_gain_products_tree; all NULL / 0 in the single-parent form): each
  // candidate b has its own parent, whose branch is depth[b] rows of the node stores (row
  // indices branch_idx[b * D + j]) and whose normalised variance is u_c[b]; lam rows are
  // lam_ld = n_past + D long.
  long D = 0, lam_ld = 0;
  const long *depth = nullptr, *branch_idx = nullptr;
  const double *ks_store = nullptr, *f_store = nullptr;
  const double *const *u_c = nullptr;
  double *vsum = nullptr, *vmin = nullptr;  // optional (k, ns): sum and min over time of x
  // Optional, together: each candidate's parent's products (G, ns) and the output (k, G, ns)
  // of the ratios prods / parent products (what the gain's logarithm is taken of).
  const double *const *p_c = nullptr;
  double *ratios = nullptr;
  bool tiled = false;  // u_c and u_kids in the tiled layout (tree form, see tiled_offset)
};

// The tree form's variances (u_c, u_kids) are tiled: the nt rows of each vector of W columns
// are contiguous, ((ns / W) x nt x W), followed by the last ns % W columns as (nt, ns % W).
// A candidate then reads its parent's variance, and writes its child's, as one sequential
// stream each, where the row-major (nt, ns) layout made 2 nt streams a row apart.
// Returns the offset of cell (t = 0, column i) and, in ld, the row stride there.
inline long tiled_offset(long i, long nt, long ns, long *ld) {
  const long full = (ns / W) * W;
  if (i < full) {
    *ld = W;
    return (i / W) * nt * W + i % W;
  }
  *ld = ns - full;
  return full * nt + (i - full);
}

// Where the rows of the columns being evaluated are, with their row strides: in the caller's
// arrays (stride ns), or packed contiguously per vector of columns (stride W). A strided walk
// over the caller's rows touches a new page per row, and the TLB misses cost as much as the
// FMAs: the past observations' rows come packed once per model (ks_past_tiles, (ns / W, n_past,
// W)), and with several candidates the others are packed per vector before use.
struct Cols {
  const double *ks_past, *ks_branch, *u;
  long ld_past, ld_branch, ld_u;
};

// The first product for rank columns k0 .. k0 + C of M: one candidate b on the sizeof(V) / 8
// spatial cells starting at column i, into acc (rows of f_a and f_c are a.r long).
template <int C, typename V>
inline void first_product(const Args &a, const Cols &cols, long i, long b, long k0, V *acc) {
  UNROLL for (int k = 0; k < C; ++k) acc[k] = V{};
  const double *lam = a.lam + b * a.lam_ld;
  const double *f = a.f_a + k0;
  for (long j = 0; j < a.n_past; ++j) {  // past observations' rows
    const V y = load<V>(cols.ks_past + j * cols.ld_past) * lam[j];
    const double *fj = f + j * a.r;
    UNROLL for (int k = 0; k < C; ++k) acc[k] += y * fj[k];
  }
  if (a.branch_idx) {  // tree form: this candidate's parent's branch, rows of the node stores
    const long *idx = a.branch_idx + b * a.D;
    const double *lb = lam + a.n_past;
    for (long j = 0; j < a.depth[b]; ++j) {
      const V y = load<V>(a.ks_store + idx[j] * a.ns + i) * lb[j];
      const double *fj = a.f_store + idx[j] * a.r + k0;
      UNROLL for (int k = 0; k < C; ++k) acc[k] += y * fj[k];
    }
  }
  for (long j = a.n_past; j < a.nd && !a.branch_idx; ++j) {  // the branch's planned rows
    const V y = load<V>(cols.ks_branch + (j - a.n_past) * cols.ld_branch) * lam[j];
    const double *fj = f + j * a.r;
    UNROLL for (int k = 0; k < C; ++k) acc[k] += y * fj[k];
  }
  const V y = load<V>(a.ks_c + b * a.ns + i) * a.coef[b];
  const double *fj = a.f_c + b * a.r + k0;
  UNROLL for (int k = 0; k < C; ++k) acc[k] += y * fj[k];
}

// Where one candidate b's results on the cells from column i go (cells(), cells_chunked()):
// its products over each time group and, if asked for, their ratios to its parent's; its new
// variances (ub, row stride lk: tiled in the tree form) if kept; their sums and minima over time.
struct Outputs {
  double *pb, *rb = nullptr, *ub = nullptr;
  const double *ppb = nullptr;
  long lk;

  Outputs(const Args &a, long i, long b, long n_groups)
      : pb(a.prods + b * n_groups * a.ns + i), lk(a.ns) {
    if (a.ratios) {
      rb = a.ratios + b * n_groups * a.ns + i;
      ppb = a.p_c[b] + i;
    }
    if (a.u_kids && a.u_kids[b])
      ub = a.u_kids[b] + (a.tiled ? tiled_offset(i, a.nt, a.ns, &lk) : i);
  }

  template <typename V>
  void group(const Args &a, long g, V p) const {
    store(pb + g * a.ns, p);
    if (rb) store(rb + g * a.ns, p / load<V>(ppb + g * a.ns));
  }

  template <typename V>
  void sums(const Args &a, long b, long i, V sm, V mn) const {
    if (a.vsum) store(a.vsum + b * a.ns + i, sm);
    if (a.vmin) store(a.vmin + b * a.ns + i, mn);
  }
};

// One candidate b on the sizeof(V) / 8 spatial cells starting at column i.
template <int R, typename V>
void cells(const Args &a, const Cols &cols, long i, long b) {
  constexpr int T = time_rows(R);
  V acc[R];
  first_product<R, V>(a, cols, i, b, 0, acc);
  const V fl = V{} + a.floor_;
  const long n_groups = (a.nt + a.group - 1) / a.group;
  const Outputs out(a, i, b, n_groups);
  V sm = V{}, mn = V{} + 1e300;
  for (long g = 0; g < n_groups; ++g) {
    const long t1 = (g + 1) * a.group < a.nt ? (g + 1) * a.group : a.nt;
    V p = V{} + 1.0;
    long t = g * a.group;
    for (; t + T <= t1; t += T) {
      V c[T];
      const double *bt = a.basis + t * R;
      UNROLL for (int s = 0; s < T; ++s) c[s] = acc[0] * bt[s * R];
      UNROLL for (int k = 1; k < R; ++k)
        UNROLL for (int s = 0; s < T; ++s) c[s] += acc[k] * bt[s * R + k];
      UNROLL for (int s = 0; s < T; ++s) {
        V x = load<V>(cols.u + (t + s) * cols.ld_u) - c[s] * c[s];
        x = x > fl ? x : fl;
        if (out.ub) store(out.ub + (t + s) * out.lk, x);
        sm += x;
        mn = x < mn ? x : mn;
        c[s] = x;
      }
      UNROLL for (int s = 0; s < T; s += 2) p *= c[s] * c[s + 1];
    }
    for (; t < t1; ++t) {
      const double *bt = a.basis + t * R;
      V c = acc[0] * bt[0];
      UNROLL for (int k = 1; k < R; ++k) c += acc[k] * bt[k];
      V x = load<V>(cols.u + t * cols.ld_u) - c * c;
      x = x > fl ? x : fl;
      if (out.ub) store(out.ub + t * out.lk, x);
      sm += x;
      mn = x < mn ? x : mn;
      p *= x;
    }
    out.group(a, g, p);
  }
  out.sums(a, b, i, sm, mn);
}

// Chunked form, for ranks above kMaxRank or the identity basis. Rank columns k0 .. k0 + C of
// M for one candidate b on the w = sizeof(V) / 8 cells from i, added into c (nt x w): the
// first product as in cells(), then c[t] += sum_k V[t, k0 + k] M[k] (c[t] = M[k] for the
// identity, whose chunks each own C times).
template <int C, typename V>
void add_chunk(const Args &a, const Cols &cols, long i, long b, long k0, double *c) {
  constexpr int w = sizeof(V) / 8;
  constexpr int T = time_rows(C);
  V acc[C];
  first_product<C, V>(a, cols, i, b, k0, acc);
  if (!a.basis) {
    UNROLL for (int k = 0; k < C; ++k) store(c + (k0 + k) * w, acc[k]);
    return;
  }
  long t = 0;
  for (; t + T <= a.nt; t += T) {
    V ct[T];
    UNROLL for (int s = 0; s < T; ++s) ct[s] = k0 ? load<V>(c + (t + s) * w) : V{};
    const double *bt = a.basis + t * a.r + k0;
    UNROLL for (int k = 0; k < C; ++k)
      UNROLL for (int s = 0; s < T; ++s) ct[s] += acc[k] * bt[s * a.r + k];
    UNROLL for (int s = 0; s < T; ++s) store(c + (t + s) * w, ct[s]);
  }
  for (; t < a.nt; ++t) {
    V ct = k0 ? load<V>(c + t * w) : V{};
    const double *bt = a.basis + t * a.r + k0;
    UNROLL for (int k = 0; k < C; ++k) ct += acc[k] * bt[k];
    store(c + t * w, ct);
  }
}

template <typename V>
using chunk_fn = void (*)(const Args &, const Cols &, long, long, long, double *);

template <typename V, int... Cs>
struct ChunkTable {
  static constexpr chunk_fn<V> fns[] = {nullptr, add_chunk<Cs, V>...};
};

// add_chunk<C> for C = 1 .. 16 (the last chunk takes r % kChunk).
template <typename V>
using Chunks = ChunkTable<V, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16>;
static_assert(kChunk <= 16, "a chunk kernel for every remainder");

// One candidate b on the w cells from i, any rank: c from the chunks, then the variances and
// their products over time as in cells().
template <typename V>
void cells_chunked(const Args &a, const Cols &cols, long i, long b, double *c) {
  constexpr int w = sizeof(V) / 8;
  long k0 = 0;
  for (; k0 + kChunk <= a.r; k0 += kChunk) Chunks<V>::fns[kChunk](a, cols, i, b, k0, c);
  if (k0 < a.r) Chunks<V>::fns[a.r - k0](a, cols, i, b, k0, c);
  const V fl = V{} + a.floor_;
  const long n_groups = (a.nt + a.group - 1) / a.group;
  const Outputs out(a, i, b, n_groups);
  V sm = V{}, mn = V{} + 1e300;
  for (long g = 0; g < n_groups; ++g) {
    const long t1 = (g + 1) * a.group < a.nt ? (g + 1) * a.group : a.nt;
    V p0 = V{} + 1.0, p1 = p0;  // two chains: the products' latency, not their count, binds
    long t = g * a.group;
    for (; t < t1; ++t) {
      const V ct = load<V>(c + t * w);
      V x = load<V>(cols.u + t * cols.ld_u) - ct * ct;
      x = x > fl ? x : fl;
      if (out.ub) store(out.ub + t * out.lk, x);
      sm += x;
      mn = x < mn ? x : mn;
      if (t & 1)
        p1 *= x;
      else
        p0 *= x;
    }
    const V p = p0 * p1;
    out.group(a, g, p);
  }
  out.sums(a, b, i, sm, mn);
}

// The W columns from i for every candidate. With several candidates the columns' rows are
// first packed into `packed` ((nd + nt) x W), where they stay in L1 for all candidates. R = 0:
// the chunked form, whose c takes nt x W more of `packed`.
template <int R>
void vector_columns(const Args &a, long i, double *packed) {
  Cols cols{a.ks_past + i, a.ks_branch ? a.ks_branch + i : nullptr, a.u ? a.u + i : nullptr,
            a.ns, a.ns, a.ns};
  if (a.ks_past_tiles) {
    cols.ks_past = a.ks_past_tiles + (i / W) * a.n_past * W;
    cols.ld_past = W;
  }
  if (a.k >= 2) {  // one candidate reads each row once: nothing to gain
    double *p = packed;
    if (!a.ks_past_tiles) {
      for (long j = 0; j < a.n_past; ++j)
        std::memcpy(p + W * j, cols.ks_past + j * a.ns, kVectorBytes);
      cols.ks_past = p;
      cols.ld_past = W;
    }
    for (long j = a.n_past; j < a.nd; ++j)
      std::memcpy(p + W * j, cols.ks_branch + (j - a.n_past) * a.ns, kVectorBytes);
    for (long t = 0; t < a.nt; ++t)
      std::memcpy(p + W * (a.nd + t), cols.u + t * a.ns, kVectorBytes);
    cols.ks_branch = p + W * a.n_past;
    cols.u = p + W * a.nd;
    cols.ld_branch = cols.ld_u = W;
  }
  if constexpr (R == 0) {
    double *c = packed + W * (a.nd + a.nt);
    for (long b = 0; b < a.k; ++b) cells_chunked<vec>(a, cols, i, b, c);
  } else {
    for (long b = 0; b < a.k; ++b) cells<R, vec>(a, cols, i, b);
  }
}

// The last ns % W columns, one cell at a time.
template <int R>
void tail_columns(const Args &a) {
  std::vector<double> c(R == 0 ? a.nt : 0);
  for (long i = a.ns - a.ns % W; i < a.ns; ++i) {
    const Cols cols{a.ks_past + i, a.ks_branch ? a.ks_branch + i : nullptr, a.u ? a.u + i : nullptr,
                    a.ns, a.ns, a.ns};
    for (long b = 0; b < a.k; ++b) {
      if constexpr (R == 0)
        cells_chunked<double>(a, cols, i, b, c.data());
      else
        cells<R, double>(a, cols, i, b);
    }
  }
}

// The vectors of columns are shared dynamically among an OpenMP team: on a machine where
// another process holds one core, the other thread takes more of the work. Loaded into a process
// that has imported torch, libgomp.so.1 is torch's own (same soname), so the team is torch's
// intra-op team, whose threads are still spinning from the last torch operation: nothing
// competes for the cores.
template <int R>
void run(const Args &a, int n_threads) {
  const long vectors = a.ns / W;
  if (n_threads > vectors) n_threads = vectors > 1 ? static_cast<int>(vectors) : 1;
  const std::size_t packed_size = static_cast<std::size_t>(a.nd + 2 * a.nt) * W;
  if (n_threads <= 1) {
    std::vector<double> packed(packed_size);
    for (long v = 0; v < vectors; ++v) vector_columns<R>(a, W * v, packed.data());
    tail_columns<R>(a);
    return;
  }
#pragma omp parallel num_threads(n_threads)
  {
    std::vector<double> packed(packed_size);
#pragma omp for schedule(dynamic, 2) nowait
    for (long v = 0; v < vectors; ++v) vector_columns<R>(a, W * v, packed.data());
#pragma omp single nowait
    tail_columns<R>(a);
  }
}

// The tree form: candidate after candidate (shared dynamically among the team), each over all
// its columns. Every candidate reads its own parent's variance; walking one candidate's columns
// in order reads it as one stream (tiled_offset), where a vector-major order touches nt pages
// per vector and candidate and thrashes the TLB with many distinct parents.
// Columns in blocks whose past rows (n x block W doubles) fit in kTreeBlockBytes, at least
// kTreeMinBlock vectors: a block's past rows stay in cache for every candidate.
constexpr long kTreeBlockBytes = 1L << 20, kTreeMinBlock = 32;
// A candidate walks its parent's variance and its child's in the tiled layout (tiled_offset):
// one sequential stream each, which the hardware prefetchers follow (faster than the row-major
// layout with explicit prefetching; docs/performance.md, "Design measurements").
template <int R>
void tree_candidate(const Args &a, long b, double *c, long v0, long v1) {
  const long vectors = a.ns / W;
  const double *up = a.u_c[b];
  for (long v = v0; v < v1; ++v) {
    const long i = W * v;
    Cols cols{a.ks_past + i, nullptr, up + v * a.nt * W, a.ns, a.ns, W};
    if (a.ks_past_tiles) {
      cols.ks_past = a.ks_past_tiles + v * a.n_past * W;
      cols.ld_past = W;
    }
    if constexpr (R == 0)
      cells_chunked<vec>(a, cols, i, b, c);
    else
      cells<R, vec>(a, cols, i, b);
  }
  if (v1 < vectors) return;
  for (long i = vectors * W; i < a.ns; ++i) {
    long ld;
    const long off = tiled_offset(i, a.nt, a.ns, &ld);
    const Cols cols{a.ks_past + i, nullptr, up + off, a.ns, a.ns, ld};
    if constexpr (R == 0)
      cells_chunked<double>(a, cols, i, b, c);
    else
      cells<R, double>(a, cols, i, b);
  }
}

template <int R>
void run_tree(const Args &a, int n_threads) {
  if (n_threads > a.k) n_threads = a.k > 1 ? static_cast<int>(a.k) : 1;
  const std::size_t c_size = static_cast<std::size_t>(a.nt) * W;
  const long vectors = a.ns / W;
  const long fit = kTreeBlockBytes / (8 * W * (a.n_past > 0 ? a.n_past : 1));
  const long block = fit > kTreeMinBlock ? fit : kTreeMinBlock;
  if (n_threads <= 1) {
    std::vector<double> c(c_size);
    for (long v0 = 0; v0 < vectors || v0 == 0; v0 += block) {
      const long v1 = v0 + block < vectors ? v0 + block : vectors;
      for (long b = 0; b < a.k; ++b) tree_candidate<R>(a, b, c.data(), v0, v1);
    }
    return;
  }
#pragma omp parallel num_threads(n_threads)
  {
    std::vector<double> c(c_size);
    for (long v0 = 0; v0 < vectors || v0 == 0; v0 += block) {
      const long v1 = v0 + block < vectors ? v0 + block : vectors;
#pragma omp for schedule(dynamic, 1)
      for (long b = 0; b < a.k; ++b) tree_candidate<R>(a, b, c.data(), v0, v1);
    }
  }
}

typedef void (*run_fn)(const Args &, int);

template <int... Rs>
struct Table {
  static constexpr run_fn fns[] = {run<0>, run<Rs>...};  // [0]: the chunked form
};

using Kernels = Table<1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21,
                      22, 23, 24>;

template <int... Rs>
struct TreeTable {
  static constexpr run_fn fns[] = {run_tree<0>, run_tree<Rs>...};
};

using TreeKernels = TreeTable<1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19,
                              20, 21, 22, 23, 24>;
static_assert(sizeof(Kernels::fns) / sizeof(run_fn) == kMaxRank + 1 || kMaxRank < 24,
              "a kernel for every rank up to kMaxRank");

}  // namespace

extern "C" {

// The instruction sets this library was compiled for, as a space-separated list.
const char *stipp_exact_gain_isa(void) {
  return ""
#ifdef __AVX512F__
         "avx512f "
#endif
#ifdef __AVX2__
         "avx2 "
#endif
#ifdef __FMA__
         "fma "
#endif
#ifdef __ARM_NEON
         "neon "
#endif
         "";
}

// 1 if this CPU has every instruction set the library was compiled for (-march=native builds
// for the build machine: a robot with an older CPU than its build host would die of SIGILL).
// Compiled for the baseline ISA so that it runs anywhere.
#if defined(__x86_64__)
__attribute__((target("arch=x86-64"))) int stipp_exact_gain_cpu_ok(void) {
  __builtin_cpu_init();
#ifdef __AVX512F__
  if (!__builtin_cpu_supports("avx512f")) return 0;
#endif
#ifdef __AVX2__
  if (!__builtin_cpu_supports("avx2")) return 0;
#endif
#ifdef __FMA__
  if (!__builtin_cpu_supports("fma")) return 0;
#endif
  return 1;
}
#else
int stipp_exact_gain_cpu_ok(void) { return 1; }
#endif

// Grid cells per vector, W: the column width of ks_past_tiles.
int stipp_exact_gain_vector_cells(void) { return W; }

// Largest time rank r the kernel keeps in registers (kMaxRank); larger ones are taken in chunks
// of stipp_exact_gain_chunk_rank(). 0: this build takes no rank (not faster than torch here).
int stipp_exact_gain_max_rank(void) { return kMaxRank; }

// Rank columns per chunk of the chunked form (ranks above the register limit, identity basis).
int stipp_exact_gain_chunk_rank(void) { return kMaxRank > 0 ? kChunk : 0; }

// Returns 0 on success, 1 on an unsupported rank or invalid sizes (nothing is written then).
// basis NULL: the identity, r = nt.
int stipp_exact_gain_products(long r, long n_past, long nd, long nt, long ns, long k,
                              long group, const double *ks_past,
                              const double *ks_past_tiles, const double *ks_branch,
                              const double *f_a, const double *lam,
                              const double *ks_c, const double *f_c, const double *coef,
                              const double *basis, const double *u, double floor_,
                              double *prods, double *const *u_kids, int n_threads) {
  if (kMaxRank == 0 || r < 1 || (!basis && r != nt) || n_past < 0 || nd < n_past || nt < 1 ||
      ns < 1 || k < 0 || group < 1)
    return 1;
  Args a{r, n_past, nd, nt, ns, k, group, ks_past, ks_past_tiles, ks_branch, f_a, lam,
         ks_c, f_c, coef, basis, u, floor_, prods, u_kids};
  a.lam_ld = nd;
  Kernels::fns[basis && r <= kMaxRank ? r : 0](a, n_threads < 1 ? 1 : n_threads);
  return 0;
}

// The tree form: candidate b extends its own parent, whose planned observations are the rows
// branch_idx[b * D .. b * D + depth[b]) of the node stores ks_store (rows of ns) and f_store
// (rows of r), and whose normalised variance is u_c[b] (nt x ns values in the tiled layout of
// tiled_offset; so are u_kids[b]). lam is (k, n_past + D): the
// past part, then the branch part (entries past depth[b] are not read); f_a holds the past
// rows only (n_past, r). u_kids may be NULL or hold NULL entries (no variance kept); vsum and
// vmin (k, ns), if not NULL, receive the sum and the minimum over time of each new variance.
// p_c and ratios go together (both NULL or neither): p_c[b] is candidate b's parent's products
// (G x ns, row-major) and ratios (k, G, ns) receives prods / p_c[b], the ratio whose logarithm
// is the gain (dividing here saves gathering the parents' products per call).
// Same arithmetic per candidate as stipp_exact_gain_products. Returns 0, or 1 as that does.
int stipp_exact_gain_products_tree(long r, long n_past, long D, long nt, long ns, long k,
                                   long group, const double *ks_past,
                                   const double *ks_past_tiles, const double *f_a,
                                   const double *ks_store, const double *f_store,
                                   const long *branch_idx, const long *depth,
                                   const double *lam, const double *ks_c, const double *f_c,
                                   const double *coef, const double *basis,
                                   const double *const *u_c, double floor_, double *prods,
                                   double *const *u_kids, double *vsum, double *vmin,
                                   const double *const *p_c, double *ratios, int n_threads) {
  if (kMaxRank == 0 || r < 1 || (!basis && r != nt) || n_past < 0 || D < 0 || nt < 1 ||
      ns < 1 || k < 0 || group < 1 || !u_c || !branch_idx || !depth)
    return 1;
  if (!ratios != !p_c) return 1;
  for (long b = 0; b < k; ++b)
    if (depth[b] < 0 || depth[b] > D || !u_c[b] || (p_c && !p_c[b])) return 1;
  Args a{r, n_past, n_past + D, nt, ns, k, group, ks_past, ks_past_tiles, nullptr, f_a, lam,
         ks_c, f_c, coef, basis, nullptr, floor_, prods, u_kids};
  a.tiled = true;
  a.D = D;
  a.lam_ld = n_past + D;
  a.depth = depth;
  a.branch_idx = branch_idx;
  a.ks_store = ks_store;
  a.f_store = f_store;
  a.u_c = u_c;
  a.vsum = vsum;
  a.vmin = vmin;
  a.p_c = p_c;
  a.ratios = ratios;
  TreeKernels::fns[basis && r <= kMaxRank ? r : 0](a, n_threads < 1 ? 1 : n_threads);
  return 0;
}

}  // extern "C"
