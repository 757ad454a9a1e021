// CUDA kernels of the skeleton convolution (gpu:: twins declared in kernels/skeleton_conv.h; CPU reference in
// kernels/skeleton_conv.h, kernels/cpu/skeleton_conv.cpp): forward with fused bias + leaky_relu, data
// gradient with the reflect-pad adjoint folded in, weight/bias gradient, the gradient-penalty double
// backward of one layer (the penalty seed is kernels/cuda/gradient_penalty.cu). Checked against the CPU kernels by
// tests/parity/parity_table.cpp (tag [cuda]: float64 1e-12, float32 1e-5 relative, exact zeros
// outside the mask, repeat-bit determinism); timed by bench/.
//
// Design.
// - Tap counts 5 and 1 (the networks' convs, FiLM's linear stacks): the register-tiled bodies of
//   kernels/skeleton_conv_tiles.h (R channels x 4 frames per thread for the forward and the data gradient,
//   3 x 3 channel pairs per warp for the weight gradient), mapped here by fwd_tile_kernel, bwd_tile_kernel
//   and weight_tile_kernel; their host twins are tests/kernels/test_skeleton_conv_tiles.cpp. Other tap
//   counts use the per-value kernels below.
// - forward and backward_data (per value): every kernel body is a __host__ __device__ function of
//   its (block, thread) indices, so its index logic can run on a host. One thread per (R output channels
//   o0 .. o0 + R - 1 of one entity, frame), R = 4 or 2 where the channels per entity allow (each input
//   value loaded once for the R rows), else 1; blockIdx.y is the row group, so a block stages the masked
//   weights of its rows (neighbours ascending, channels, taps) in shared memory and every read of them is
//   a broadcast. Each output is accumulated in the CPU's order: bias, neighbours ascending, channels
//   ascending, taps ascending, whatever R is. The epilogue is identity, leaky_relu, or phi'(u) (double
//   backward). The data gradient is a gather, one thread per (input channels i0 .. i0 + R - 1 of one
//   entity, frame s), R as in the forward, staging the weights of its columns over the output entities
//   that read the entity (d_rev_ptr/d_rev_idx, ascending):
//   gx[i,s] = z(s) + z(-s) (1 <= s <= pad) + z(2L-2-s) (L-1-pad <= s <= L-2), with
//   z(q) = sum_{o reads entity(i)} sum_m w[o,i,m] gy[o, q+pad-m] on the padded frame grid, i.e. the
//   padded positions whose reflect source is s (the CPU's order: readers, channels, flipped taps).
// - The adjoints read gy through the forward's leaky derivative when given `act` (one rounding, as the
//   composite product), so a layer's backward needs no mask or product kernels.
// - backward_weight (per pair): one warp per masked pair (o, i) (units enumerate nbr_idx entries x cout_per x
//   cin_per), its 32 lanes each summing frames lane, lane + 32, ... of every segment in order, then a
//   fixed shuffle tree, for taps in groups of up to 5; extra units compute gb. (A block per pair with a
//   128-wide shared-memory tree spent most of its time in barriers: a pair sums only a few hundred frames.)
//   The blocks after the units write the exact zeros outside the mask, in the same launch. No atomics:
//   each gw/gb entry has exactly one writer and a fixed summation order, so a call repeats its bits.
// - double_backward: the weight kernel (no gb) accumulating, or overwriting with its zero blocks and the
//   optional scale read on the device (one product per entry at the store), then the forward kernel
//   without bias and with the phi'(u) epilogue for eps_out.
// Host-side checks: the CPU kernels' check_skeleton_conv_geometry (host arrays) plus the device copies.
#include <cuda_runtime.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/skeleton_conv.h"
#include "kernels/skeleton_conv_tiles.h"

