// CPU kernels of the skeleton convolution (contract in kernels/skeleton_conv.h; SPEC §3-4, §7):
// forward with fused bias + leaky_relu, data gradient, weight/bias gradient, the gradient-penalty double
// backward of one layer (the penalty seed is kernels/cpu/gradient_penalty.cpp). Checked by
// tests/kernels/test_skeleton_conv.cpp against dense naive loops (float64 and float32, ragged segments
// down to L = 3, thread-count determinism) and timed by bench/bench_skeleton_conv.cpp (numbers in docs/performance.md).
//
// Design.
// - Block-sparse: every loop runs over neighbour blocks (output entity e, input entity j in N(e)) only;
//   masked weights are never read.
// - Padding: the input of a call is padded once into a scratch buffer with the pad.h layout (segment k,
//   channel c at C*(start[k] + 2*pad*k) + c*(L_k + 2*pad)), reflect for the input of a conv, zeros for the
//   output gradient of the data gradient. Segments are padded separately, so nothing reads across a
//   segment boundary. The reflect adjoint is folded into the data gradient as a gather per frame.
// - Inner loops are contiguous over time in chunks of kLanes frames with independent lanes, so they
//   vectorise at any SIMD width dividing kLanes, and each output value is accumulated in one fixed order
//   (bias, then neighbours ascending, channels ascending, taps ascending) whatever the width.
// - SIMD width: this file is compiled once per width (SSE2 baseline, AVX2, AVX-512; kernels/cpu/simd.h),
//   each into its own namespace; the public kernels (kernels/cpu/skeleton_conv_dispatch.cpp) call the
//   variant chosen at run time. Wider variants block more rows per pass; the order of every sum is the
//   same, so all widths give the same bits (tests/kernels/test_simd_widths.cpp).
// - Determinism: work items are (segment time tile x entity) and write disjoint outputs; every sum over
//   time (weight and bias gradients, penalty) belongs to one item and runs in a fixed lane/tile order whose
//   boundaries depend only on the problem size. No reductions or atomics, so 1, 2 or 3 threads agree
//   bit for bit (dynamic scheduling only changes who computes an item, never how).
#include "kernels/skeleton_conv.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "base/check.h"
#include "kernels/cpu/tiles.h"
#include "kernels/parallel.h"
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>  // the broadcasts of RowQuads::repeat (usable under the variant's target pragma)
#endif
// Last: this file is compiled once per SIMD width (kernels/cpu/simd.h); the public kernels are the
// dispatchers in kernels/cpu/skeleton_conv_dispatch.cpp.
#include "kernels/cpu/simd_target.h"

