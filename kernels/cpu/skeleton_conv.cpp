// CPU kernels of the skeleton convolution (contract in kernels/skeleton_conv.h; SPEC §3-4, §7):
// forward with fused bias + leaky_relu, data gradient, weight/bias gradient, the gradient-penalty double
// backward of one layer, and the penalty seed. Checked by tests/kernels/test_skeleton_conv.cpp against
// dense naive loops (float64 and float32, ragged segments down to L = 3, thread-count determinism) and
// timed by bench/bench_skeleton_conv.cpp (numbers in docs/performance.md).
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
// - Determinism: work items are (segment time tile x entity) and write disjoint outputs; every sum over
//   time (weight and bias gradients, penalty) belongs to one item and runs in a fixed lane/tile order whose
//   boundaries depend only on the problem size. No reductions or atomics, so 1, 2 or 3 threads agree
//   bit for bit (dynamic scheduling only changes who computes an item, never how).
#include "kernels/skeleton_conv.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "kernels/check.h"
#include "kernels/parallel.h"

namespace sb::kern {
namespace {

constexpr int64_t kLanes = 16;    // frames per vector chunk; a multiple of every SIMD width in use
constexpr int64_t kTile = 64;     // target frames per time tile (a multiple of kLanes)
constexpr int64_t kRowBlock = 16; // output rows accumulated together per pass over the inputs

int64_t round_up(int64_t n, int64_t m) { return (n + m - 1) / m * m; }

// Frames per tile: at least 2*pad + 2 so the first and last tile of a segment cover every frame whose
// reflect-adjoint gather needs pad-region values (see backward_data_item).
int64_t tile_frames(int64_t pad) { return std::max(kTile, round_up(2 * pad + 2, kLanes)); }

// Per-thread scratch, grown on demand and kept, so a steady training loop allocates nothing.
template <class T>
T* scratch(int slot, size_t n) {
  static thread_local std::vector<T> bufs[4];
  std::vector<T>& b = bufs[slot];
  if (b.size() < n) b.resize(n);
  return b.data();
}

// Items run independently and write disjoint outputs; dynamic scheduling balances uneven entity blocks
// without affecting any value.
template <class F>
void for_each_item(int64_t n, F&& f) {
#ifdef _OPENMP
  if (n > 1 && max_threads() > 1) {
#pragma omp parallel for schedule(dynamic, 1)
    for (int64_t i = 0; i < n; ++i) f(i);
    return;
  }
#endif
  for (int64_t i = 0; i < n; ++i) f(i);
}

// ---- validation -------------------------------------------------------------------------------------

void check_geometry(const SkelConvGeom& g, const Segments& s) {
  SB_CHECK(g.entities_out >= 1 && g.entities_in >= 1, "[skeleton_conv] expected at least one entity, got {} out, {} in",
           g.entities_out, g.entities_in);
  SB_CHECK(g.cout_per >= 1 && g.cin_per >= 1, "[skeleton_conv] expected channels per entity >= 1, got {} out, {} in",
           g.cout_per, g.cin_per);
  SB_CHECK(g.ksize >= 1 && g.ksize % 2 == 1, "[skeleton_conv] expected an odd ksize >= 1, got {}", g.ksize);
  SB_CHECK(g.nbr_ptr != nullptr && g.nbr_idx != nullptr, "[skeleton_conv] expected neighbour lists, got null");
  SB_CHECK(g.nbr_ptr[0] == 0, "[skeleton_conv] expected nbr_ptr[0] = 0, got {}", g.nbr_ptr[0]);
  for (int64_t e = 0; e < g.entities_out; ++e) {
    const int32_t b = g.nbr_ptr[e], end = g.nbr_ptr[e + 1];
    SB_CHECK(end >= b, "[skeleton_conv] expected non-decreasing nbr_ptr, got {} then {} at entity {}", b, end, e);
    for (int32_t n = b; n < end; ++n) {
      const int32_t j = g.nbr_idx[n];
      SB_CHECK(j >= 0 && j < g.entities_in, "[skeleton_conv] expected neighbour ids in [0, {}), got {} for entity {}",
               g.entities_in, j, e);
      SB_CHECK(n == b || j > g.nbr_idx[n - 1],
               "[skeleton_conv] expected ascending neighbour ids, got {} after {} for entity {}", j, g.nbr_idx[n - 1], e);
    }
  }
  SB_CHECK(s.count >= 0, "[skeleton_conv] expected a segment count >= 0, got {}", s.count);
  if (s.count == 0) return;
  SB_CHECK(s.len != nullptr && s.start != nullptr, "[skeleton_conv] expected segment lengths and starts, got null");
  const int64_t pad = (g.ksize - 1) / 2;
  int64_t at = 0;
  for (int64_t k = 0; k < s.count; ++k) {
    SB_CHECK(s.len[k] >= pad + 1,
             "[skeleton_conv] expected segments of at least {} frames for ksize {} (reflect padding), got {} frames "
             "in segment {}",
             pad + 1, g.ksize, s.len[k], k);
    SB_CHECK(s.start[k] == at, "[skeleton_conv] expected segment {} to start at {}, got {}", k, at, s.start[k]);
    at += s.len[k];
  }
  SB_CHECK(s.total == at, "[skeleton_conv] expected segments.total = {} (sum of lengths), got {}", at, s.total);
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

// dst = reflect-pad(src) (reflect = true: x[-m] = x[m], x[L-1+m] = x[L-1-m]) or zero-pad, per row.
template <class T>
T* make_padded(int slot, int64_t C, const Segments& s, int64_t pad, int64_t ksize, const T* src, bool reflect) {
  const int64_t n = padded_size(C, s, pad);
  T* dst = scratch<T>(slot, static_cast<size_t>(n + slack(ksize)));
  std::fill(dst + n, dst + n + slack(ksize), T(0));
  parallel_for(s.count * C, [&](int64_t kc) {
    const int64_t k = kc / C, c = kc % C, L = s.len[k];
    const T* x = src + C * s.start[k] + c * L;
    T* d = dst + padded_row(C, s, pad, k, c);
    std::memcpy(d + pad, x, static_cast<size_t>(L) * sizeof(T));
    for (int64_t m = 1; m <= pad; ++m) {
      d[pad - m] = reflect ? x[m] : T(0);
      d[pad + L - 1 + m] = reflect ? x[L - 1 - m] : T(0);
    }
  }, 64);
  return dst;
}

// ---- time tiles ---------------------------------------------------------------------------------------

struct Tile {
  int64_t seg, t0, len;
};

// Splits every segment into ceil(L / tile) tiles of near-equal length (a function of L only).
const std::vector<Tile>& make_tiles(const Segments& s, int64_t tile) {
  static thread_local std::vector<Tile> tiles;
  tiles.clear();
  for (int64_t k = 0; k < s.count; ++k) {
    const int64_t L = s.len[k], nt = (L + tile - 1) / tile, base = L / nt, extra = L % nt;
    int64_t t0 = 0;
    for (int64_t i = 0; i < nt; ++i) {
      const int64_t len = base + (i < extra ? 1 : 0);
      tiles.push_back({k, t0, len});
      t0 += len;
    }
  }
  return tiles;
}

// ---- inner loops -----------------------------------------------------------------------------------

// acc[t] += sum_m w[m * ws] * src[t + m] for t < n (n a multiple of kLanes), taps m ascending: the same
// rounding as the naive tap loop, with lanes independent so the loop vectorises.
template <class T>
inline void accumulate_taps(T* __restrict acc, const T* __restrict src, const T* w, int64_t ws, int64_t ksize,
                            int64_t n) {
  if (ksize == 5) {
    const T w0 = w[0], w1 = w[ws], w2 = w[2 * ws], w3 = w[3 * ws], w4 = w[4 * ws];
    for (int64_t c = 0; c < n; c += kLanes) {
      T* __restrict a = acc + c;
      const T* __restrict x = src + c;
#pragma omp simd
      for (int64_t l = 0; l < kLanes; ++l)
        a[l] = a[l] + w0 * x[l] + w1 * x[l + 1] + w2 * x[l + 2] + w3 * x[l + 3] + w4 * x[l + 4];
    }
    return;
  }
  for (int64_t m = 0; m < ksize; ++m) {
    const T wm = w[m * ws];
    for (int64_t c = 0; c < n; c += kLanes) {
      T* __restrict a = acc + c;
      const T* __restrict x = src + c + m;
#pragma omp simd
      for (int64_t l = 0; l < kLanes; ++l) a[l] = a[l] + wm * x[l];
    }
  }
}

// ksize = 1, four input channels at once: acc += w0 x0 + w1 x1 + w2 x2 + w3 x3, left to right, which
// rounds exactly like four single-channel passes but reads and writes acc once.
template <class T>
inline void accumulate_4ch(T* __restrict acc, const T* __restrict x0, const T* __restrict x1, const T* __restrict x2,
                           const T* __restrict x3, T w0, T w1, T w2, T w3, int64_t n) {
  for (int64_t c = 0; c < n; c += kLanes) {
#pragma omp simd
    for (int64_t l = 0; l < kLanes; ++l)
      acc[c + l] = acc[c + l] + w0 * x0[c + l] + w1 * x1[c + l] + w2 * x2[c + l] + w3 * x3[c + l];
  }
}

// Shared state of one conv-like pass: out rows (r) accumulate sum over source channels (c) and taps of
// coefficient(r, c, m) * src_c[t + m].
template <class T>
struct RowSource {
  const T* base;      // padded source buffer
  int64_t C;          // channels of the source buffer
  int64_t pad;        // its padding per side
};

// acc (nr rows of stride lda, width n) += contributions of source channel list `chans` (count nc),
// coefficients at w + r*wr + chans[i]*wc + m*ws, reading source frames from padded index q0.
template <class T>
void accumulate_block(T* acc, int64_t lda, int64_t nr, int64_t n, const RowSource<T>& src, const Segments& s,
                      int64_t seg, int64_t q0, const int32_t* chans, int64_t nc, const T* w, int64_t wr, int64_t wc,
                      int64_t ws, int64_t ksize) {
  int64_t i = 0;
  if (ksize == 1) {
    for (; i + 4 <= nc; i += 4) {
      const T* x0 = src.base + padded_row(src.C, s, src.pad, seg, chans[i]) + q0;
      const T* x1 = src.base + padded_row(src.C, s, src.pad, seg, chans[i + 1]) + q0;
      const T* x2 = src.base + padded_row(src.C, s, src.pad, seg, chans[i + 2]) + q0;
      const T* x3 = src.base + padded_row(src.C, s, src.pad, seg, chans[i + 3]) + q0;
      for (int64_t r = 0; r < nr; ++r) {
        const T* wp = w + r * wr;
        accumulate_4ch(acc + r * lda, x0, x1, x2, x3, wp[chans[i] * wc], wp[chans[i + 1] * wc],
                       wp[chans[i + 2] * wc], wp[chans[i + 3] * wc], n);
      }
    }
  }
  for (; i < nc; ++i) {
    const T* x = src.base + padded_row(src.C, s, src.pad, seg, chans[i]) + q0;
    for (int64_t r = 0; r < nr; ++r) accumulate_taps(acc + r * lda, x, w + r * wr + chans[i] * wc, ws, ksize, n);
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
    for (int64_t r = 0; r < nr; ++r) std::fill(acc + r * n, acc + (r + 1) * n, b ? b[o0 + r] : T(0));
    // padded index t0 + m reads x[t0 + m - pad]: tap m of output frame t0.
    accumulate_block(acc, n, nr, n, xp, s, tl.seg, tl.t0, chans, nc, w + o0 * Cin * K, Cin * K, K, 1, K);
    for (int64_t r = 0; r < nr; ++r) {
      const int64_t off = Cout * s.start[tl.seg] + (o0 + r) * L + tl.t0;
      const T* a = acc + r * n;
      T* out = y + off;
      if (ep == Epilogue::Identity) {
        std::memcpy(out, a, static_cast<size_t>(tl.len) * sizeof(T));
      } else if (ep == Epilogue::Leaky) {
        for (int64_t t = 0; t < tl.len; ++t) out[t] = a[t] > T(0) ? a[t] : slope * a[t];
      } else {
        const T* uu = u + off;
        for (int64_t t = 0; t < tl.len; ++t) out[t] = uu[t] > T(0) ? a[t] : slope * a[t];
      }
    }
  }
}

template <class T>
void forward_pass(const SkelConvGeom& g, const Segments& s, const RowSource<T>& xp, const T* w, const T* b,
                  Epilogue ep, const T* u, T slope, T* y) {
  const std::vector<Tile>& tiles = make_tiles(s, tile_frames(xp.pad));
  const int64_t E = g.entities_out;
  for_each_item(static_cast<int64_t>(tiles.size()) * E, [&](int64_t it) {
    forward_item(g, s, xp, w, b, tiles[it / E], it % E, ep, u, slope, y);
  });
}

// ---- data gradient -----------------------------------------------------------------------------------

// Transposed neighbour lists: the output entities that read input entity j (ascending).
struct Readers {
  std::vector<int32_t> ptr, idx, fill;  // fill: insertion cursors while building
};

void make_readers(const SkelConvGeom& g, Readers* rd) {
  rd->ptr.assign(static_cast<size_t>(g.entities_in + 1), 0);
  for (int32_t q = 0; q < g.nbr_ptr[g.entities_out]; ++q) ++rd->ptr[g.nbr_idx[q] + 1];
  for (int64_t j = 0; j < g.entities_in; ++j) rd->ptr[j + 1] += rd->ptr[j];
  rd->idx.resize(static_cast<size_t>(rd->ptr[g.entities_in]));
  rd->fill.assign(rd->ptr.begin(), rd->ptr.end() - 1);
  for (int64_t e = 0; e < g.entities_out; ++e)  // e ascending, so each reader list comes out ascending
    for (int32_t q = g.nbr_ptr[e]; q < g.nbr_ptr[e + 1]; ++q)
      rd->idx[rd->fill[g.nbr_idx[q]]++] = static_cast<int32_t>(e);
}

// One item: input entity j on one tile [t0, t0 + len) of segment k. With z = W^T (*) gy on the padded
// frame grid (z[q] = sum_o sum_m w[o,i,m] gy[o, q - m]), gx[s] = z[s + pad] plus the mirrored pad frames
// z[pad - s] (1 <= s <= pad) and z[2L - 2 - s + pad] (L-1-pad <= s <= L-2). z is computed on
// [lo, hi): the tile's own frames, extended to the segment's pad region at its first and last tile; the
// tile length >= pad + 1 guarantees no other tile needs pad-region values.
template <class T>
void backward_data_item(const SkelConvGeom& g, const Segments& s, const RowSource<T>& gp, const Readers& rd,
                        const T* w, const Tile& tl, int64_t j, T* gx) {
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
      for (int64_t t = tl.t0; t < tl.t0 + tl.len; ++t) {
        T v = z[t + pad];
        if (t >= 1 && t <= pad) v += z[pad - t];
        if (t >= L - 1 - pad && t <= L - 2) v += z[2 * L - 2 - t + pad];
        out[t] = v;
      }
    }
  }
}

// ---- weight gradient ------------------------------------------------------------------------------

// part[m][l] += sum over frames t = l (mod kLanes) of gy[t] * xpad[t + m], for all frames of one segment.
// Lanes are fixed by the frame index, so the sum order depends only on the segment length.
template <class T>
inline void dot_taps(T* __restrict part, const T* __restrict gy, const T* __restrict x, int64_t L, int64_t ksize) {
  const int64_t full = L / kLanes * kLanes;
  if (ksize == 5) {
    T* __restrict p0 = part;
    T* __restrict p1 = part + kLanes;
    T* __restrict p2 = part + 2 * kLanes;
    T* __restrict p3 = part + 3 * kLanes;
    T* __restrict p4 = part + 4 * kLanes;
    for (int64_t c = 0; c < full; c += kLanes) {
      const T* __restrict gg = gy + c;
      const T* __restrict xx = x + c;
#pragma omp simd
      for (int64_t l = 0; l < kLanes; ++l) {
        const T gv = gg[l];
        p0[l] = p0[l] + gv * xx[l];
        p1[l] = p1[l] + gv * xx[l + 1];
        p2[l] = p2[l] + gv * xx[l + 2];
        p3[l] = p3[l] + gv * xx[l + 3];
        p4[l] = p4[l] + gv * xx[l + 4];
      }
    }
  } else {
    for (int64_t m = 0; m < ksize; ++m) {
      T* __restrict p = part + m * kLanes;
      for (int64_t c = 0; c < full; c += kLanes) {
#pragma omp simd
        for (int64_t l = 0; l < kLanes; ++l) p[l] = p[l] + gy[c + l] * x[c + l + m];
      }
    }
  }
  for (int64_t m = 0; m < ksize; ++m)
    for (int64_t l = 0; l < L - full; ++l) part[m * kLanes + l] += gy[full + l] * x[full + l + m];
}

template <class T>
T sum_lanes(const T* p) {
  T v = p[0];
  for (int64_t l = 1; l < kLanes; ++l) v += p[l];
  return v;
}

// One item: all weight-gradient entries of output entity e (and its bias entries), summed over every
// segment and frame in a fixed order. accumulate: gw += (double backward), else gw = with exact zeros
// written outside the mask.
template <class T>
void backward_weight_item(const SkelConvGeom& g, const Segments& s, const RowSource<T>& xp, const T* gy, int64_t e,
                          bool accumulate, T* gw, T* gb) {
  int64_t nc = 0;
  const int32_t* chans = neighbour_channels(g, e, &nc);
  const int64_t K = g.ksize, Cin = g.cin(), Cout = g.cout();
  T* part = scratch<T>(1, static_cast<size_t>(K * kLanes));
  for (int64_t r = 0; r < g.cout_per; ++r) {
    const int64_t o = e * g.cout_per + r;
    T* grow = gw + o * Cin * K;
    if (!accumulate) std::fill(grow, grow + Cin * K, T(0));
    for (int64_t i = 0; i < nc; ++i) {
      std::fill(part, part + K * kLanes, T(0));
      for (int64_t k = 0; k < s.count; ++k) {
        const int64_t L = s.len[k];
        dot_taps(part, gy + Cout * s.start[k] + o * L, xp.base + padded_row(Cin, s, xp.pad, k, chans[i]), L, K);
      }
      T* dst = grow + chans[i] * K;
      for (int64_t m = 0; m < K; ++m) dst[m] = accumulate ? dst[m] + sum_lanes(part + m * kLanes) : sum_lanes(part + m * kLanes);
    }
    if (gb) {
      std::fill(part, part + kLanes, T(0));
      for (int64_t k = 0; k < s.count; ++k) {
        const int64_t L = s.len[k], full = L / kLanes * kLanes;
        const T* row = gy + Cout * s.start[k] + o * L;
        for (int64_t c = 0; c < full; c += kLanes)
          for (int64_t l = 0; l < kLanes; ++l) part[l] += row[c + l];
        for (int64_t l = 0; l < L - full; ++l) part[l] += row[full + l];
      }
      gb[o] = sum_lanes(part);
    }
  }
}

template <class T>
void weight_pass(const SkelConvGeom& g, const Segments& s, const RowSource<T>& xp, const T* gy, bool accumulate, T* gw,
                 T* gb) {
  for_each_item(g.entities_out, [&](int64_t e) { backward_weight_item(g, s, xp, gy, e, accumulate, gw, gb); });
}

}  // namespace

