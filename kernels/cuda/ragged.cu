// CUDA twins of the ragged-segment kernels (kernels/cuda/kernels.h): id-map modulation forward and
// backward (kernels/modulate.h), linear resampling and its gather adjoint (kernels/resample.h), reflect
// padding and its adjoint (kernels/pad.h), per-channel segment sums and their broadcast
// (kernels/segment_reduce.h). Each CPU kernel is the reference and the contract.
// Design: the element-level work is written as __host__ __device__ functions of the element (or group and
// thread) index, so a host program can drive the same code over every index; the __global__ kernels only
// loop over those indices (grid-stride, int64).
// - Modulation with a norm: one block of kGroupThreads per normalisation group (Instance: a (segment,
//   channel) row; Batch: a channel over all segments and frames). Thread tid owns the group's frames
//   e = tid, tid + kGroupThreads, ...; its double partial sums are combined by a fixed shared-memory tree,
//   so the bits repeat run to run (they may differ from the CPU's sequential sum in the last place).
//   Without a norm, modulation is elementwise (one thread per element).
// - Resampling, padding, broadcast: one thread per output element, finding its segment by binary search;
//   the adjoints gather in the CPU's order (ascending j; left mirror, itself, right mirror), bit-identical.
// - Segment sums: one thread per output, summing in T in the CPU's exact order (frames, then segments).
// No floating-point atomics anywhere. Checked by tests/cuda/test_cuda_ragged.cpp (parity with the CPU).
#include <cmath>
#include <cstdint>

#include "kernels/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/cuda/kernels.h"
#include "kernels/modulate.h"
#include "kernels/pad.h"
#include "kernels/resample.h"
#include "kernels/segment_reduce.h"