namespace sb::kern::SB_ISA_NS {

SB_DECLARE_CPU_KERNELS(SB_SKELETON_CONV_KERNELS)

namespace {

using cpu::for_each_item;
using cpu::make_aligned_tiles;
using cpu::scratch;
using cpu::Tile;

constexpr int64_t kLanes = 16;     // frames per vector chunk; a multiple of every SIMD width in use
constexpr int64_t kTile = 64;      // target frames per time tile (a multiple of kLanes)
constexpr int64_t kRowBlock = 16;  // output rows accumulated together per pass over the inputs

int64_t round_up(int64_t n, int64_t m) { return (n + m - 1) / m * m; }

// The time tiles of a segment: kTile frames each (whole SIMD chunks), the last one at least 2*pad + 2
// frames, so the first and last tile of a segment cover every frame whose reflect-adjoint gather needs
// pad-region values (see backward_data_item). Which frames share a tile changes no value: every output
// frame is the same sum over channels and taps whichever tile computes it.
const std::vector<Tile>& conv_tiles(const Segments& s, int64_t pad) {
  return make_aligned_tiles(s, std::max(kTile, round_up(2 * pad + 2, kLanes)), 2 * pad + 2);
}

// ---- padded copies -----------------------------------------------------------------------------------

// Element offset of (segment k, channel c) in a buffer padded by `pad` frames per side.
int64_t padded_row(int64_t C, const Segments& s, int64_t pad, int64_t k, int64_t c) {
  return C * (s.start[k] + 2 * pad * k) + c * (s.len[k] + 2 * pad);
}

int64_t padded_size(int64_t C, const Segments& s, int64_t pad) { return C * (s.total + 2 * pad * s.count); }

// Slack after a padded buffer: vector chunks may run up to kLanes - 1 frames past a tile (those lanes are
// discarded) plus the taps; the slack is zeroed so nothing uninitialised is ever read.
int64_t slack(int64_t ksize) { return kLanes + ksize; }

// dst = reflect-pad(src) (reflect = true: x[-m] = x[m], x[L-1+m] = x[L-1-m]) or zero-pad, per row. With
// `act` (zero padding only) the rows are src read through the fused epilogue's derivative, src (.) phi'(act),
// rounded once as masked_gradient rounds it: the data gradient's one pass over gy.
template <class T>
T* make_padded(int slot, int64_t C, const Segments& s, int64_t pad, int64_t ksize, const T* src, bool reflect,
               const T* act = nullptr, T slope = T(0)) {
  const int64_t n = padded_size(C, s, pad);
  T* dst = scratch<T>(slot, static_cast<size_t>(n + slack(ksize)));
  std::fill(dst + n, dst + n + slack(ksize), T(0));
  parallel_for(
      s.count * C,
      [&](int64_t kc) {
        const int64_t k = kc / C, c = kc % C, L = s.len[k];
        const T* x = src + C * s.start[k] + c * L;
        T* d = dst + padded_row(C, s, pad, k, c);
        if (act) {
          const T* a = act + C * s.start[k] + c * L;
          T* dp = d + pad;
          const T sv = slope;
#pragma omp simd
          for (int64_t t = 0; t < L; ++t) {  // both products, then a select (as masked_gradient)
            const T sl = x[t] * sv;
            dp[t] = a[t] > T(0) ? x[t] : sl;
          }
        } else {
          std::memcpy(d + pad, x, static_cast<size_t>(L) * sizeof(T));
        }
        for (int64_t m = 1; m <= pad; ++m) {
          d[pad - m] = reflect ? x[m] : T(0);
          d[pad + L - 1 + m] = reflect ? x[L - 1 - m] : T(0);
        }
      },
      64);
  return dst;
}

// Elementwise work over [0, n) in blocks of kBlock elements, the blocks spread over the threads and each
// one a plain loop the caller vectorises (a per-element call through parallel_for stays scalar and was
// ~6 % of an iteration in masked_gradient alone). Every element is computed alone, so the split changes
// no value.
constexpr int64_t kBlock = 4096;

template <class F>
void for_each_block(int64_t n, F&& f) {
  parallel_for((n + kBlock - 1) / kBlock, [&](int64_t b) { f(b * kBlock, std::min(n, (b + 1) * kBlock)); });
}

// gy read through the fused epilogue's derivative (kernels/skeleton_conv.h): gy (.) phi'(act) into the
// caller thread's scratch slot 3 (the passes use slots 0 to 2), or gy itself when act is null. One
// rounding per element, the same as mul(gy, leaky_mask(act)).
template <class T>
const T* masked_gradient(int64_t n, const T* gy, const T* act, T slope) {
  if (act == nullptr) return gy;
  T* dst = scratch<T>(3, static_cast<size_t>(n));
  for_each_block(n, [=](int64_t i0, int64_t i1) {  // by value: no captured reference reloaded per element
#pragma omp simd
    for (int64_t i = i0; i < i1; ++i) {
      // gy * 1 is gy: both products exist, so the select vectorises (a conditional multiply would not).
      const T sl = gy[i] * slope;
      dst[i] = act[i] > T(0) ? gy[i] : sl;
    }
  });
  return dst;
}

// A padded source buffer of a conv-like pass.
template <class T>
struct RowSource {
  const T* base;  // padded buffer (make_padded layout)
  int64_t C;      // its channels
  int64_t pad;    // its padding per side
};

// ---- inner loops -----------------------------------------------------------------------------------

// SIMD vectors through GCC/Clang vector extensions, as wide as this variant's ISA (16 bytes on the
// x86-64 baseline, 32 for AVX2, 64 for AVX-512). Only independent lanes are vectorised, so the width
// never changes a result.
constexpr int kVecBytes = SB_SIMD_BYTES;

template <class T>
struct Simd {
  typedef T V __attribute__((vector_size(kVecBytes)));
  static constexpr int64_t width = kVecBytes / static_cast<int64_t>(sizeof(T));
  // Vectors per register-blocked row chunk: up to 4, and the chunk divides kLanes.
  static constexpr int64_t nv = std::min<int64_t>(4, std::max<int64_t>(1, kLanes / width));
  static constexpr int64_t chunk = nv * width;
  // Vectors per chunk where a tile has two whole chunks left: 2 on AVX-512 float (32 frames), so each
  // broadcast weight serves two products; it changes which instruction computes a frame, not its sum.
  static constexpr int64_t wide_nv = kVecBytes == 64 && nv == 1 ? 2 : nv;
  // Rows accumulated together: as many as keep R * nv accumulators in registers (12 of the 16 SSE/AVX2
  // registers, 24 of the 32 AVX-512 ones), at most 9 (the widest skeleton layer's rows per entity).
  static constexpr int max_rows = static_cast<int>(std::min<int64_t>(9, (kVecBytes == 64 ? 24 : 12) / nv));
  static V load(const T* p) {
    V v;
    std::memcpy(&v, p, sizeof(V));
    return v;
  }
  static void store(T* p, const V& v) { std::memcpy(p, &v, sizeof(V)); }
};

// The register-blocked core of every conv-like pass. For R rows and one chunk of frames [t, t + chunk):
//   acc[r][t..] += sum over source channels c (list order), taps m (ascending) of
//                  w[r*wr + c_off[c] + m*ws] * src[c][t + m .. ]
// accumulated one product at a time, i.e. exactly the naive order (channel, then tap), whatever R or the
// vector width. The accumulators stay in registers across the whole channel/tap loop.
// KS > 0 fixes the tap count at compile time (5 for skeleton convs, 1 for FiLM stacks); KS = 0 reads it.
template <class T, int R, int KS, int64_t NV>
inline void conv_rows_chunk(T* acc, int64_t lda, int64_t t, const T* const* src, const int64_t* c_off, int64_t nc,
                            const T* w, int64_t wr, int64_t ws, int64_t ksize_rt) {
  const int64_t ksize = KS > 0 ? KS : ksize_rt;
  using S = Simd<T>;
  using V = typename S::V;
  constexpr int64_t W = S::width;
  V a[R][NV];
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 4
    for (int64_t v = 0; v < NV; ++v) a[r][v] = S::load(acc + r * lda + t + v * W);
  for (int64_t c = 0; c < nc; ++c) {
    const T* x = src[c] + t;
    const T* wc = w + c_off[c];
    for (int64_t m = 0; m < ksize; ++m) {
      V xv[NV];
#pragma GCC unroll 4
      for (int64_t v = 0; v < NV; ++v) xv[v] = S::load(x + m + v * W);
#pragma GCC unroll 16
      for (int r = 0; r < R; ++r) {
        const T wv = wc[r * wr + m * ws];
#pragma GCC unroll 4
        for (int64_t v = 0; v < NV; ++v) a[r][v] = a[r][v] + wv * xv[v];
      }
    }
  }
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 4
    for (int64_t v = 0; v < NV; ++v) S::store(acc + r * lda + t + v * W, a[r][v]);
}

// Rows in blocks of Simd::max_rows (3 on SSE: 5 = 3 + 2, 6 = 3 + 3, 9 = 3 + 3 + 3; 6 on AVX2; 9 on
// AVX-512, so a whole entity's rows share every source load), then one block of the remaining rows.
template <class T, int KS, int R>
void conv_rows_block(T* acc, int64_t lda, int64_t n, const T* const* rows, const int64_t* c_off, int64_t nc, const T* w,
                     int64_t wr, int64_t ws, int64_t ksize) {
  using S = Simd<T>;
  int64_t t = 0;
  if constexpr (S::wide_nv > S::nv)
    for (; t + S::wide_nv * S::width <= n; t += S::wide_nv * S::width)
      conv_rows_chunk<T, R, KS, S::wide_nv>(acc, lda, t, rows, c_off, nc, w, wr, ws, ksize);
  for (; t < n; t += S::chunk) conv_rows_chunk<T, R, KS, S::nv>(acc, lda, t, rows, c_off, nc, w, wr, ws, ksize);
}

template <class T, int KS>
void conv_rows(T* acc, int64_t lda, int64_t nr, int64_t n, const T* const* rows, const int64_t* c_off, int64_t nc,
               const T* w, int64_t wr, int64_t ws, int64_t ksize) {
  constexpr int RM = Simd<T>::max_rows;
  static_assert(RM >= 1 && RM <= 9, "row blocks of 1 to 9 rows");
  int64_t r = 0;
  for (; r + RM <= nr; r += RM)
    conv_rows_block<T, KS, RM>(acc + r * lda, lda, n, rows, c_off, nc, w + r * wr, wr, ws, ksize);
  T* a = acc + r * lda;
  const T* wb = w + r * wr;
  switch (nr - r) {  // the rest, fewer than RM rows (cases at or above RM never run)
    case 0:
      break;
#define SB_CONV_REST(R)                                                                             \
  case R:                                                                                           \
    if constexpr (R < RM) conv_rows_block<T, KS, R>(a, lda, n, rows, c_off, nc, wb, wr, ws, ksize); \
    break;
      SB_CONV_REST(1)
      SB_CONV_REST(2)
      SB_CONV_REST(3)
      SB_CONV_REST(4)
      SB_CONV_REST(5)
      SB_CONV_REST(6)
      SB_CONV_REST(7)
      SB_CONV_REST(8)
#undef SB_CONV_REST
    default:
      break;
  }
}

// acc (nr rows of stride lda, n frames, n a multiple of kLanes) += the contributions of the source
// channels chans[0..nc) of a padded buffer, read from padded frame q0 on; the coefficient of row r,
// channel chans[i], tap m is w[r*wr + chans[i]*wc + m*ws].
template <class T>
void accumulate_block(T* acc, int64_t lda, int64_t nr, int64_t n, const RowSource<T>& src, const Segments& s,
                      int64_t seg, int64_t q0, const int32_t* chans, int64_t nc, const T* w, int64_t wr, int64_t wc,
                      int64_t ws, int64_t ksize) {
  const T** rows = scratch<const T*>(0, static_cast<size_t>(nc + 1));
  int64_t* c_off = scratch<int64_t>(0, static_cast<size_t>(nc + 1));
  for (int64_t i = 0; i < nc; ++i) {
    rows[i] = src.base + padded_row(src.C, s, src.pad, seg, chans[i]) + q0;
    c_off[i] = chans[i] * wc;
  }
  if (ksize == 5) {
    conv_rows<T, 5>(acc, lda, nr, n, rows, c_off, nc, w, wr, ws, ksize);
  } else if (ksize == 1) {
    conv_rows<T, 1>(acc, lda, nr, n, rows, c_off, nc, w, wr, ws, ksize);
  } else {
    conv_rows<T, 0>(acc, lda, nr, n, rows, c_off, nc, w, wr, ws, ksize);
  }
}

// Input channel ids of the neighbours of output entity e (ascending), into a per-thread list.
const int32_t* neighbour_channels(const SkelConvGeom& g, int64_t e, int64_t* count) {
  int32_t* ch = scratch<int32_t>(0, static_cast<size_t>(g.cin()));
  int64_t n = 0;
  for (int32_t q = g.nbr_ptr[e]; q < g.nbr_ptr[e + 1]; ++q)
    for (int64_t i = 0; i < g.cin_per; ++i) ch[n++] = static_cast<int32_t>(g.nbr_idx[q] * g.cin_per + i);
  *count = n;
  return ch;
}

// ---- forward-like pass (forward, and eps_out of the double backward) --------------------------------

enum class Epilogue { Identity, Leaky, LeakyDerivative };

// One item: output entity e on one tile. acc = bias; acc += W_e (*) xpad; then the epilogue.
template <class T>
void forward_item(const SkelConvGeom& g, const Segments& s, const RowSource<T>& xp, const T* w, const T* b,
                  const Tile& tl, int64_t e, Epilogue ep, const T* u, T slope, T* y) {
  int64_t nc = 0;
  const int32_t* chans = neighbour_channels(g, e, &nc);
  const int64_t n = round_up(tl.len, kLanes), K = g.ksize, Cin = g.cin(), Cout = g.cout(), L = s.len[tl.seg];
  T* acc = scratch<T>(1, static_cast<size_t>(kRowBlock * n));
  for (int64_t r0 = 0; r0 < g.cout_per; r0 += kRowBlock) {
    const int64_t nr = std::min(kRowBlock, g.cout_per - r0), o0 = e * g.cout_per + r0;
    for (int64_t r = 0; r < nr; ++r) {
      const T bias = b ? b[o0 + r] : T(0);
      T* ar = acc + r * n;
#pragma omp simd
      for (int64_t t = 0; t < n; ++t) ar[t] = bias;
    }
    // padded index t0 + m reads x[t0 + m - pad]: tap m of output frame t0.
    accumulate_block(acc, n, nr, n, xp, s, tl.seg, tl.t0, chans, nc, w + o0 * Cin * K, Cin * K, K, 1, K);
    for (int64_t r = 0; r < nr; ++r) {
      const int64_t off = Cout * s.start[tl.seg] + (o0 + r) * L + tl.t0;
      const T* a = acc + r * n;
      T* out = y + off;
      // The epilogues are vectorised (omp simd: out never overlaps the scratch rows); each element is the
      // same select of the same product as in scalar code.
      if (ep == Epilogue::Identity) {
        std::memcpy(out, a, static_cast<size_t>(tl.len) * sizeof(T));
      } else if (ep == Epilogue::Leaky) {
#pragma omp simd
        for (int64_t t = 0; t < tl.len; ++t) out[t] = a[t] > T(0) ? a[t] : slope * a[t];
      } else {
        const T* uu = u + off;
#pragma omp simd
        for (int64_t t = 0; t < tl.len; ++t) out[t] = uu[t] > T(0) ? a[t] : slope * a[t];
      }
    }
  }
}

template <class T>
void forward_pass(const SkelConvGeom& g, const Segments& s, const RowSource<T>& xp, const T* w, const T* b, Epilogue ep,
                  const T* u, T slope, T* y) {
  const std::vector<Tile>& tiles = conv_tiles(s, xp.pad);
  const int64_t E = g.entities_out;
  for_each_item(static_cast<int64_t>(tiles.size()) * E,
                [&](int64_t it) { forward_item(g, s, xp, w, b, tiles[it / E], it % E, ep, u, slope, y); });
}

// ---- data gradient -----------------------------------------------------------------------------------

// Transposed neighbour lists: the output entities that read input entity j (ascending).
// The reader lists of a call: the geometry's rev_ptr/rev_idx, or ones built for it.
struct Readers {
  const int32_t* ptr = nullptr;
  const int32_t* idx = nullptr;
};

// One item: input entity j on one tile [t0, t0 + len) of segment k. With z = W^T (*) gy on the padded
// frame grid (z[q] = sum_o sum_m w[o,i,m] gy[o, q - m]), gx[s] = z[s + pad] plus the mirrored pad frames
// z[pad - s] (1 <= s <= pad) and z[2L - 2 - s + pad] (L-1-pad <= s <= L-2). z is computed on
// [lo, hi): the tile's own frames, extended to the segment's pad region at its first and last tile; the
// tile length >= pad + 1 guarantees no other tile needs pad-region values.
template <class T>
void backward_data_item(const SkelConvGeom& g, const Segments& s, const RowSource<T>& gp, const Readers& rd, const T* w,
                        const Tile& tl, int64_t j, T* gx) {
  const int64_t K = g.ksize, pad = (K - 1) / 2, L = s.len[tl.seg], Cin = g.cin(), cpo = g.cout_per;
  const int64_t lo = tl.t0 == 0 ? 0 : tl.t0 + pad;
  const int64_t hi = tl.t0 + tl.len == L ? L + 2 * pad : tl.t0 + tl.len + pad;
  const int64_t n = round_up(hi - lo, kLanes);
  // Reader channels: every output channel of every entity that reads j.
  const int64_t nreaders = rd.ptr[j + 1] - rd.ptr[j];
  int32_t* chans = scratch<int32_t>(1, static_cast<size_t>(nreaders * cpo + 1));
  int64_t nc = 0;
  for (int32_t q = rd.ptr[j]; q < rd.ptr[j + 1]; ++q)
    for (int64_t r = 0; r < cpo; ++r) chans[nc++] = static_cast<int32_t>(rd.idx[q] * cpo + r);
  T* acc = scratch<T>(1, static_cast<size_t>(kRowBlock * n));
  for (int64_t r0 = 0; r0 < g.cin_per; r0 += kRowBlock) {
    const int64_t nr = std::min(kRowBlock, g.cin_per - r0), i0 = j * g.cin_per + r0;
    std::fill(acc, acc + nr * n, T(0));
    // gy is zero-padded by K-1 = 2 pad: z[q] = sum_m w[o,i,K-1-m] * gpad[o][q + m] (taps flipped).
    accumulate_block(acc, n, nr, n, gp, s, tl.seg, lo, chans, nc, w + i0 * K + (K - 1), K, Cin * K, -1, K);
    for (int64_t r = 0; r < nr; ++r) {
      const T* z = acc + r * n - lo;  // z[q] for q in [lo, hi)
      T* out = gx + Cin * s.start[tl.seg] + (i0 + r) * L;
      // out[t] = z[t + pad], then the mirrored pad frames added in the scalar order (the left one first),
      // so the bulk copy is vectorised and only the few edge frames take a second pass.
      const int64_t t_end = tl.t0 + tl.len;
#pragma omp simd
      for (int64_t t = tl.t0; t < t_end; ++t) out[t] = z[t + pad];
      for (int64_t t = std::max<int64_t>(tl.t0, 1); t < std::min<int64_t>(t_end, pad + 1); ++t) out[t] += z[pad - t];
      for (int64_t t = std::max<int64_t>(tl.t0, L - 1 - pad); t < std::min<int64_t>(t_end, L - 1); ++t)
        out[t] += z[2 * L - 2 - t + pad];
    }
  }
}

// ---- weight gradient ------------------------------------------------------------------------------

// Sums over time use kWLanes fixed lanes: frame t of a segment adds into lane t mod kWLanes, and the lanes
// are added left to right at the end. The lane count is a constant (not the SIMD width), so the result is
// the same on every ISA and thread count; only the lanes are vectorised.
constexpr int64_t kWLanes = 4;
constexpr int64_t kWeightBlock = 32;  // neighbour channels per weight-gradient work item

template <class T>
struct Lanes {
  typedef T V __attribute__((vector_size(kWLanes * sizeof(T))));
  // By reference: returning a 32-byte vector (double) by value would change the ABI on the SSE baseline.
  static void load(V& v, const T* p) { std::memcpy(&v, p, sizeof(V)); }
  static T sum(const V& v) {
    T a = v[0];
    for (int64_t l = 1; l < kWLanes; ++l) a += v[l];
    return a;
  }
};

// For R output rows and one source channel: part[r][m] += sum_t gy_r[t] * xpad[t + m] for taps
// m0 .. m0 + NM over every segment, accumulators in registers.
template <class T, int R, int NM>
void weight_taps(const Segments& s, const T* gy, int64_t Cout, int64_t o0, const RowSource<T>& xp, int64_t c,
                 int64_t m0, typename Lanes<T>::V (*part)[5]) {
  using LV = Lanes<T>;
  using V = typename LV::V;
  V p[R][NM];
  for (int r = 0; r < R; ++r)
    for (int m = 0; m < NM; ++m) p[r][m] = part[r][m];
  for (int64_t k = 0; k < s.count; ++k) {
    const int64_t L = s.len[k], full = L / kWLanes * kWLanes;
    const T* x = xp.base + padded_row(xp.C, s, xp.pad, k, c) + m0;
    const T* g[R];
    for (int r = 0; r < R; ++r) g[r] = gy + Cout * s.start[k] + (o0 + r) * L;
    for (int64_t t = 0; t < full; t += kWLanes) {
      V gv[R];
#pragma GCC unroll 2
      for (int r = 0; r < R; ++r) LV::load(gv[r], g[r] + t);
#pragma GCC unroll 5
      for (int m = 0; m < NM; ++m) {
        V xv;
        LV::load(xv, x + t + m);
#pragma GCC unroll 2
        for (int r = 0; r < R; ++r) p[r][m] = p[r][m] + gv[r] * xv;
      }
    }
    for (int64_t l = 0; l < L - full; ++l)  // tail frames keep their lane, t mod kWLanes
      for (int r = 0; r < R; ++r)
        for (int m = 0; m < NM; ++m) p[r][m][l] += g[r][full + l] * x[full + l + m];
  }
  for (int r = 0; r < R; ++r)
    for (int m = 0; m < NM; ++m) part[r][m] = p[r][m];
}

// Taps in groups of up to five (one group for ksize 5 and 1).
template <class T, int R>
void weight_channel(const Segments& s, const T* gy, int64_t Cout, int64_t o0, const RowSource<T>& xp, int64_t c,
                    int64_t ksize, int64_t Cin, bool accumulate, T* gw) {
  using V = typename Lanes<T>::V;
  for (int64_t m0 = 0; m0 < ksize; m0 += 5) {
    V part[R][5];
    for (int r = 0; r < R; ++r)
      for (int m = 0; m < 5; ++m) part[r][m] = V{};
    const int64_t nm = std::min<int64_t>(5, ksize - m0);
    switch (nm) {
      case 5:
        weight_taps<T, R, 5>(s, gy, Cout, o0, xp, c, m0, part);
        break;
      case 4:
        weight_taps<T, R, 4>(s, gy, Cout, o0, xp, c, m0, part);
        break;
      case 3:
        weight_taps<T, R, 3>(s, gy, Cout, o0, xp, c, m0, part);
        break;
      case 2:
        weight_taps<T, R, 2>(s, gy, Cout, o0, xp, c, m0, part);
        break;
      default:
        weight_taps<T, R, 1>(s, gy, Cout, o0, xp, c, m0, part);
        break;
    }
    for (int r = 0; r < R; ++r)
      for (int64_t m = 0; m < nm; ++m) {
        T& dst = gw[((o0 + r) * Cin + c) * ksize + m0 + m];
        const T v = Lanes<T>::sum(part[r][m]);
        dst = accumulate ? dst + v : v;
      }
  }
}

// Wider variants: Q = (vector width) / kWLanes rows share one vector, each row keeping its own kWLanes
// lanes, so a sum still runs per (row, tap, lane) over the same frames in the same order; only more of
// them advance per instruction. The Q rows' gy are interleaved once per item (pack: per segment, per
// chunk of kWLanes frames, row q's lanes at q * kWLanes), and each x chunk is repeated Q times.
template <class T>
struct RowQuads {
  static constexpr int64_t Q = std::max<int64_t>(1, kVecBytes / (kWLanes * static_cast<int64_t>(sizeof(T))));
  typedef T W __attribute__((vector_size(Q * kWLanes * sizeof(T))));
  static void load(W& v, const T* p) { std::memcpy(&v, p, sizeof(W)); }
  // [p[0..kWLanes)] x Q as one broadcasting load (GCC builds a generic shuffle or copies of it through
  // the stack, which stalls the wide reload and made this path 10x slower).
  static void repeat(W& v, const T* p) {
    static_assert(kWLanes == 4 && Q > 1, "repeats 4 lanes; Q = 1 does not use the packed path");
#if SB_SIMD_ISA == 2
    // The zero-masking forms with every lane selected: the plain ones start from an undefined register,
    // which GCC 12 reports as maybe-uninitialised.
    if constexpr (sizeof(T) == 4)
      v = reinterpret_cast<W>(_mm512_maskz_broadcast_f32x4(0xFFFF, _mm_loadu_ps(reinterpret_cast<const float*>(p))));
    else
      v = reinterpret_cast<W>(_mm512_maskz_broadcast_f64x4(0xFF, _mm256_loadu_pd(reinterpret_cast<const double*>(p))));
#elif SB_SIMD_ISA == 1
    static_assert(sizeof(T) == 4, "AVX2 packs float rows only (Q = 1 for double)");
    v = reinterpret_cast<W>(_mm256_broadcast_ps(reinterpret_cast<const __m128*>(p)));
#else
    static_assert(Q == 1, "the baseline has no packed path");
#endif
  }
};

// The interleaved gy of rows o0 .. o0 + Q - 1 over every segment's full lane chunks.
template <class T>
const T* pack_rows(const Segments& s, const T* gy, int64_t Cout, int64_t o0) {
  constexpr int64_t Q = RowQuads<T>::Q;
  int64_t n = 0;
  for (int64_t k = 0; k < s.count; ++k) n += s.len[k] / kWLanes * kWLanes;
  T* pk = scratch<T>(2, static_cast<size_t>(n * Q));
  T* d = pk;
  for (int64_t k = 0; k < s.count; ++k) {
    const int64_t L = s.len[k], full = L / kWLanes * kWLanes;
    for (int64_t t = 0; t < full; t += kWLanes)
      for (int64_t q = 0; q < Q; ++q, d += kWLanes)
        std::memcpy(d, gy + Cout * s.start[k] + (o0 + q) * L + t, kWLanes * sizeof(T));
  }
  return pk;
}

// weight_taps for Q packed rows: part[m] holds row q's lanes at q * kWLanes.
template <class T, int NM>
void weight_taps_packed(const Segments& s, const T* pk, const T* gy, int64_t Cout, int64_t o0, const RowSource<T>& xp,
                        int64_t c, int64_t m0, typename RowQuads<T>::W* part) {
  using RQ = RowQuads<T>;
  using W = typename RQ::W;
  constexpr int64_t Q = RQ::Q;
  W p[NM];
  for (int m = 0; m < NM; ++m) p[m] = part[m];
  for (int64_t k = 0; k < s.count; ++k) {
    const int64_t L = s.len[k], full = L / kWLanes * kWLanes;
    const T* x = xp.base + padded_row(xp.C, s, xp.pad, k, c) + m0;
    for (int64_t t = 0; t < full; t += kWLanes, pk += Q * kWLanes) {
      W gv;
      RQ::load(gv, pk);
#pragma GCC unroll 5
      for (int m = 0; m < NM; ++m) {
        W xv;
        RQ::repeat(xv, x + t + m);
        p[m] = p[m] + gv * xv;
      }
    }
    for (int64_t q = 0; q < Q; ++q) {  // tail frames keep their lane, t mod kWLanes
      const T* g = gy + Cout * s.start[k] + (o0 + q) * L;
      for (int64_t l = 0; l < L - full; ++l)
        for (int m = 0; m < NM; ++m) p[m][q * kWLanes + l] += g[full + l] * x[full + l + m];
    }
  }
  for (int m = 0; m < NM; ++m) part[m] = p[m];
}

template <class T>
void weight_channel_packed(const Segments& s, const T* pk, const T* gy, int64_t Cout, int64_t o0,
                           const RowSource<T>& xp, int64_t c, int64_t ksize, int64_t Cin, bool accumulate, T* gw) {
  using W = typename RowQuads<T>::W;
  constexpr int64_t Q = RowQuads<T>::Q;
  for (int64_t m0 = 0; m0 < ksize; m0 += 5) {
    W part[5];
    for (int m = 0; m < 5; ++m) part[m] = W{};
    const int64_t nm = std::min<int64_t>(5, ksize - m0);
    switch (nm) {
      case 5:
        weight_taps_packed<T, 5>(s, pk, gy, Cout, o0, xp, c, m0, part);
        break;
      case 4:
        weight_taps_packed<T, 4>(s, pk, gy, Cout, o0, xp, c, m0, part);
        break;
      case 3:
        weight_taps_packed<T, 3>(s, pk, gy, Cout, o0, xp, c, m0, part);
        break;
      case 2:
        weight_taps_packed<T, 2>(s, pk, gy, Cout, o0, xp, c, m0, part);
        break;
      default:
        weight_taps_packed<T, 1>(s, pk, gy, Cout, o0, xp, c, m0, part);
        break;
    }
    for (int64_t q = 0; q < Q; ++q)
      for (int64_t m = 0; m < nm; ++m) {
        T& dst = gw[((o0 + q) * Cin + c) * ksize + m0 + m];
        T v = part[m][q * kWLanes];  // the lanes left to right, as Lanes::sum
        for (int64_t l = 1; l < kWLanes; ++l) v += part[m][q * kWLanes + l];
        dst = accumulate ? dst + v : v;
      }
  }
}

// One item: output entity e, neighbour channels [c0, c1) of its list. The first block of an entity also
// writes the exact zeros outside the mask (unless accumulating) and the bias gradient, so every gw/gb
// entry has exactly one writer.
template <class T>
void backward_weight_item(const SkelConvGeom& g, const Segments& s, const RowSource<T>& xp, const T* gy, int64_t e,
                          int64_t c0, int64_t c1, bool accumulate, T* gw, T* gb) {
  int64_t nc = 0;
  const int32_t* chans = neighbour_channels(g, e, &nc);
  const int64_t K = g.ksize, Cin = g.cin(), Cout = g.cout(), oe = e * g.cout_per;
  c1 = std::min(c1, nc);
  constexpr int64_t Q = RowQuads<T>::Q;
  int64_t r0 = 0;  // rows below r0 go Q at a time through the packed path (wider variants only)
  if constexpr (Q > 1) {
    for (; r0 + Q <= g.cout_per; r0 += Q) {
      const T* pk = pack_rows(s, gy, Cout, oe + r0);
      for (int64_t i = c0; i < c1; ++i)
        weight_channel_packed<T>(s, pk, gy, Cout, oe + r0, xp, chans[i], K, Cin, accumulate, gw);
    }
  }
  for (int64_t i = c0; i < c1; ++i) {
    int64_t r = r0;
    for (; r + 2 <= g.cout_per; r += 2) weight_channel<T, 2>(s, gy, Cout, oe + r, xp, chans[i], K, Cin, accumulate, gw);
    for (; r < g.cout_per; ++r) weight_channel<T, 1>(s, gy, Cout, oe + r, xp, chans[i], K, Cin, accumulate, gw);
  }
  if (c0 != 0) return;
  if (!accumulate) {
    int32_t q = g.nbr_ptr[e];
    for (int64_t j = 0; j < g.entities_in; ++j) {
      if (q < g.nbr_ptr[e + 1] && g.nbr_idx[q] == j) {  // a neighbour: written above
        ++q;
        continue;
      }
      for (int64_t o = oe; o < oe + g.cout_per; ++o) {
        T* blk = gw + (o * Cin + j * g.cin_per) * K;
        std::fill(blk, blk + g.cin_per * K, T(0));
      }
    }
  }
  if (gb) {
    using LV = Lanes<T>;
    for (int64_t o = oe; o < oe + g.cout_per; ++o) {
      typename LV::V part{};
      for (int64_t k = 0; k < s.count; ++k) {
        const int64_t L = s.len[k], full = L / kWLanes * kWLanes;
        const T* row = gy + Cout * s.start[k] + o * L;
        for (int64_t t = 0; t < full; t += kWLanes) {
          typename LV::V v;
          LV::load(v, row + t);
          part = part + v;
        }
        for (int64_t l = 0; l < L - full; ++l) part[l] += row[full + l];
      }
      gb[o] = LV::sum(part);
    }
  }
}

template <class T>
void weight_pass(const SkelConvGeom& g, const Segments& s, const RowSource<T>& xp, const T* gy, bool accumulate, T* gw,
                 T* gb) {
  // Items: (entity, block of kWeightBlock neighbour channels), in entity order.
  static thread_local std::vector<int64_t> item_tls;
  std::vector<int64_t>& item = item_tls;  // item[i] = e * stride + block
  item.clear();
  const int64_t stride = (g.cin() + kWeightBlock - 1) / kWeightBlock + 1;
  for (int64_t e = 0; e < g.entities_out; ++e) {
    const int64_t nc = (g.nbr_ptr[e + 1] - g.nbr_ptr[e]) * g.cin_per;
    for (int64_t b = 0; b == 0 || b * kWeightBlock < nc; ++b) item.push_back(e * stride + b);
  }
  for_each_item(static_cast<int64_t>(item.size()), [&](int64_t it) {
    const int64_t e = item[it] / stride, b = item[it] % stride;
    backward_weight_item(g, s, xp, gy, e, b * kWeightBlock, (b + 1) * kWeightBlock, accumulate, gw, gb);
  });
}

}  // namespace

// ---- public kernels ------------------------------------------------------------------------------------

template <class T>
void skeleton_conv_forward(const SkelConvGeom& g, const Segments& s, const T* x, const T* w, const T* b, T* y,
                           bool apply_act, T leaky_slope) {
  check_skeleton_conv_geometry(g, s);
  if (s.total == 0) return;
  SB_CHECK(x && w && y, "[skeleton_conv] forward expected x, w and y, got a null pointer");
  const int64_t pad = (g.ksize - 1) / 2;
  const RowSource<T> xp{make_padded(0, g.cin(), s, pad, g.ksize, x, true), g.cin(), pad};
  forward_pass(g, s, xp, w, b, apply_act ? Epilogue::Leaky : Epilogue::Identity, static_cast<const T*>(nullptr),
               leaky_slope, y);
}

template <class T>
void skeleton_conv_backward_data(const SkelConvGeom& g, const Segments& s, const T* gy, const T* act, T act_slope,
                                 const T* w, T* gx) {
  check_skeleton_conv_geometry(g, s);
  if (s.total == 0) return;
  SB_CHECK(gy && w && gx, "[skeleton_conv] backward_data expected gy, w and gx, got a null pointer");
  const int64_t pad = (g.ksize - 1) / 2;
  const RowSource<T> gp{make_padded(0, g.cout(), s, 2 * pad, g.ksize, gy, false, act, act_slope), g.cout(), 2 * pad};
  Readers rd{g.rev_ptr, g.rev_idx};
  if (rd.ptr == nullptr) {
    // A lambda names a thread_local directly (no capture), so workers would see their own copy: the
    // caller's lists are bound to rd's plain pointers first.
    static thread_local std::vector<int32_t> ptr_tls, idx_tls;
    skeleton_conv_reverse_lists(g, &ptr_tls, &idx_tls);
    rd = {ptr_tls.data(), idx_tls.data()};
  }
  const std::vector<Tile>& tiles = conv_tiles(s, pad);
  const int64_t E = g.entities_in;
  for_each_item(static_cast<int64_t>(tiles.size()) * E,
                [&](int64_t it) { backward_data_item(g, s, gp, rd, w, tiles[it / E], it % E, gx); });
}

template <class T>
void skeleton_conv_backward_weight(const SkelConvGeom& g, const Segments& s, const T* x, const T* gy, const T* act,
                                   T act_slope, T* gw, T* gb) {
  check_skeleton_conv_geometry(g, s);
  SB_CHECK(gw != nullptr, "[skeleton_conv] backward_weight expected gw, got null");
  if (s.total == 0) {
    std::fill(gw, gw + g.cout() * g.cin() * g.ksize, T(0));
    if (gb) std::fill(gb, gb + g.cout(), T(0));
    return;
  }
  SB_CHECK(x && gy, "[skeleton_conv] backward_weight expected x and gy, got a null pointer");
  gy = masked_gradient(g.cout() * s.total, gy, act, act_slope);
  const int64_t pad = (g.ksize - 1) / 2;
  const RowSource<T> xp{make_padded(0, g.cin(), s, pad, g.ksize, x, true), g.cin(), pad};
  weight_pass(g, s, xp, gy, false, gw, gb);
}

template <class T>
void skeleton_conv_double_backward(const SkelConvGeom& g, const Segments& s, const T* eps_in, const T* delta,
                                   const T* delta_act, const T* w, const T* u, T leaky_slope, bool accumulate,
                                   const T* gw_scale, T* gw, T* eps_out) {
  check_skeleton_conv_geometry(g, s);
  SB_CHECK(!(accumulate && gw_scale), "[skeleton_conv] double_backward scales gw only when overwriting it");
  SB_CHECK(gw != nullptr, "[skeleton_conv] double_backward expected gw, got null");
  const int64_t nw = g.cout() * g.cin() * g.ksize;
  if (s.total == 0) {
    if (!accumulate) std::fill(gw, gw + nw, gw_scale ? T(0) * *gw_scale : T(0));
    return;
  }
  SB_CHECK(eps_in && delta, "[skeleton_conv] double_backward expected eps_in and delta, got a null pointer");
  SB_CHECK(!eps_out || (w && u), "[skeleton_conv] double_backward expected w and u when eps_out is requested");
  delta = masked_gradient(g.cout() * s.total, delta, delta_act, leaky_slope);
  const int64_t pad = (g.ksize - 1) / 2;
  // One padded copy of eps_in serves both the weight-gradient and the eps_out convolution.
  const RowSource<T> ep{make_padded(0, g.cin(), s, pad, g.ksize, eps_in, true), g.cin(), pad};
  weight_pass(g, s, ep, delta, accumulate, gw, static_cast<T*>(nullptr));
  if (gw_scale) {
    // One product per entry after the sums, as mul(gw, scale) would round it (the outside zeros included).
    const T sc = *gw_scale;
    for_each_block(nw, [=](int64_t i0, int64_t i1) {
#pragma omp simd
      for (int64_t i = i0; i < i1; ++i) gw[i] = gw[i] * sc;
    });
  }
  if (eps_out)
    forward_pass(g, s, ep, w, static_cast<const T*>(nullptr), Epilogue::LeakyDerivative, u, leaky_slope, eps_out);
}

SB_INSTANTIATE_CPU_KERNELS(SB_SKELETON_CONV_KERNELS)

}  // namespace sb::kern::SB_ISA_NS