// ---- public kernels ------------------------------------------------------------------------------------

template <class T>
void skeleton_conv_forward(const SkelConvGeom& g, const Segments& s, const T* x, const T* w, const T* b, T* y,
                           bool apply_act, T leaky_slope) {
  check_geometry(g, s);
  if (s.total == 0) return;
  SB_CHECK(x && w && y, "[skeleton_conv] forward expected x, w and y, got a null pointer");
  const int64_t pad = (g.ksize - 1) / 2;
  const RowSource<T> xp{make_padded(0, g.cin(), s, pad, g.ksize, x, true), g.cin(), pad};
  forward_pass(g, s, xp, w, b, apply_act ? Epilogue::Leaky : Epilogue::Identity, static_cast<const T*>(nullptr),
               leaky_slope, y);
}

template <class T>
void skeleton_conv_backward_data(const SkelConvGeom& g, const Segments& s, const T* gy, const T* w, T* gx) {
  check_geometry(g, s);
  if (s.total == 0) return;
  SB_CHECK(gy && w && gx, "[skeleton_conv] backward_data expected gy, w and gx, got a null pointer");
  const int64_t pad = (g.ksize - 1) / 2;
  const RowSource<T> gp{make_padded(0, g.cout(), s, 2 * pad, g.ksize, gy, false), g.cout(), 2 * pad};
  static thread_local Readers readers_tls;
  make_readers(g, &readers_tls);
  // A lambda names a thread_local directly (no capture), so workers would see their own copy: bind a
  // reference to the caller's instance first.
  const Readers& rd = readers_tls;
  const std::vector<Tile>& tiles = make_tiles(s, tile_frames(pad));
  const int64_t E = g.entities_in;
  for_each_item(static_cast<int64_t>(tiles.size()) * E, [&](int64_t it) {
    backward_data_item(g, s, gp, rd, w, tiles[it / E], it % E, gx);
  });
}