namespace sb::kern::gpu {
namespace {

// Threads per normalisation-group block; a power of two (the reduction tree halves it).
constexpr int kGroupThreads = 256;
static_assert((kGroupThreads & (kGroupThreads - 1)) == 0, "kGroupThreads must be a power of two");

// The device segment table, by value.
struct SegArgs {
  const int64_t* start = nullptr;  // device
  const int64_t* len = nullptr;    // device
  int64_t count = 0;
  int64_t total = 0;
};

// The last k with start[k] + extra * k <= f (start strictly increasing in k once extra > 0 or lengths
// are >= 1; with empty segments the last of equal starts is the one holding f). extra = 0 is segment_of
// (common.cuh); extra = 2 pad finds the padded output segment of pad.h's layout. Host-callable so the
// index logic can be driven from a host program.
__host__ __device__ inline int64_t find_segment(const int64_t* start, int64_t count, int64_t f, int64_t extra) {
  int64_t lo = 0, hi = count - 1;
  while (lo < hi) {
    const int64_t mid = lo + (hi - lo + 1) / 2;
    if (start[mid] + extra * mid <= f) lo = mid;
    else hi = mid - 1;
  }
  return lo;
}

// x[-m] = x[m], x[L-1+m] = x[L-1-m] (reflect_index of common.cuh, host-callable).
__host__ __device__ inline int64_t mirror(int64_t t, int64_t L) {
  if (t < 0) return -t;
  if (t >= L) return 2 * (L - 1) - t;
  return t;
}

// ---- modulation -------------------------------------------------------------------------------------

template <class T>
__host__ __device__ inline T scale_of(bool one_plus, T g) {
  return one_plus ? T(1) + g : g;
}

struct ModArgs {
  SegArgs s;
  int64_t C = 0;
  int64_t groups = 0;  // Instance: count * C; Batch: C
  bool batch = false;
  bool one_plus = true;
  bool given = false;  // use_given_stats
  double eps = 0.0;
};

// Where the frames e = 0..n-1 of normalisation group grp lie, in the CPU's frame order. The group's
// statistics index is grp itself: Instance k * C + c, Batch c.
struct Group {
  int64_t n = 0;    // frames in the group
  int64_t row = 0;  // Instance: element offset of the row
  int64_t c = 0;    // Batch: the channel
};
__host__ __device__ inline Group group_of(const ModArgs& a, int64_t grp) {
  Group g;
  if (a.batch) {
    g.c = grp;
    g.n = a.s.total;
  } else {
    const int64_t k = grp / a.C, c = grp % a.C;
    g.row = a.C * a.s.start[k] + c * a.s.len[k];
    g.n = a.s.len[k];
  }
  return g;
}
__host__ __device__ inline int64_t group_at(const ModArgs& a, const Group& g, int64_t e) {
  if (!a.batch) return g.row + e;
  const int64_t k = find_segment(a.s.start, a.s.count, e, 0);
  return a.C * a.s.start[k] + g.c * a.s.len[k] + (e - a.s.start[k]);
}

// Thread tid's share of a group's sums (frames tid, tid + kGroupThreads, ... in ascending order).
template <class T>
__host__ __device__ double part_sum(const ModArgs& a, const Group& g, const T* h, int tid) {
  double s = 0.0;
  for (int64_t e = tid; e < g.n; e += kGroupThreads) s += static_cast<double>(h[group_at(a, g, e)]);
  return s;
}
template <class T>
__host__ __device__ double part_sq_dev(const ModArgs& a, const Group& g, const T* h, double mean, int tid) {
  double s = 0.0;
  for (int64_t e = tid; e < g.n; e += kGroupThreads) {
    const double dev = static_cast<double>(h[group_at(a, g, e)]) - mean;
    s += dev * dev;
  }
  return s;
}
// rstd from the group's sum of squared deviations, as the CPU: biased variance, eps, rounded to T once.
template <class T>
__host__ __device__ inline T rstd_of(double ss, int64_t n, double eps) {
  const double var = ss / static_cast<double>(n);
  return static_cast<T>(1.0 / sqrt(var + eps));
}
// out = xhat * scale + beta over thread tid's frames, xhat = (h - mean) * rstd in T.
template <class T>
__host__ __device__ void apply_part(const ModArgs& a, const Group& g, T mu, T rs, const T* h, const T* gamma,
                                    const T* beta, T* out, int tid) {
  for (int64_t e = tid; e < g.n; e += kGroupThreads) {
    const int64_t o = group_at(a, g, e);
    const T xhat = (h[o] - mu) * rs;
    out[o] = xhat * scale_of(a.one_plus, gamma[o]) + beta[o];
  }
}

// Backward pass 1 over thread tid's frames: ggamma, gbeta, gh with given statistics, and (need_sums) the
// partial sums of dxhat and dxhat * xhat that gh needs with computed statistics.
struct Sums2 {
  double dx = 0.0, dxx = 0.0;
};
template <class T>
__host__ __device__ Sums2 backward_part1(const ModArgs& a, const Group& g, T mu, T rs, const T* h, const T* gamma,
                                         const T* gout, T* gh, T* ggamma, T* gbeta, bool need_sums, int tid) {
  Sums2 p;
  for (int64_t e = tid; e < g.n; e += kGroupThreads) {
    const int64_t o = group_at(a, g, e);
    const T xhat = (h[o] - mu) * rs;
    const T go = gout[o];
    if (ggamma) ggamma[o] = go * xhat;
    if (gbeta) gbeta[o] = go;
    const T dxhat = go * scale_of(a.one_plus, gamma[o]);
    if (gh && a.given) gh[o] = dxhat * rs;
    if (need_sums) {
      p.dx += static_cast<double>(dxhat);
      p.dxx += static_cast<double>(dxhat) * static_cast<double>(xhat);
    }
  }
  return p;
}
// Backward pass 2 (computed statistics): gh = rstd (dxhat - mean(dxhat) - xhat mean(dxhat xhat)) in double.
template <class T>
__host__ __device__ void backward_part2(const ModArgs& a, const Group& g, T mu, T rs, double m_dx, double m_dxx,
                                        const T* h, const T* gamma, const T* gout, T* gh, int tid) {
  const double r = static_cast<double>(rs);
  for (int64_t e = tid; e < g.n; e += kGroupThreads) {
    const int64_t o = group_at(a, g, e);
    const T xhat = (h[o] - mu) * rs;
    const T dxhat = gout[o] * scale_of(a.one_plus, gamma[o]);
    gh[o] = static_cast<T>(r * (static_cast<double>(dxhat) - m_dx - static_cast<double>(xhat) * m_dxx));
  }
}

// Sum of v over the block's kGroupThreads threads by a fixed tree (deterministic). Every thread of the
// block must call it (it synchronises); all get the sum.
__device__ double block_sum(double v, double* sh) {
  const int tid = static_cast<int>(threadIdx.x);
  sh[tid] = v;
  __syncthreads();
  for (int s = kGroupThreads / 2; s > 0; s >>= 1) {
    if (tid < s) sh[tid] += sh[tid + s];
    __syncthreads();
  }
  const double r = sh[0];
  __syncthreads();  // everyone has read sh[0] before the next call overwrites sh
  return r;
}

// One block per group (grid-stride over groups; the loop bounds are the same for every thread of a block,
// so the barriers inside block_sum are reached by all of them).
template <class T>
__global__ void __launch_bounds__(kGroupThreads)
    modulate_groups_kernel(ModArgs a, const T* h, const T* gamma, const T* beta, T* out, T* mean, T* rstd) {
  __shared__ double sh[kGroupThreads];
  const int tid = static_cast<int>(threadIdx.x);
  for (int64_t grp = blockIdx.x; grp < a.groups; grp += gridDim.x) {
    const Group g = group_of(a, grp);
    T mu, rs;
    if (a.given) {
      mu = mean[grp];
      rs = rstd[grp];
    } else {
      const double m = block_sum(part_sum(a, g, h, tid), sh) / static_cast<double>(g.n);
      const double ss = block_sum(part_sq_dev(a, g, h, m, tid), sh);
      mu = static_cast<T>(m);
      rs = rstd_of<T>(ss, g.n, a.eps);
      if (tid == 0) {
        if (mean) mean[grp] = mu;
        if (rstd) rstd[grp] = rs;
      }
    }
    apply_part(a, g, mu, rs, h, gamma, beta, out, tid);
  }
}

template <class T>
__global__ void __launch_bounds__(kGroupThreads)
    modulate_backward_groups_kernel(ModArgs a, const T* h, const T* gamma, const T* gout, const T* mean,
                                    const T* rstd, T* gh, T* ggamma, T* gbeta) {
  __shared__ double sh[kGroupThreads];
  const int tid = static_cast<int>(threadIdx.x);
  const bool need_sums = !a.given && gh != nullptr;
  for (int64_t grp = blockIdx.x; grp < a.groups; grp += gridDim.x) {
    const Group g = group_of(a, grp);
    const T mu = mean[grp], rs = rstd[grp];
    const Sums2 p = backward_part1(a, g, mu, rs, h, gamma, gout, gh, ggamma, gbeta, need_sums, tid);
    if (need_sums) {
      const double m_dx = block_sum(p.dx, sh) / static_cast<double>(g.n);
      const double m_dxx = block_sum(p.dxx, sh) / static_cast<double>(g.n);
      backward_part2(a, g, mu, rs, m_dx, m_dxx, h, gamma, gout, gh, tid);
    }
  }
}

// Without a norm the modulation is elementwise (gamma and beta are laid out like h).
template <class T>
__global__ void modulate_plain_kernel(int64_t n, bool one_plus, const T* h, const T* gamma, const T* beta, T* out) {
  for (int64_t i = blockIdx.x * static_cast<int64_t>(blockDim.x) + threadIdx.x; i < n;
       i += static_cast<int64_t>(blockDim.x) * gridDim.x)
    out[i] = h[i] * scale_of(one_plus, gamma[i]) + beta[i];
}
template <class T>
__global__ void modulate_plain_backward_kernel(int64_t n, bool one_plus, const T* h, const T* gamma, const T* gout,
                                               T* gh, T* ggamma, T* gbeta) {
  for (int64_t i = blockIdx.x * static_cast<int64_t>(blockDim.x) + threadIdx.x; i < n;
       i += static_cast<int64_t>(blockDim.x) * gridDim.x) {
    const T go = gout[i];
    if (ggamma) ggamma[i] = go * h[i];
    if (gbeta) gbeta[i] = go;
    if (gh) gh[i] = go * scale_of(one_plus, gamma[i]);
  }
}

// The host-side checks of the CPU kernel (same messages), plus the device table the kernels read.
void check_table(const char* op, const Segments& s) {
  SB_CHECK(s.count >= 0, "[{}] expected a non-negative segment count, got {}", op, s.count);
  SB_CHECK(s.count == 0 || (s.len != nullptr && s.start != nullptr), "[{}] expected host segment arrays, got null",
           op);
  SB_CHECK(s.count == 0 || (s.d_len != nullptr && s.d_start != nullptr),
           "[{}] expected device copies of the segment table (d_len, d_start), got null", op);
}
void check_modulate(const char* op, const ModulateDesc& d, const Segments& s) {
  check_table(op, s);
  SB_CHECK(d.channels >= 0, "[{}] expected a non-negative channel count, got {}", op, d.channels);
  SB_CHECK(d.norm == NormKind::None || d.norm == NormKind::Instance || d.norm == NormKind::Batch,
           "[{}] expected norm None, Instance or Batch, got {}", op, static_cast<int>(d.norm));
  SB_CHECK(d.eps >= 0.0, "[{}] expected eps >= 0, got {}", op, d.eps);
  for (int64_t k = 0; k < s.count; ++k)
    SB_CHECK(s.len[k] >= 1, "[{}] expected segment lengths >= 1, got {} for segment {}", op, s.len[k], k);
}
SegArgs device_table(const Segments& s) {
  SegArgs a;
  a.start = s.d_start;
  a.len = s.d_len;
  a.count = s.count;
  a.total = s.total;
  return a;
}
ModArgs mod_args(const ModulateDesc& d, const Segments& s) {
  ModArgs a;
  a.s = device_table(s);
  a.C = d.channels;
  a.batch = d.norm == NormKind::Batch;
  a.groups = a.batch ? (s.count > 0 ? d.channels : 0) : s.count * d.channels;
  a.one_plus = d.one_plus;
  a.given = d.use_given_stats;
  a.eps = d.eps;
  return a;
}

// ---- resampling -------------------------------------------------------------------------------------

// Where output frame j of a L_in -> L_out resampling reads: the CPU's tap (kernels/cpu/resample.cpp)
// operation for operation in double, so the taps are the same bits (no contraction: --fmad=false).
struct Tap {
  int64_t i0, i1;
  double w;  // weight of i1
};
__host__ __device__ inline Tap tap(int64_t j, int64_t L_in, int64_t L_out) {
  const double scale = static_cast<double>(L_in) / static_cast<double>(L_out);
  const double raw = scale * (static_cast<double>(j) + 0.5) - 0.5;
  const double src = (0.0 < raw) ? raw : 0.0;  // std::max(0.0, raw)
  int64_t i0 = static_cast<int64_t>(floor(src));
  if (i0 > L_in - 1) i0 = L_in - 1;
  const int64_t i1 = i0 + 1 < L_in - 1 ? i0 + 1 : L_in - 1;
  return {i0, i1, src - static_cast<double>(i0)};
}

// y at flat output element i (C x out.len[k] blocks at C * out.start[k]).
template <class T>
__host__ __device__ T resample_forward_at(int64_t i, int64_t C, const SegArgs& in, const SegArgs& out, const T* x) {
  const int64_t k = find_segment(out.start, out.count, i / C, 0);
  const int64_t Li = in.len[k], Lo = out.len[k];
  const int64_t local = i - C * out.start[k];
  const int64_t c = local / Lo, j = local % Lo;
  const T* xr = x + C * in.start[k] + c * Li;
  const Tap t = tap(j, Li, Lo);
  const T w1 = static_cast<T>(t.w);
  const T w0 = T(1) - w1;
  return w0 * xr[t.i0] + w1 * xr[t.i1];
}

// gx at flat input element i: the outputs j that read frame ii form one range [lo, ...) (i0(j) is
// non-decreasing); lo is the first j with i0(j) >= ii - 1 (the CPU's sweep pointer), found by bisection.
// Ascending j, (1-w) term before the w term: the CPU's additions in the CPU's order.
template <class T>
__host__ __device__ T resample_adjoint_at(int64_t i, int64_t C, const SegArgs& in, const SegArgs& out, const T* gy) {
  const int64_t k = find_segment(in.start, in.count, i / C, 0);
  const int64_t Li = in.len[k], Lo = out.len[k];
  const int64_t local = i - C * in.start[k];
  const int64_t c = local / Li, ii = local % Li;
  const T* gyr = gy + C * out.start[k] + c * Lo;
  int64_t lo = 0, hi = Lo;  // the answer lies in [lo, hi]
  while (lo < hi) {
    const int64_t mid = lo + (hi - lo) / 2;
    if (tap(mid, Li, Lo).i0 >= ii - 1) hi = mid;
    else lo = mid + 1;
  }
  T acc = T(0);
  for (int64_t j = lo; j < Lo; ++j) {
    const Tap t = tap(j, Li, Lo);
    if (t.i0 > ii) break;
    const T w1 = static_cast<T>(t.w);
    const T w0 = T(1) - w1;
    if (t.i0 == ii) acc += w0 * gyr[j];
    if (t.i1 == ii) acc += w1 * gyr[j];
  }
  return acc;
}

template <class T>
__global__ void resample_forward_kernel(int64_t n, int64_t C, SegArgs in, SegArgs out, const T* x, T* y) {
  for (int64_t i = blockIdx.x * static_cast<int64_t>(blockDim.x) + threadIdx.x; i < n;
       i += static_cast<int64_t>(blockDim.x) * gridDim.x)
    y[i] = resample_forward_at(i, C, in, out, x);
}
template <class T>
__global__ void resample_adjoint_kernel(int64_t n, int64_t C, SegArgs in, SegArgs out, const T* gy, T* gx) {
  for (int64_t i = blockIdx.x * static_cast<int64_t>(blockDim.x) + threadIdx.x; i < n;
       i += static_cast<int64_t>(blockDim.x) * gridDim.x)
    gx[i] = resample_adjoint_at(i, C, in, out, gy);
}

void check_resample(const char* op, int64_t C, const Segments& in, const Segments& out) {
  check_table(op, in);
  check_table(op, out);
  SB_CHECK(C >= 0, "[{}] expected a non-negative channel count, got {}", op, C);
  SB_CHECK(in.count == out.count, "[{}] expected as many output segments as input segments, got {} and {}", op,
           in.count, out.count);
  for (int64_t k = 0; k < in.count; ++k)
    SB_CHECK(in.len[k] >= 1 && out.len[k] >= 1, "[{}] expected segment lengths >= 1, got {} -> {} for segment {}",
             op, in.len[k], out.len[k], k);
}

// ---- reflect padding --------------------------------------------------------------------------------

// y at flat padded element i: segment k's (C x (L + 2 pad)) block starts at C * (start[k] + 2 pad k).
template <class T>
__host__ __device__ T pad_forward_at(int64_t i, int64_t C, const SegArgs& in, int64_t pad, const T* x) {
  const int64_t k = find_segment(in.start, in.count, i / C, 2 * pad);
  const int64_t L = in.len[k], Lp = L + 2 * pad;
  const int64_t local = i - C * (in.start[k] + 2 * pad * k);
  const int64_t c = local / Lp, t = local % Lp;
  return x[C * in.start[k] + c * L + mirror(t - pad, L)];
}

// gx at flat input element i: the padded frames that copy x[ii], in ascending padded position (the CPU's
// order): the left mirror pad - ii, the frame itself, the right mirror pad + 2 (L-1) - ii.
template <class T>
__host__ __device__ T pad_adjoint_at(int64_t i, int64_t C, const SegArgs& in, int64_t pad, const T* gy) {
  const int64_t k = find_segment(in.start, in.count, i / C, 0);
  const int64_t L = in.len[k], Lp = L + 2 * pad;
  const int64_t local = i - C * in.start[k];
  const int64_t c = local / L, ii = local % L;
  const T* gyr = gy + C * (in.start[k] + 2 * pad * k) + c * Lp;
  T acc = T(0);
  if (ii >= 1 && ii <= pad) acc += gyr[pad - ii];
  acc += gyr[pad + ii];
  if (ii <= L - 2 && ii >= L - 1 - pad) acc += gyr[pad + 2 * (L - 1) - ii];
  return acc;
}

template <class T>
__global__ void pad_forward_kernel(int64_t n, int64_t C, SegArgs in, int64_t pad, const T* x, T* y) {
  for (int64_t i = blockIdx.x * static_cast<int64_t>(blockDim.x) + threadIdx.x; i < n;
       i += static_cast<int64_t>(blockDim.x) * gridDim.x)
    y[i] = pad_forward_at(i, C, in, pad, x);
}
template <class T>
__global__ void pad_adjoint_kernel(int64_t n, int64_t C, SegArgs in, int64_t pad, const T* gy, T* gx) {
  for (int64_t i = blockIdx.x * static_cast<int64_t>(blockDim.x) + threadIdx.x; i < n;
       i += static_cast<int64_t>(blockDim.x) * gridDim.x)
    gx[i] = pad_adjoint_at(i, C, in, pad, gy);
}

void check_pad(const char* op, int64_t C, const Segments& in, int64_t pad) {
  check_table(op, in);
  SB_CHECK(C >= 0, "[{}] expected a non-negative channel count, got {}", op, C);
  SB_CHECK(pad >= 0, "[{}] expected a non-negative pad, got {}", op, pad);
  for (int64_t k = 0; k < in.count; ++k)
    SB_CHECK(in.len[k] >= pad + 1, "[{}] expected segment length >= pad + 1 = {}, got {} for segment {}", op,
             pad + 1, in.len[k], k);
}

// ---- segment sums and broadcast ---------------------------------------------------------------------

// Row (segment k, channel c) summed left to right in T, as the CPU.
template <class T>
__host__ __device__ T row_sum(int64_t C, const SegArgs& s, int64_t k, int64_t c, const T* x) {
  const int64_t L = s.len[k];
  const T* p = x + C * s.start[k] + c * L;
  T acc = T(0);
  for (int64_t t = 0; t < L; ++t) acc += p[t];
  return acc;
}
// Output r: per_segment y[k * C + c] = row_sum(k, c); else y[c] = the rows of channel c added in segment order.
template <class T>
__host__ __device__ T segment_sum_at(int64_t r, int64_t C, const SegArgs& s, bool per_segment, const T* x) {
  if (per_segment) return row_sum(C, s, r / C, r % C, x);
  T acc = T(0);
  for (int64_t k = 0; k < s.count; ++k) acc += row_sum(C, s, k, r, x);
  return acc;
}
template <class T>
__host__ __device__ T broadcast_at(int64_t i, int64_t C, const SegArgs& s, bool per_segment, const T* v) {
  const int64_t k = find_segment(s.start, s.count, i / C, 0);
  const int64_t c = (i - C * s.start[k]) / s.len[k];
  return per_segment ? v[k * C + c] : v[c];
}

template <class T>
__global__ void segment_sum_kernel(int64_t n, int64_t C, SegArgs s, bool per_segment, const T* x, T* y) {
  for (int64_t r = blockIdx.x * static_cast<int64_t>(blockDim.x) + threadIdx.x; r < n;
       r += static_cast<int64_t>(blockDim.x) * gridDim.x)
    y[r] = segment_sum_at(r, C, s, per_segment, x);
}
template <class T>
__global__ void broadcast_kernel(int64_t n, int64_t C, SegArgs s, bool per_segment, const T* v, T* x) {
  for (int64_t i = blockIdx.x * static_cast<int64_t>(blockDim.x) + threadIdx.x; i < n;
       i += static_cast<int64_t>(blockDim.x) * gridDim.x)
    x[i] = broadcast_at(i, C, s, per_segment, v);
}

void check_reduce(const char* op, int64_t C, const Segments& s) {
  check_table(op, s);
  SB_CHECK(C >= 0, "[{}] expected a non-negative channel count, got {}", op, C);
  for (int64_t k = 0; k < s.count; ++k)
    SB_CHECK(s.len[k] >= 0, "[{}] expected segment lengths >= 0, got {} for segment {}", op, s.len[k], k);
}

}  // namespace

// ---- entry points -----------------------------------------------------------------------------------

template <class T>
void modulate_forward(const ModulateDesc& d, const Segments& s, const T* h, const T* gamma, const T* beta, T* out,
                      T* mean, T* rstd) {
  check_modulate("modulate", d, s);
  const bool normed = d.norm != NormKind::None;
  if (normed && d.use_given_stats)
    SB_CHECK(mean != nullptr && rstd != nullptr, "[modulate] expected given mean and rstd, got null");
  if (!normed) {
    const int64_t n = d.channels * s.total;
    if (n == 0) return;
    modulate_plain_kernel<T><<<blocks_for(n), kThreads>>>(n, d.one_plus, h, gamma, beta, out);
    SB_CUDA_LAUNCH("modulate");
    return;
  }
  const ModArgs a = mod_args(d, s);
  if (a.groups == 0) return;  // no segments or no channels: nothing is written (as on the CPU)
  modulate_groups_kernel<T><<<blocks_for(a.groups, 1), kGroupThreads>>>(a, h, gamma, beta, out, mean, rstd);
  SB_CUDA_LAUNCH("modulate");
}

template <class T>
void modulate_backward(const ModulateDesc& d, const Segments& s, const T* h, const T* gamma, const T* gout,
                       const T* mean, const T* rstd, T* gh, T* ggamma, T* gbeta) {
  check_modulate("modulate_backward", d, s);
  const bool normed = d.norm != NormKind::None;
  if (normed)
    SB_CHECK(mean != nullptr && rstd != nullptr, "[modulate_backward] expected saved mean and rstd, got null");
  if (!gh && !ggamma && !gbeta) return;  // nothing asked for
  if (!normed) {
    const int64_t n = d.channels * s.total;
    if (n == 0) return;
    modulate_plain_backward_kernel<T><<<blocks_for(n), kThreads>>>(n, d.one_plus, h, gamma, gout, gh, ggamma, gbeta);
    SB_CUDA_LAUNCH("modulate_backward");
    return;
  }
  const ModArgs a = mod_args(d, s);
  if (a.groups == 0) return;
  modulate_backward_groups_kernel<T><<<blocks_for(a.groups, 1), kGroupThreads>>>(a, h, gamma, gout, mean, rstd, gh,
                                                                                 ggamma, gbeta);
  SB_CUDA_LAUNCH("modulate_backward");
}

template <class T>
void resample_linear_forward(int64_t C, const Segments& in, const Segments& out, const T* x, T* y) {
  check_resample("resample_linear", C, in, out);
  const int64_t n = C * out.total;
  if (n == 0) return;
  resample_forward_kernel<T><<<blocks_for(n), kThreads>>>(n, C, device_table(in), device_table(out), x, y);
  SB_CUDA_LAUNCH("resample_linear");
}

template <class T>
void resample_linear_adjoint(int64_t C, const Segments& in, const Segments& out, const T* gy, T* gx) {
  check_resample("resample_linear_adjoint", C, in, out);
  const int64_t n = C * in.total;
  if (n == 0) return;
  resample_adjoint_kernel<T><<<blocks_for(n), kThreads>>>(n, C, device_table(in), device_table(out), gy, gx);
  SB_CUDA_LAUNCH("resample_linear_adjoint");
}

template <class T>
void reflect_pad_forward(int64_t C, const Segments& in, int64_t pad, const T* x, T* y) {
  check_pad("reflect_pad", C, in, pad);
  const int64_t n = C * (in.total + 2 * pad * in.count);
  if (n == 0) return;
  pad_forward_kernel<T><<<blocks_for(n), kThreads>>>(n, C, device_table(in), pad, x, y);
  SB_CUDA_LAUNCH("reflect_pad");
}

template <class T>
void reflect_pad_adjoint(int64_t C, const Segments& in, int64_t pad, const T* gy, T* gx) {
  check_pad("reflect_pad_adjoint", C, in, pad);
  const int64_t n = C * in.total;
  if (n == 0) return;
  pad_adjoint_kernel<T><<<blocks_for(n), kThreads>>>(n, C, device_table(in), pad, gy, gx);
  SB_CUDA_LAUNCH("reflect_pad_adjoint");
}

template <class T>
void segment_channel_sum(int64_t C, const Segments& s, bool per_segment, const T* x, T* y) {
  check_reduce("segment_channel_sum", C, s);
  const int64_t n = per_segment ? s.count * C : C;
  if (n == 0) return;
  segment_sum_kernel<T><<<blocks_for(n), kThreads>>>(n, C, device_table(s), per_segment, x, y);
  SB_CUDA_LAUNCH("segment_channel_sum");
}

template <class T>
void segment_channel_broadcast(int64_t C, const Segments& s, bool per_segment, const T* v, T* x) {
  check_reduce("segment_channel_broadcast", C, s);
  const int64_t n = C * s.total;
  if (n == 0) return;
  broadcast_kernel<T><<<blocks_for(n), kThreads>>>(n, C, device_table(s), per_segment, v, x);
  SB_CUDA_LAUNCH("segment_channel_broadcast");
}

#define SB_RAGGED_INSTANTIATE(T)                                                                                 \
  template void modulate_forward<T>(const ModulateDesc&, const Segments&, const T*, const T*, const T*, T*, T*,  \
                                    T*);                                                                         \
  template void modulate_backward<T>(const ModulateDesc&, const Segments&, const T*, const T*, const T*,         \
                                     const T*, const T*, T*, T*, T*);                                            \
  template void resample_linear_forward<T>(int64_t, const Segments&, const Segments&, const T*, T*);             \
  template void resample_linear_adjoint<T>(int64_t, const Segments&, const Segments&, const T*, T*);             \
  template void reflect_pad_forward<T>(int64_t, const Segments&, int64_t, const T*, T*);                         \
  template void reflect_pad_adjoint<T>(int64_t, const Segments&, int64_t, const T*, T*);                         \
  template void segment_channel_sum<T>(int64_t, const Segments&, bool, const T*, T*);                            \
  template void segment_channel_broadcast<T>(int64_t, const Segments&, bool, const T*, T*);
SB_RAGGED_INSTANTIATE(float)
SB_RAGGED_INSTANTIATE(double)
#undef SB_RAGGED_INSTANTIATE

}  // namespace sb::kern::gpu