namespace sb::kern::gpu {
namespace {

#define SC_HD __host__ __device__ inline
#ifdef __CUDA_ARCH__
#define SC_UNROLL _Pragma("unroll")
#else
#define SC_UNROLL
#endif

constexpr int kConvThreads = 128;  // frames per block of the forward and data-gradient kernels
constexpr int kWThreads = 128;     // threads of a weight/bias-gradient block (whole warps)
constexpr int kWarp = 32;          // lanes of one weight/bias-gradient unit
constexpr int kTapGroup = 5;       // taps per weight-gradient pass for a generic ksize
constexpr int64_t kMaxGridY = 65535;
constexpr size_t kMaxStageBytes = 48 * 1024;  // staged weights above this are read from global memory

// ---- host/device helpers (segment_of and reflect_index are common.cuh's) ---------------------------

// The output entity of nbr_idx entry n (0 <= n < nbr_ptr[eo]): the last e with nbr_ptr[e] <= n, which
// skips entities with empty lists.
SC_HD int64_t entity_of_entry(const int32_t* nbr_ptr, int64_t eo, int64_t n) {
  int64_t lo = 0, hi = eo - 1;
  while (lo < hi) {
    const int64_t mid = (lo + hi + 1) / 2;
    if (nbr_ptr[mid] <= n)
      lo = mid;
    else
      hi = mid - 1;
  }
  return lo;
}

// Whether input entity j is in output entity e's (ascending) neighbour list.
SC_HD bool is_neighbour(const int32_t* nbr_ptr, const int32_t* nbr_idx, int64_t e, int64_t j) {
  int64_t lo = nbr_ptr[e], hi = static_cast<int64_t>(nbr_ptr[e + 1]) - 1;
  while (lo <= hi) {
    const int64_t mid = (lo + hi) / 2;
    const int64_t v = nbr_idx[mid];
    if (v == j) return true;
    if (v < j)
      lo = mid + 1;
    else
      hi = mid - 1;
  }
  return false;
}

// ---- kernel arguments ---------------------------------------------------------------------------------

// The geometry as the kernels read it (device lists).
struct Geo {
  int64_t eo, ei, cpo, cpi, K, pad, cout, cin;
  const int32_t* nbr_ptr;
  const int32_t* nbr_idx;
  const int32_t* rev_ptr;
  const int32_t* rev_idx;
};

// The device segment table (common.cuh).
using Seg = SegArgs;

enum Epi : int { kIdentity = 0, kLeaky = 1, kLeakyDerivative = 2 };

// Forward-like passes (forward, eps_out of the double backward) and the data gradient.
template <class T>
struct ConvArgs {
  Geo g;
  Seg s;
  const T* src;  // x (forward) or gy (data gradient)
  const T* w;
  const T* b;  // bias or null (forward only)
  const T* u;  // saved pre-activation (kLeakyDerivative only)
  T* dst;      // y or gx
  int epi;
  T slope;
  int64_t rows;   // output rows: Cout (forward) or Cin (data gradient)
  int64_t stage;  // weights staged per row in shared memory (0: read from global memory)
  const T* act;   // data gradient: gy is read as gy (.) phi'(act) when non-null (kernels/skeleton_conv.h)
  T act_slope;
  int64_t chain;  // (neighbour or reader, channel) pairs of the longest row's sum
};

template <class T>
struct WeightArgs {
  Geo g;
  Seg s;
  const T* x;
  const T* gy;
  T* gw;
  T* gb;  // null: no bias blocks
  bool accumulate;
  int64_t npairs;  // masked (o, i) pairs = nbr_ptr[eo] * cpo * cpi
  int64_t nunits;  // npairs + (gb ? Cout : 0)
  const T* act;    // gy is read as gy (.) phi'(act) when non-null
  T act_slope;
  int64_t unit_blocks;  // blocks of the pair/bias units; the blocks after them write the zeros outside the mask
  const T* scale;       // overwrite only, or null: gw = G (.) *scale, the zeros outside the mask 0 (.) *scale
};

// ---- forward --------------------------------------------------------------------------------------------

// Output (o, frame f): acc = bias; acc += w * x over neighbours ascending, channels ascending, taps
// ascending; then the epilogue. sw: the staged row (tiles::tile_fwd_stage) or null to read w directly.
template <class T, int KS>
SC_HD void fwd_point(const ConvArgs<T>& a, int64_t o, int64_t f, const T* sw) {
  const Geo& g = a.g;
  const int64_t k = segment_of(a.s.start, a.s.count, f), st = a.s.start[k], L = a.s.len[k], t = f - st;
  const int64_t K = KS > 0 ? KS : g.K, per = g.cpi * K;
  int64_t src[KS > 0 ? KS : 1];  // reflected source frame of each tap
  if constexpr (KS > 0) {
    SC_UNROLL
    for (int m = 0; m < KS; ++m) src[m] = reflect_index(t + m - g.pad, L);
  }
  const int64_t e = o / g.cpo, n0 = g.nbr_ptr[e], n1 = g.nbr_ptr[e + 1];
  const T* xs = a.src + g.cin * st;
  T acc = a.b ? a.b[o] : T(0);
  for (int64_t n = n0; n < n1; ++n) {
    const int64_t j = g.nbr_idx[n];
    const T* wn = sw ? sw + (n - n0) * per : a.w + o * g.cin * K + j * per;
    for (int64_t c = 0; c < g.cpi; ++c) {
      const T* xr = xs + (j * g.cpi + c) * L;
      const T* wc = wn + c * K;
      if constexpr (KS > 0) {
        SC_UNROLL
        for (int m = 0; m < KS; ++m) acc = acc + wc[m] * xr[src[m]];
      } else {
        for (int64_t m = 0; m < K; ++m) acc = acc + wc[m] * xr[reflect_index(t + m - g.pad, L)];
      }
    }
  }
  const int64_t out = g.cout * st + o * L + t;
  T v = acc;
  if (a.epi == kLeaky)
    v = acc > T(0) ? acc : a.slope * acc;
  else if (a.epi == kLeakyDerivative)
    v = a.u[out] > T(0) ? acc : a.slope * acc;
  a.dst[out] = v;
}

// R consecutive output rows o0 .. o0 + R - 1 of one entity at frame f (KS > 0): they read the same
// inputs, so each x value is loaded once for all R. Every row still accumulates bias, neighbours
// ascending, channels ascending, taps ascending, so its bits are fwd_point's. sw: R staged rows, `a.stage`
// elements apart, or null.
template <class T, int KS, int R>
SC_HD void fwd_points(const ConvArgs<T>& a, int64_t o0, int64_t f, const T* sw) {
  static_assert(KS > 0, "the multi-row forward takes a fixed tap count");
  const Geo& g = a.g;
  const int64_t k = segment_of(a.s.start, a.s.count, f), st = a.s.start[k], L = a.s.len[k], t = f - st;
  const int64_t per = g.cpi * KS;
  int64_t src[KS];
  SC_UNROLL
  for (int m = 0; m < KS; ++m) src[m] = reflect_index(t + m - g.pad, L);
  const int64_t e = o0 / g.cpo, n0 = g.nbr_ptr[e], n1 = g.nbr_ptr[e + 1];
  const T* xs = a.src + g.cin * st;
  T acc[R];
  SC_UNROLL
  for (int r = 0; r < R; ++r) acc[r] = a.b ? a.b[o0 + r] : T(0);
  for (int64_t n = n0; n < n1; ++n) {
    const int64_t j = g.nbr_idx[n];
    for (int64_t c = 0; c < g.cpi; ++c) {
      const T* xr = xs + (j * g.cpi + c) * L;
      T xv[KS];
      SC_UNROLL
      for (int m = 0; m < KS; ++m) xv[m] = xr[src[m]];
      SC_UNROLL
      for (int r = 0; r < R; ++r) {
        const T* wc = (sw ? sw + r * a.stage + (n - n0) * per : a.w + (o0 + r) * g.cin * KS + j * per) + c * KS;
        SC_UNROLL
        for (int m = 0; m < KS; ++m) acc[r] = acc[r] + wc[m] * xv[m];
      }
    }
  }
  SC_UNROLL
  for (int r = 0; r < R; ++r) {
    const int64_t out = g.cout * st + (o0 + r) * L + t;
    T v = acc[r];
    if (a.epi == kLeaky)
      v = acc[r] > T(0) ? acc[r] : a.slope * acc[r];
    else if (a.epi == kLeakyDerivative)
      v = a.u[out] > T(0) ? acc[r] : a.slope * acc[r];
    a.dst[out] = v;
  }
}

// ---- data gradient ----------------------------------------------------------------------------------

// z(q) = sum over readers e (ascending), their channels o (ascending), m ascending of
// w[o, i, K-1-m] * gy[o, q - pad + m] for 0 <= q - pad + m < L, q a padded position of the segment
// (rows gyk = gy of the segment).
template <class T, int KS>
SC_HD T bwd_z(const ConvArgs<T>& a, int64_t i, const T* gyk, int64_t L, int64_t q, const T* sw) {
  const Geo& g = a.g;
  const int64_t K = KS > 0 ? KS : g.K, j = i / g.cpi, r0 = g.rev_ptr[j], r1 = g.rev_ptr[j + 1];
  const int64_t t0 = q - g.pad;  // frame of tap m = 0
  const bool inside = t0 >= 0 && t0 + K <= L;
  const int64_t rstride = sw ? K : g.cin * K;
  T acc = T(0);
  for (int64_t rl = r0; rl < r1; ++rl) {
    const int64_t e = g.rev_idx[rl];
    const T* we = sw ? sw + (rl - r0) * g.cpo * K : a.w + (e * g.cpo * g.cin + i) * K;
    for (int64_t r = 0; r < g.cpo; ++r) {
      const T* wr = we + r * rstride;
      const T* gr = gyk + (e * g.cpo + r) * L;
      const T* ar = a.act ? a.act + (gr - a.src) : nullptr;
      bool done = false;
      if constexpr (KS > 0) {
        if (inside) {
          SC_UNROLL
          for (int m = 0; m < KS; ++m) acc = acc + wr[KS - 1 - m] * tiles::tile_masked(gr, ar, t0 + m, a.act_slope);
          done = true;
        }
      }
      if (!done)
        for (int64_t m = 0; m < K; ++m)
          if (t0 + m >= 0 && t0 + m < L) acc = acc + wr[K - 1 - m] * tiles::tile_masked(gr, ar, t0 + m, a.act_slope);
    }
  }
  return acc;
}

// gx[i, s] for frame f (segment frame s): the padded positions whose reflect source is s.
template <class T, int KS>
SC_HD void bwd_point(const ConvArgs<T>& a, int64_t i, int64_t f, const T* sw) {
  const Geo& g = a.g;
  const int64_t k = segment_of(a.s.start, a.s.count, f), st = a.s.start[k], L = a.s.len[k], s = f - st;
  const T* gyk = a.src + g.cout * st;
  T v = bwd_z<T, KS>(a, i, gyk, L, s, sw);
  if (s >= 1 && s <= g.pad) v = v + bwd_z<T, KS>(a, i, gyk, L, -s, sw);
  if (s >= L - 1 - g.pad && s <= L - 2) v = v + bwd_z<T, KS>(a, i, gyk, L, 2 * L - 2 - s, sw);
  a.dst[g.cin * st + i * L + s] = v;
}

// bwd_z for R consecutive input rows i0 .. i0 + R - 1 of one entity (KS > 0): the rows have the same
// readers, so each gy value is loaded once for all R; row rr adds its terms in bwd_z's order into z[rr].
template <class T, int KS, int R>
SC_HD void bwd_z_rows(const ConvArgs<T>& a, int64_t i0, const T* gyk, int64_t L, int64_t q, const T* sw, T* z) {
  const Geo& g = a.g;
  const int64_t j = i0 / g.cpi, r0 = g.rev_ptr[j], r1 = g.rev_ptr[j + 1];
  const int64_t t0 = q - g.pad;
  SC_UNROLL
  for (int rr = 0; rr < R; ++rr) z[rr] = T(0);
  bool valid[KS];
  SC_UNROLL
  for (int m = 0; m < KS; ++m) valid[m] = t0 + m >= 0 && t0 + m < L;
  for (int64_t rl = r0; rl < r1; ++rl) {
    const int64_t e = g.rev_idx[rl];
    for (int64_t r = 0; r < g.cpo; ++r) {
      const T* gr = gyk + (e * g.cpo + r) * L;
      const T* ar = a.act ? a.act + (gr - a.src) : nullptr;
      T gv[KS];
      SC_UNROLL
      for (int m = 0; m < KS; ++m) gv[m] = valid[m] ? tiles::tile_masked(gr, ar, t0 + m, a.act_slope) : T(0);
      SC_UNROLL
      for (int rr = 0; rr < R; ++rr) {
        const T* wr = sw ? sw + rr * a.stage + ((rl - r0) * g.cpo + r) * KS
                         : a.w + (e * g.cpo * g.cin + i0 + rr) * KS + r * g.cin * KS;
        SC_UNROLL
        for (int m = 0; m < KS; ++m)
          if (valid[m]) z[rr] = z[rr] + wr[KS - 1 - m] * gv[m];
      }
    }
  }
}

// bwd_point for R rows (KS > 0), the same sums in the same order.
template <class T, int KS, int R>
SC_HD void bwd_points(const ConvArgs<T>& a, int64_t i0, int64_t f, const T* sw) {
  const Geo& g = a.g;
  const int64_t k = segment_of(a.s.start, a.s.count, f), st = a.s.start[k], L = a.s.len[k], s = f - st;
  const T* gyk = a.src + g.cout * st;
  T v[R], z[R];
  bwd_z_rows<T, KS, R>(a, i0, gyk, L, s, sw, v);
  if (s >= 1 && s <= g.pad) {
    bwd_z_rows<T, KS, R>(a, i0, gyk, L, -s, sw, z);
    SC_UNROLL
    for (int rr = 0; rr < R; ++rr) v[rr] = v[rr] + z[rr];
  }
  if (s >= L - 1 - g.pad && s <= L - 2) {
    bwd_z_rows<T, KS, R>(a, i0, gyk, L, 2 * L - 2 - s, sw, z);
    SC_UNROLL
    for (int rr = 0; rr < R; ++rr) v[rr] = v[rr] + z[rr];
  }
  SC_UNROLL
  for (int rr = 0; rr < R; ++rr) a.dst[g.cin * st + (i0 + rr) * L + s] = v[rr];
}

// ---- weight gradient --------------------------------------------------------------------------------

// Block bid < npairs: the masked pair (o, i) of nbr_idx entry n = bid / (cpo * cpi), then output row
// r = rem / cpi and input channel c = rem % cpi of rem = bid % (cpo * cpi) (input channels fastest).
SC_HD void weight_pair(const Geo& g, int64_t bid, int64_t* o, int64_t* i) {
  const int64_t per = g.cpo * g.cpi, n = bid / per, rem = bid % per;
  const int64_t e = entity_of_entry(g.nbr_ptr, g.eo, n), j = g.nbr_idx[n];
  *o = e * g.cpo + rem / g.cpi;
  *i = j * g.cpi + rem % g.cpi;
}

// Thread tid's partials of gw[o, i, m0 + mm] (mm < nm <= G): frames tid, tid + nth, ... of every segment
// in order.
template <class T, int G>
SC_HD void weight_partial(const WeightArgs<T>& a, int64_t o, int64_t i, int64_t m0, int nm, int64_t tid, int64_t nth,
                          T* acc) {
  const Geo& g = a.g;
  SC_UNROLL
  for (int mm = 0; mm < G; ++mm) acc[mm] = T(0);
  for (int64_t k = 0; k < a.s.count; ++k) {
    const int64_t L = a.s.len[k], st = a.s.start[k];
    const T* gr = a.gy + g.cout * st + o * L;
    const T* ar = a.act ? a.act + g.cout * st + o * L : nullptr;
    const T* xr = a.x + g.cin * st + i * L;
    for (int64_t t = tid; t < L; t += nth) {
      const T gv = tiles::tile_masked(gr, ar, t, a.act_slope);
      SC_UNROLL
      for (int mm = 0; mm < G; ++mm)
        if (mm < nm) acc[mm] = acc[mm] + gv * xr[reflect_index(t + m0 + mm - g.pad, L)];
    }
  }
}

// Thread tid's partial of gb[o].
template <class T>
SC_HD T bias_partial(const WeightArgs<T>& a, int64_t o, int64_t tid, int64_t nth) {
  T acc = T(0);
  for (int64_t k = 0; k < a.s.count; ++k) {
    const int64_t L = a.s.len[k];
    const T* gr = a.gy + a.g.cout * a.s.start[k] + o * L;
    const T* ar = a.act ? a.act + a.g.cout * a.s.start[k] + o * L : nullptr;
    for (int64_t t = tid; t < L; t += nth) acc = acc + tiles::tile_masked(gr, ar, t, a.act_slope);
  }
  return acc;
}

template <class T>
SC_HD void weight_store(const WeightArgs<T>& a, int64_t o, int64_t i, int64_t m, T v) {
  T& dst = a.gw[(o * a.g.cin + i) * a.g.K + m];
  dst = a.accumulate ? dst + v : (a.scale ? v * *a.scale : v);
}

// gw element idx: +0 outside the mask (the masked pairs are written by the pair blocks), times the scale
// when given (the bits of zeros then mul).
template <class T>
SC_HD void weight_zero_point(const WeightArgs<T>& a, int64_t idx) {
  const Geo& g = a.g;
  const int64_t oi = idx / g.K, o = oi / g.cin, i = oi % g.cin;
  if (!is_neighbour(g.nbr_ptr, g.nbr_idx, o / g.cpo, i / g.cpi)) a.gw[idx] = a.scale ? T(0) * *a.scale : T(0);
}

// The blocks after a.unit_blocks write +0 outside the mask (unless accumulating), so one launch makes the
// whole gradient: true on those blocks, which then have nothing else to do.
template <class T>
__device__ bool weight_zero_blocks(const WeightArgs<T>& a) {
  if (static_cast<int64_t>(blockIdx.x) < a.unit_blocks) return false;
  const int64_t n = a.g.cout * a.g.cin * a.g.K, nb = gridDim.x - a.unit_blocks;
  for (int64_t idx = (blockIdx.x - a.unit_blocks) * static_cast<int64_t>(blockDim.x) + threadIdx.x; idx < n;
       idx += nb * blockDim.x)
    weight_zero_point(a, idx);
  return true;
}

// ---- __global__ wrappers -----------------------------------------------------------------------------

// blockIdx.y walks groups of R rows (R divides cpo, so a group never spans two entities).
template <class T, int KS, int R>
__global__ void fwd_kernel(ConvArgs<T> a) {
  extern __shared__ __align__(16) unsigned char sc_smem[];
  T* sw = reinterpret_cast<T*>(sc_smem);
  for (int64_t o0 = static_cast<int64_t>(blockIdx.y) * R; o0 < a.rows; o0 += static_cast<int64_t>(gridDim.y) * R) {
    if (a.stage) {
      __syncthreads();  // the previous group's readers are done
      for (int r = 0; r < R; ++r) tiles::tile_fwd_stage(a, o0 + r, sw + r * a.stage, threadIdx.x, blockDim.x);
      __syncthreads();
    }
    for (int64_t f = static_cast<int64_t>(blockIdx.x) * blockDim.x + threadIdx.x; f < a.s.total;
         f += static_cast<int64_t>(gridDim.x) * blockDim.x) {
      if constexpr (R == 1)
        fwd_point<T, KS>(a, o0, f, a.stage ? sw : nullptr);
      else
        fwd_points<T, KS, R>(a, o0, f, a.stage ? sw : nullptr);
    }
  }
}

// blockIdx.y walks groups of R input rows (R divides cpi: a group is one entity's channels).
template <class T, int KS, int R>
__global__ void bwd_kernel(ConvArgs<T> a) {
  extern __shared__ __align__(16) unsigned char sc_smem[];
  T* sw = reinterpret_cast<T*>(sc_smem);
  for (int64_t i0 = static_cast<int64_t>(blockIdx.y) * R; i0 < a.rows; i0 += static_cast<int64_t>(gridDim.y) * R) {
    if (a.stage) {
      __syncthreads();
      for (int r = 0; r < R; ++r) tiles::tile_bwd_stage(a, i0 + r, sw + r * a.stage, threadIdx.x, blockDim.x);
      __syncthreads();
    }
    for (int64_t f = static_cast<int64_t>(blockIdx.x) * blockDim.x + threadIdx.x; f < a.s.total;
         f += static_cast<int64_t>(gridDim.x) * blockDim.x) {
      if constexpr (R == 1)
        bwd_point<T, KS>(a, i0, f, a.stage ? sw : nullptr);
      else
        bwd_points<T, KS, R>(a, i0, f, a.stage ? sw : nullptr);
    }
  }
}

// One warp per unit: unit u < npairs is the masked pair of weight_pair, u >= npairs the bias row u - npairs;
// kWThreads / 32 units per block. Each lane sums frames lane, lane + 32, ... of every segment in order, then
// a fixed shuffle tree (offsets 16, 8, 4, 2, 1) gives lane 0 the total: no shared memory, no barrier, and
// the same bits on every call. G taps per pass (G = ksize for 1, 3, 5; kTapGroup otherwise).
template <class T, int G>
__global__ void __launch_bounds__(kWThreads) weight_kernel(WeightArgs<T> a) {
  if (weight_zero_blocks(a)) return;
  const int lane = threadIdx.x % kWarp;
  const int64_t warps_per_block = kWThreads / kWarp;
  const int64_t first = static_cast<int64_t>(blockIdx.x) * warps_per_block + threadIdx.x / kWarp;
  for (int64_t u = first; u < a.nunits; u += a.unit_blocks * warps_per_block) {
    if (u < a.npairs) {
      int64_t o = 0, i = 0;
      weight_pair(a.g, u, &o, &i);
      for (int64_t m0 = 0; m0 < a.g.K; m0 += G) {
        const int nm = static_cast<int>(a.g.K - m0 < G ? a.g.K - m0 : G);
        T acc[G];
        weight_partial<T, G>(a, o, i, m0, nm, lane, kWarp, acc);
        SC_UNROLL
        for (int mm = 0; mm < G; ++mm)
          for (int off = kWarp / 2; off > 0; off /= 2) acc[mm] = acc[mm] + __shfl_down_sync(0xffffffffu, acc[mm], off);
        if (lane == 0)
          for (int mm = 0; mm < nm; ++mm) weight_store(a, o, i, m0 + mm, acc[mm]);
      }
    } else {
      const int64_t o = u - a.npairs;
      T v = bias_partial(a, o, lane, kWarp);
      for (int off = kWarp / 2; off > 0; off /= 2) v = v + __shfl_down_sync(0xffffffffu, v, off);
      if (lane == 0) a.gb[o] = v;
    }
  }
}

// The register-tiled kernels (kernels/skeleton_conv_tiles.h): blockIdx.y walks groups of R rows (R divides
// the channels per entity), a block's threads walk frame tiles. With S > 1 splits the block's blockDim / S
// tiles are each summed by S threads (thread t: tile t % TB, split t / TB, so a warp's lanes read
// neighbouring tiles); splits 1 .. S-1 leave their partials in shared memory after the staged weights and
// split 0 adds them in split order (a fixed order: the same bits on every call) and stores.
template <class T, int KS, int R>
__global__ void __launch_bounds__(kConvThreads)
    fwd_tile_kernel(tiles::TileConv<T> a, int64_t rows, int64_t ntiles, int S) {
  extern __shared__ __align__(16) unsigned char sc_smem[];
  constexpr int F = tiles::kFrames, N = R * F;
  T* sw = reinterpret_cast<T*>(sc_smem);
  T* part = sw + R * a.stage;
  const int TB = blockDim.x / S, split = threadIdx.x / TB, tl = threadIdx.x % TB;
  for (int64_t o0 = static_cast<int64_t>(blockIdx.y) * R; o0 < rows; o0 += static_cast<int64_t>(gridDim.y) * R) {
    if (a.stage) {
      __syncthreads();  // the previous group's readers are done
      for (int r = 0; r < R; ++r) tiles::tile_fwd_stage(a, o0 + r, sw + r * a.stage, threadIdx.x, blockDim.x);
      __syncthreads();
    }
    // Every thread of the block takes the same number of steps (the barriers below).
    for (int64_t tb0 = static_cast<int64_t>(blockIdx.x) * TB; tb0 < ntiles;
         tb0 += static_cast<int64_t>(gridDim.x) * TB) {
      const int64_t tau = tb0 + tl;
      T acc[R][F];
      const bool live =
          tau < ntiles && tiles::tile_fwd_part<T, KS, R, F>(a, o0, tau, a.stage ? sw : nullptr, split, S, acc);
      if (S > 1) {
        if (live && split > 0) {
          SC_UNROLL
          for (int k = 0; k < N; ++k) part[(static_cast<int64_t>(split) * TB + tl) * N + k] = (&acc[0][0])[k];
        }
        __syncthreads();
        if (live && split == 0) tiles::tile_add_parts<T, N>(&acc[0][0], part + tl * N, S, static_cast<int64_t>(TB) * N);
        __syncthreads();  // the partials are read before the next step writes them
      }
      if (live && split == 0) tiles::tile_fwd_store<T, R, F>(a, o0, tau, acc);
    }
  }
}

template <class T, int KS, int R>
__global__ void __launch_bounds__(kConvThreads)
    bwd_tile_kernel(tiles::TileConv<T> a, int64_t rows, int64_t ntiles, int S) {
  extern __shared__ __align__(16) unsigned char sc_smem[];
  constexpr int F = tiles::kFrames, N = tiles::BwdTile<KS, R, F>::kSize;
  T* sw = reinterpret_cast<T*>(sc_smem);
  T* part = sw + R * a.stage;
  const int TB = blockDim.x / S, split = threadIdx.x / TB, tl = threadIdx.x % TB;
  for (int64_t i0 = static_cast<int64_t>(blockIdx.y) * R; i0 < rows; i0 += static_cast<int64_t>(gridDim.y) * R) {
    if (a.stage) {
      __syncthreads();
      for (int r = 0; r < R; ++r) tiles::tile_bwd_stage(a, i0 + r, sw + r * a.stage, threadIdx.x, blockDim.x);
      __syncthreads();
    }
    for (int64_t tb0 = static_cast<int64_t>(blockIdx.x) * TB; tb0 < ntiles;
         tb0 += static_cast<int64_t>(gridDim.x) * TB) {
      const int64_t tau = tb0 + tl;
      T acc[N];
      const bool live =
          tau < ntiles && tiles::tile_bwd_part<T, KS, R, F>(a, i0, tau, a.stage ? sw : nullptr, split, S, acc);
      if (S > 1) {
        if (live && split > 0) {
          SC_UNROLL
          for (int k = 0; k < N; ++k) part[(static_cast<int64_t>(split) * TB + tl) * N + k] = acc[k];
        }
        __syncthreads();
        if (live && split == 0) tiles::tile_add_parts<T, N>(acc, part + tl * N, S, static_cast<int64_t>(TB) * N);
        __syncthreads();
      }
      if (live && split == 0) tiles::tile_bwd_store<T, KS, R, F>(a, i0, tau, acc);
    }
  }
}

// One warp per unit: unit u < a.npairs is the RO x RI channel block of tiles::tile_weight_unit (all taps),
// u >= a.npairs the bias row u - a.npairs; the unit's lanes walk the launch's frame tiles and a fixed
// shuffle tree folds them (the same bits on every call). The blocks after a.unit_blocks write the zeros
// outside the mask. (Two or four warps per unit, adding in warp order through shared memory, measured
// 0-8 % slower on the whole iteration, H200, 2026-12-24.)
template <class T, int KS, int RO, int RI>
__global__ void __launch_bounds__(kWThreads) weight_tile_kernel(WeightArgs<T> a, tiles::TileWeight<T> t) {
  if (weight_zero_blocks(a)) return;
  const int lane = threadIdx.x % kWarp;
  const int64_t warps_per_block = kWThreads / kWarp;
  const int64_t first = static_cast<int64_t>(blockIdx.x) * warps_per_block + threadIdx.x / kWarp;
  for (int64_t u = first; u < a.nunits; u += a.unit_blocks * warps_per_block) {
    if (u < a.npairs) {
      int64_t o0 = 0, i0 = 0;
      tiles::tile_weight_unit<RO, RI>(t.g, u, &o0, &i0);
      T acc[RO][RI][KS];
      tiles::tile_weight_partial<T, KS, RO, RI, tiles::kFrames>(t, o0, i0, lane, kWarp, acc);
      SC_UNROLL
      for (int ro = 0; ro < RO; ++ro) {
        SC_UNROLL
        for (int ri = 0; ri < RI; ++ri) {
          SC_UNROLL
          for (int m = 0; m < KS; ++m) {
            T v = acc[ro][ri][m];
            for (int off = kWarp / 2; off > 0; off /= 2) v = v + __shfl_down_sync(0xffffffffu, v, off);
            if (lane == 0) tiles::tile_weight_store(t, o0 + ro, i0 + ri, m, v);
          }
        }
      }
    } else {
      const int64_t o = u - a.npairs;
      T v = bias_partial(a, o, lane, kWarp);
      for (int off = kWarp / 2; off > 0; off /= 2) v = v + __shfl_down_sync(0xffffffffu, v, off);
      if (lane == 0) a.gb[o] = v;
    }
  }
}

// ---- host side: checks, arguments, launches ----------------------------------------------------------

// The CPU kernel's checks on the host arrays, plus the device copies the kernels read.
void check_geometry(const SkelConvGeom& g, const Segments& s, bool need_rev) {
  check_skeleton_conv_geometry(g, s);
  const int32_t nnz = g.nbr_ptr[g.entities_out];
  SB_CHECK(g.d_nbr_ptr != nullptr && (nnz == 0 || g.d_nbr_idx != nullptr),
           "[skeleton_conv] expected device copies of the neighbour lists (d_nbr_ptr, d_nbr_idx), got null");
  if (need_rev) {
    SB_CHECK(g.rev_ptr != nullptr && (nnz == 0 || g.rev_idx != nullptr),
             "[skeleton_conv] expected the transposed lists rev_ptr/rev_idx, got null");
    SB_CHECK(g.d_rev_ptr != nullptr && (nnz == 0 || g.d_rev_idx != nullptr),
             "[skeleton_conv] expected device copies of the transposed lists (d_rev_ptr, d_rev_idx), got null");
  }
  if (s.count > 0)
    SB_CHECK(s.d_len != nullptr && s.d_start != nullptr,
             "[skeleton_conv] expected device copies of the segment table (d_len, d_start), got null");
}

Geo device_geo(const SkelConvGeom& g) {
  return Geo{g.entities_out, g.entities_in, g.cout_per,  g.cin_per,   g.ksize,     (g.ksize - 1) / 2,
             g.cout(),       g.cin(),       g.d_nbr_ptr, g.d_nbr_idx, g.d_rev_ptr, g.d_rev_idx};
}

Seg device_seg(const Segments& s) { return device_table(s); }

// Elements staged per block row: the longest neighbour (forward) or reader (data gradient) list times its
// channels and taps; 0 when it would not fit the shared-memory budget (the kernel then reads w directly).
template <class T>
int64_t stage_elems(const SkelConvGeom& g, bool forward) {
  const int32_t* ptr = forward ? g.nbr_ptr : g.rev_ptr;
  const int64_t rows = forward ? g.entities_out : g.entities_in, per = (forward ? g.cin_per : g.cout_per) * g.ksize;
  int64_t longest = 0;
  for (int64_t e = 0; e < rows; ++e) longest = std::max<int64_t>(longest, ptr[e + 1] - ptr[e]);
  const int64_t n = longest * per;
  return n > 0 && static_cast<size_t>(n) * sizeof(T) <= kMaxStageBytes ? n : 0;
}

// The (neighbour, channel) pairs of the longest forward row, or (reader, channel) pairs of the longest
// data-gradient row: the length of a thread's chain of loads when a tile's sum is not split.
int64_t longest_pairs(const SkelConvGeom& g, bool forward) {
  const int32_t* ptr = forward ? g.nbr_ptr : g.rev_ptr;
  const int64_t rows = forward ? g.entities_out : g.entities_in;
  int64_t longest = 0;
  for (int64_t e = 0; e < rows; ++e) longest = std::max<int64_t>(longest, ptr[e + 1] - ptr[e]);
  return longest * (forward ? g.cin_per : g.cout_per);
}

// Forward-like launch: rows x frames, dispatched on the tap count.
// Rows per thread: 4 or 2 where the channels per entity (cpo forward, cpi data gradient) allow and the
// staged rows fit shared memory, else 1.
template <class T>
int rows_per_thread(const ConvArgs<T>& a, bool forward) {
  if (a.g.K != 1 && a.g.K != 3 && a.g.K != 5) return 1;
  const int64_t per = forward ? a.g.cpo : a.g.cpi;
  for (int r : {4, 2})
    if (per % r == 0 && static_cast<size_t>(r * a.stage) * sizeof(T) <= kMaxStageBytes) return r;
  return 1;
}

tiles::TileGeo tile_geo(const Geo& g, const Seg& s) {
  return tiles::TileGeo{g.eo,      g.ei,      g.cpo,     g.cpi,     g.K,     g.pad, g.cout,  g.cin,
                        g.nbr_ptr, g.nbr_idx, g.rev_ptr, g.rev_idx, s.start, s.len, s.count, s.total};
}

// Rows per thread of a tiled launch: 5, 3 or 2 where they divide the channels per entity and their staged
// weights fit shared memory, else 1.
template <class T>
int tile_rows(int64_t per, int64_t stage) {
  for (int r : {5, 3, 2})
    if (per % r == 0 && static_cast<size_t>(r * stage) * sizeof(T) <= kMaxStageBytes) return r;
  return 1;
}

// Splits per tile (kernels/skeleton_conv_tiles.h): the fewest, a power of two up to 32 and at most the
// longest row's chain, that give the launch's tiles x row groups x splits at least `target` busy threads;
// 1 (the whole sum per thread, the CPU's bits) once the launch has that many tiles by itself. The target
// is tunable for measurement through SKELBLEND_CONV_SPLIT_THREADS (0: never split).
constexpr int64_t kSplitThreads = 40960;
constexpr int kMaxSplits = 32;

int64_t split_target() {
  static const int64_t target = [] {
    const char* e = std::getenv("SKELBLEND_CONV_SPLIT_THREADS");
    return e && *e ? std::max<int64_t>(0, std::atoll(e)) : kSplitThreads;
  }();
  return target;
}

int tile_splits(int64_t groups, int64_t ntiles, int64_t chain) {
  const int64_t target = split_target();
  int S = 1;
  while (S < kMaxSplits && 2 * S <= chain && groups * ntiles * S < target) S *= 2;
  return S;
}

// The tiled forward or data gradient for the tap counts the networks use (5, and 1 for FiLM stacks);
// false: not tiled, the per-value kernels run.
template <class T>
bool launch_conv_tiled(const ConvArgs<T>& a, bool forward) {
  if (a.g.K != 1 && a.g.K != 5) return false;
  const int R = tile_rows<T>(forward ? a.g.cpo : a.g.cpi, a.stage);
  const int64_t ntiles = tiles::tile_count(a.s.total, a.s.count, tiles::kFrames);
  const int S = tile_splits(a.rows / R, ntiles, a.chain), TB = kConvThreads / S;
  // Split partials sit after the staged weights. The weights are read from global memory (cached) when
  // both would not fit the block's shared memory, and from 8 splits on, where a block covers 16 tiles or
  // fewer and staging would cost more than it saves.
  const int64_t nm = a.g.K == 5 ? 2 : 1;  // mirrored sums per row of a data-gradient tile (BwdTile::kNM)
  static_assert(tiles::BwdTile<5, 1, tiles::kFrames>::kSize == tiles::kFrames + 4 &&
                    tiles::BwdTile<1, 1, tiles::kFrames>::kSize == tiles::kFrames + 2,
                "the data-gradient partial size below must match BwdTile");
  const int64_t per_tile = forward ? R * tiles::kFrames : R * (tiles::kFrames + 2 * nm);
  const size_t part_bytes = S > 1 ? static_cast<size_t>(kConvThreads * per_tile) * sizeof(T) : 0;
  const bool fits = static_cast<size_t>(R * a.stage) * sizeof(T) + part_bytes <= kMaxStageBytes;
  const int64_t stage = fits && S < 8 ? a.stage : 0;
  const tiles::TileConv<T> t{tile_geo(a.g, a.s), a.src, a.w, a.b, a.u, a.dst, a.epi, a.slope, a.act,
                             a.act_slope,        stage};
  const dim3 grid(static_cast<unsigned>(std::min<int64_t>((ntiles + TB - 1) / TB, kMaxGridX)),
                  static_cast<unsigned>(std::min<int64_t>(a.rows / R, kMaxGridY)));
  const size_t smem = static_cast<size_t>(R * stage) * sizeof(T) + part_bytes;
#define SC_TILE(KS, RR)                                                                           \
  do {                                                                                            \
    if (forward)                                                                                  \
      fwd_tile_kernel<T, KS, RR>                                                                  \
          <<<grid, kConvThreads, smem, ::sb::kern::gpu::launch_stream()>>>(t, a.rows, ntiles, S); \
    else                                                                                          \
      bwd_tile_kernel<T, KS, RR>                                                                  \
          <<<grid, kConvThreads, smem, ::sb::kern::gpu::launch_stream()>>>(t, a.rows, ntiles, S); \
  } while (0)
#define SC_TILE_R(KS) \
  do {                \
    if (R == 5)       \
      SC_TILE(KS, 5); \
    else if (R == 3)  \
      SC_TILE(KS, 3); \
    else if (R == 2)  \
      SC_TILE(KS, 2); \
    else              \
      SC_TILE(KS, 1); \
  } while (0)
  if (a.g.K == 5)
    SC_TILE_R(5);
  else
    SC_TILE_R(1);
#undef SC_TILE_R
#undef SC_TILE
  return true;
}

template <class T>
void launch_conv(const ConvArgs<T>& a, bool forward) {
  if (launch_conv_tiled(a, forward)) {
    // Named apart so the kernel profile (kernels/cuda/profile.h) tells the three conv kernels apart.
    if (forward)
      SB_CUDA_LAUNCH("skeleton_conv_forward");
    else
      SB_CUDA_LAUNCH("skeleton_conv_backward_data");
    return;
  }
  const int R = rows_per_thread(a, forward);
  const dim3 grid(static_cast<unsigned>(std::min<int64_t>((a.s.total + kConvThreads - 1) / kConvThreads, kMaxGridX)),
                  static_cast<unsigned>(std::min<int64_t>(a.rows / R, kMaxGridY)));
  const size_t smem = static_cast<size_t>(R * a.stage) * sizeof(T);
#define SC_LAUNCH_CONV(KS)                                                                     \
  do {                                                                                         \
    if (forward && R == 4)                                                                     \
      fwd_kernel<T, KS, 4><<<grid, kConvThreads, smem, ::sb::kern::gpu::launch_stream()>>>(a); \
    else if (forward && R == 2)                                                                \
      fwd_kernel<T, KS, 2><<<grid, kConvThreads, smem, ::sb::kern::gpu::launch_stream()>>>(a); \
    else if (forward)                                                                          \
      fwd_kernel<T, KS, 1><<<grid, kConvThreads, smem, ::sb::kern::gpu::launch_stream()>>>(a); \
    else if (R == 4)                                                                           \
      bwd_kernel<T, KS, 4><<<grid, kConvThreads, smem, ::sb::kern::gpu::launch_stream()>>>(a); \
    else if (R == 2)                                                                           \
      bwd_kernel<T, KS, 2><<<grid, kConvThreads, smem, ::sb::kern::gpu::launch_stream()>>>(a); \
    else                                                                                       \
      bwd_kernel<T, KS, 1><<<grid, kConvThreads, smem, ::sb::kern::gpu::launch_stream()>>>(a); \
  } while (0)
  switch (a.g.K) {
    case 1:
      SC_LAUNCH_CONV(1);
      break;
    case 3:
      SC_LAUNCH_CONV(3);
      break;
    case 5:
      SC_LAUNCH_CONV(5);
      break;
    default:
      if (forward)
        fwd_kernel<T, 0, 1><<<grid, kConvThreads, smem, ::sb::kern::gpu::launch_stream()>>>(a);
      else
        bwd_kernel<T, 0, 1><<<grid, kConvThreads, smem, ::sb::kern::gpu::launch_stream()>>>(a);
      break;
  }
#undef SC_LAUNCH_CONV
  // Named apart so the kernel profile (kernels/cuda/profile.h) tells the three conv kernels apart.
  if (forward)
    SB_CUDA_LAUNCH("skeleton_conv_forward");
  else
    SB_CUDA_LAUNCH("skeleton_conv_backward_data");
}

template <class T>
ConvArgs<T> forward_args(const SkelConvGeom& g, const Segments& s, const T* x, const T* w, const T* b, const T* u, T* y,
                         int epi, T slope) {
  return ConvArgs<T>{
      device_geo(g), device_seg(s),         x, w, b, u, y, epi, slope, g.cout(), stage_elems<T>(g, true), nullptr,
      T(0),          longest_pairs(g, true)};
}

template <class T>
ConvArgs<T> data_args(const SkelConvGeom& g, const Segments& s, const T* gy, const T* act, T act_slope, const T* w,
                      T* gx) {
  return ConvArgs<T>{device_geo(g),
                     device_seg(s),
                     gy,
                     w,
                     nullptr,
                     nullptr,
                     gx,
                     kIdentity,
                     T(0),
                     g.cin(),
                     stage_elems<T>(g, false),
                     act,
                     act_slope,
                     longest_pairs(g, false)};
}

template <class T>
WeightArgs<T> weight_args(const SkelConvGeom& g, const Segments& s, const T* x, const T* gy, const T* act, T act_slope,
                          T* gw, T* gb, bool accumulate, const T* scale = nullptr) {
  const int64_t npairs = static_cast<int64_t>(g.nbr_ptr[g.entities_out]) * g.cout_per * g.cin_per;
  return WeightArgs<T>{device_geo(g), device_seg(s), x, gy,   gw, gb, accumulate, npairs, npairs + (gb ? g.cout() : 0),
                       act,           act_slope,     0, scale};
}

// Channels per weight-gradient unit in one direction: 3 where they divide the channels per entity, else 1.
inline int tile_block(int64_t per) { return per % 3 == 0 ? 3 : 1; }

// The tiled weight gradient (tap counts 5 and 1): units of RO x RI channel pairs, then the bias rows, then the
// zeros; false: not tiled.
template <class T>
bool launch_weight_tiled(WeightArgs<T> a) {
  if (a.g.K != 1 && a.g.K != 5) return false;
  const int RO = tile_block(a.g.cpo), RI = tile_block(a.g.cpi);
  const int64_t nnz = a.npairs / (a.g.cpo * a.g.cpi);
  a.npairs = nnz * (a.g.cpo / RO) * (a.g.cpi / RI);
  a.nunits = a.npairs + (a.gb ? a.g.cout : 0);
  const int64_t units_per_block = kWThreads / kWarp;
  a.unit_blocks = std::min<int64_t>((a.nunits + units_per_block - 1) / units_per_block, kMaxGridX / 2);
  const int64_t zero_blocks =
      a.accumulate ? 0 : std::min<int64_t>((a.g.cout * a.g.cin * a.g.K + kWThreads - 1) / kWThreads, kMaxGridX / 2);
  const unsigned grid = static_cast<unsigned>(a.unit_blocks + zero_blocks);
  if (grid == 0) return true;
  const tiles::TileWeight<T> t{tile_geo(a.g, a.s), a.x, a.gy, a.act, a.act_slope, a.gw, a.accumulate, a.scale};
#define SC_WTILE(KS)                                                                                   \
  do {                                                                                                 \
    if (RO == 3 && RI == 3)                                                                            \
      weight_tile_kernel<T, KS, 3, 3><<<grid, kWThreads, 0, ::sb::kern::gpu::launch_stream()>>>(a, t); \
    else if (RO == 3)                                                                                  \
      weight_tile_kernel<T, KS, 3, 1><<<grid, kWThreads, 0, ::sb::kern::gpu::launch_stream()>>>(a, t); \
    else if (RI == 3)                                                                                  \
      weight_tile_kernel<T, KS, 1, 3><<<grid, kWThreads, 0, ::sb::kern::gpu::launch_stream()>>>(a, t); \
    else                                                                                               \
      weight_tile_kernel<T, KS, 1, 1><<<grid, kWThreads, 0, ::sb::kern::gpu::launch_stream()>>>(a, t); \
  } while (0)
  if (a.g.K == 5)
    SC_WTILE(5);
  else
    SC_WTILE(1);
#undef SC_WTILE
  SB_CUDA_LAUNCH("skeleton_conv_backward_weight");
  return true;
}

// One launch: the pair (and bias) blocks, then, unless accumulating, the blocks of zeros outside the mask.
template <class T>
void launch_weight(WeightArgs<T> a) {
  if (launch_weight_tiled(a)) return;
  const int64_t units_per_block = kWThreads / kWarp;
  a.unit_blocks = std::min<int64_t>((a.nunits + units_per_block - 1) / units_per_block, kMaxGridX / 2);
  const int64_t zero_blocks =
      a.accumulate ? 0 : std::min<int64_t>((a.g.cout * a.g.cin * a.g.K + kWThreads - 1) / kWThreads, kMaxGridX / 2);
  const unsigned grid = static_cast<unsigned>(a.unit_blocks + zero_blocks);
  if (grid == 0) return;
  switch (a.g.K) {
    case 1:
      weight_kernel<T, 1><<<grid, kWThreads, 0, ::sb::kern::gpu::launch_stream()>>>(a);
      break;
    case 3:
      weight_kernel<T, 3><<<grid, kWThreads, 0, ::sb::kern::gpu::launch_stream()>>>(a);
      break;
    case 5:
      weight_kernel<T, 5><<<grid, kWThreads, 0, ::sb::kern::gpu::launch_stream()>>>(a);
      break;
    default:
      weight_kernel<T, kTapGroup><<<grid, kWThreads, 0, ::sb::kern::gpu::launch_stream()>>>(a);
      break;
  }
  SB_CUDA_LAUNCH("skeleton_conv_backward_weight");
}

}  // namespace

// ---- public kernels ------------------------------------------------------------------------------------

template <class T>
void skeleton_conv_forward(const SkelConvGeom& g, const Segments& s, const T* x, const T* w, const T* b, T* y,
                           bool apply_act, T leaky_slope) {
  check_geometry(g, s, false);
  if (s.total == 0) return;
  SB_CHECK(x && w && y, "[skeleton_conv] forward expected x, w and y, got a null pointer");
  launch_conv(forward_args<T>(g, s, x, w, b, nullptr, y, apply_act ? kLeaky : kIdentity, leaky_slope), true);
}

template <class T>
void skeleton_conv_backward_data(const SkelConvGeom& g, const Segments& s, const T* gy, const T* act, T act_slope,
                                 const T* w, T* gx) {
  check_geometry(g, s, true);
  if (s.total == 0) return;
  SB_CHECK(gy && w && gx, "[skeleton_conv] backward_data expected gy, w and gx, got a null pointer");
  launch_conv(data_args<T>(g, s, gy, act, act_slope, w, gx), false);
}

template <class T>
void skeleton_conv_backward_weight(const SkelConvGeom& g, const Segments& s, const T* x, const T* gy, const T* act,
                                   T act_slope, T* gw, T* gb) {
  check_geometry(g, s, false);
  SB_CHECK(gw != nullptr, "[skeleton_conv] backward_weight expected gw, got null");
  SB_CHECK(s.total == 0 || (x && gy), "[skeleton_conv] backward_weight expected x and gy, got a null pointer");
  // With no frames the pair and bias blocks sum nothing and write zeros, as the CPU kernel does.
  launch_weight(weight_args<T>(g, s, x, gy, act, act_slope, gw, gb, false));
}

template <class T>
void skeleton_conv_double_backward(const SkelConvGeom& g, const Segments& s, const T* eps_in, const T* delta,
                                   const T* delta_act, const T* w, const T* u, T leaky_slope, bool accumulate,
                                   const T* gw_scale, T* gw, T* eps_out) {
  check_geometry(g, s, false);
  SB_CHECK(!(accumulate && gw_scale), "[skeleton_conv] double_backward scales gw only when overwriting it");
  SB_CHECK(gw != nullptr, "[skeleton_conv] double_backward expected gw, got null");
  // With no frames an overwriting call still writes gw (zeros, scaled), as the CPU kernel does.
  if (s.total == 0 && accumulate) return;
  SB_CHECK(s.total == 0 || (eps_in && delta),
           "[skeleton_conv] double_backward expected eps_in and delta, got a null pointer");
  SB_CHECK(!eps_out || (w && u), "[skeleton_conv] double_backward expected w and u when eps_out is requested");
  // Overwriting: the weight launch's zero blocks write the entries outside the mask, so gw needs no fill.
  launch_weight(
      weight_args<T>(g, s, eps_in, delta, delta_act, leaky_slope, gw, static_cast<T*>(nullptr), accumulate, gw_scale));
  if (s.total == 0) return;
  if (eps_out) launch_conv(forward_args<T>(g, s, eps_in, w, nullptr, u, eps_out, kLeakyDerivative, leaky_slope), true);
}

SB_INSTANTIATE_GPU_KERNELS(SB_SKELETON_CONV_KERNELS)
#undef SC_HD
#undef SC_UNROLL

}  // namespace sb::kern::gpu