template <class T>
void skeleton_conv_backward_weight(const SkelConvGeom& g, const Segments& s, const T* x, const T* gy, T* gw, T* gb) {
  check_geometry(g, s);
  SB_CHECK(gw != nullptr, "[skeleton_conv] backward_weight expected gw, got null");
  if (s.total == 0) {
    std::fill(gw, gw + g.cout() * g.cin() * g.ksize, T(0));
    if (gb) std::fill(gb, gb + g.cout(), T(0));
    return;
  }
  SB_CHECK(x && gy, "[skeleton_conv] backward_weight expected x and gy, got a null pointer");
  const int64_t pad = (g.ksize - 1) / 2;
  const RowSource<T> xp{make_padded(0, g.cin(), s, pad, g.ksize, x, true), g.cin(), pad};
  weight_pass(g, s, xp, gy, false, gw, gb);
}

template <class T>
void skeleton_conv_double_backward(const SkelConvGeom& g, const Segments& s, const T* eps_in, const T* delta,
                                   const T* w, const T* u, T leaky_slope, T* gw, T* eps_out) {
  check_geometry(g, s);
  if (s.total == 0) return;
  SB_CHECK(eps_in && delta && gw, "[skeleton_conv] double_backward expected eps_in, delta and gw, got a null pointer");
  SB_CHECK(!eps_out || (w && u), "[skeleton_conv] double_backward expected w and u when eps_out is requested");
  const int64_t pad = (g.ksize - 1) / 2;
  // One padded copy of eps_in serves both the weight-gradient and the eps_out convolution.
  const RowSource<T> ep{make_padded(0, g.cin(), s, pad, g.ksize, eps_in, true), g.cin(), pad};
  weight_pass(g, s, ep, delta, true, gw, static_cast<T*>(nullptr));
  if (eps_out) forward_pass(g, s, ep, w, static_cast<const T*>(nullptr), Epilogue::LeakyDerivative, u, leaky_slope, eps_out);
}

template <class T>
void gradient_penalty_seed(int64_t C, const Segments& s, const T* g, const T* coef, T* penalty, T* seed) {
  SB_CHECK(C >= 1, "[skeleton_conv] gradient_penalty_seed expected C >= 1, got {}", C);
  SB_CHECK(s.count >= 0 && (s.count == 0 || (s.len && s.start)),
           "[skeleton_conv] gradient_penalty_seed expected segment lengths and starts");
  for (int64_t k = 0; k < s.count; ++k)
    SB_CHECK(s.len[k] >= 1, "[skeleton_conv] gradient_penalty_seed expected non-empty segments, got {} frames in segment {}",
             s.len[k], k);
  if (s.count == 0) return;
  SB_CHECK(g != nullptr, "[skeleton_conv] gradient_penalty_seed expected g, got null");
  SB_CHECK(!seed || coef, "[skeleton_conv] gradient_penalty_seed expected coef when seed is requested");
  const std::vector<Tile>& tiles = make_tiles(s, kTile);
  const int64_t nt = static_cast<int64_t>(tiles.size());
  T* partial = scratch<T>(2, static_cast<size_t>(nt));
  for_each_item(nt, [&](int64_t it) {
    const Tile& tl = tiles[it];
    const int64_t L = s.len[tl.seg];
    const T* gs = g + C * s.start[tl.seg] + tl.t0;
    T* nrm = scratch<T>(3, static_cast<size_t>(kTile));
    std::fill(nrm, nrm + tl.len, T(0));
    for (int64_t c = 0; c < C; ++c) {  // channels ascending, as a naive norm would
      const T* row = gs + c * L;
#pragma omp simd
      for (int64_t t = 0; t < tl.len; ++t) nrm[t] = nrm[t] + row[t] * row[t];
    }
    T sum = 0;
    for (int64_t t = 0; t < tl.len; ++t) {
      nrm[t] = std::sqrt(nrm[t]);
      sum += (nrm[t] - T(1)) * (nrm[t] - T(1));
    }
    partial[it] = sum;
    if (!seed) return;
    // Scale per frame, 0 where the norm is 0 (the gradient of ||.|| at 0 is taken as 0).
    const T c2 = coef[tl.seg] * (T(2) / static_cast<T>(L));
    for (int64_t t = 0; t < tl.len; ++t) nrm[t] = nrm[t] > T(0) ? c2 * (nrm[t] - T(1)) / nrm[t] : T(0);
    T* out = seed + C * s.start[tl.seg] + tl.t0;
    for (int64_t c = 0; c < C; ++c) {
      const T* row = gs + c * L;
      T* o = out + c * L;
#pragma omp simd
      for (int64_t t = 0; t < tl.len; ++t) o[t] = nrm[t] * row[t];
    }
  });
  if (!penalty) return;
  // Tile partials in tile order: tiles depend only on the lengths.
  for (int64_t it = 0; it < nt;) {
    const int64_t k = tiles[it].seg;
    T sum = 0;
    for (; it < nt && tiles[it].seg == k; ++it) sum += partial[it];
    penalty[k] = sum / static_cast<T>(s.len[k]);
  }
}

#define SB_INSTANTIATE_SKELETON_CONV(T)                                                                          \
  template void skeleton_conv_forward<T>(const SkelConvGeom&, const Segments&, const T*, const T*, const T*, T*, \
                                         bool, T);                                                               \
  template void skeleton_conv_backward_data<T>(const SkelConvGeom&, const Segments&, const T*, const T*, T*);    \
  template void skeleton_conv_backward_weight<T>(const SkelConvGeom&, const Segments&, const T*, const T*, T*,   \
                                                 T*);                                                            \
  template void skeleton_conv_double_backward<T>(const SkelConvGeom&, const Segments&, const T*, const T*,       \
                                                 const T*, const T*, T, T*, T*);                                 \
  template void gradient_penalty_seed<T>(int64_t, const Segments&, const T*, const T*, T*, T*);

SB_INSTANTIATE_SKELETON_CONV(float)
SB_INSTANTIATE_SKELETON_CONV(double)
#undef SB_INSTANTIATE_SKELETON_CONV

}  // namespace sb::kern
