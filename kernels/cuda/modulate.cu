// CUDA twins of the id-map modulation kernels (kernels/modulate.h; CPU reference kernels/cpu/modulate.cpp),
// forward and backward. The CPU kernel is the reference and the contract.
// Design: the element-level work is written as __host__ __device__ functions of the group and thread
// index, so a host program can drive the same code over every index; the __global__ kernels only loop
// over those indices.
// - With a norm: one block of kGroupThreads per normalisation group (Instance: a (segment, channel) row;
//   Batch: a channel over all segments and frames). Thread tid owns the group's frames
//   e = tid, tid + kGroupThreads, ...; its double partial sums are combined by a fixed shared-memory tree,
//   so the bits repeat run to run (they may differ from the CPU's sequential sum in the last place).
// - Without a norm, modulation is elementwise (one thread per element, grid-stride).
// No floating-point atomics. Checked by tests/parity/parity_table.cpp (parity with the CPU).
#include <cmath>
#include <cstdint>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/modulate.h"

namespace sb::kern::gpu {
namespace {

// Threads per normalisation-group block; a power of two (the reduction tree halves it).
constexpr int kGroupThreads = 256;
static_assert((kGroupThreads & (kGroupThreads - 1)) == 0, "kGroupThreads must be a power of two");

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
  const int64_t k = segment_of(a.s.start, a.s.count, e);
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
    modulate_backward_groups_kernel(ModArgs a, const T* h, const T* gamma, const T* gout, const T* mean, const T* rstd,
                                    T* gh, T* ggamma, T* gbeta) {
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
  for (int64_t i = first_index(); i < n; i += grid_step()) out[i] = h[i] * scale_of(one_plus, gamma[i]) + beta[i];
}
template <class T>
__global__ void modulate_plain_backward_kernel(int64_t n, bool one_plus, const T* h, const T* gamma, const T* gout,
                                               T* gh, T* ggamma, T* gbeta) {
  for (int64_t i = first_index(); i < n; i += grid_step()) {
    const T go = gout[i];
    if (ggamma) ggamma[i] = go * h[i];
    if (gbeta) gbeta[i] = go;
    if (gh) gh[i] = go * scale_of(one_plus, gamma[i]);
  }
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

}  // namespace

template <class T>
void modulate_forward(const ModulateDesc& d, const Segments& s, const T* h, const T* gamma, const T* beta, T* out,
                      T* mean, T* rstd) {
  check_device_table("modulate", s);
  check_modulate_args("modulate", d, s);
  const bool normed = d.norm != NormKind::None;
  if (normed && d.use_given_stats)
    SB_CHECK(mean != nullptr && rstd != nullptr, "[modulate] expected given mean and rstd, got null");
  if (!normed) {
    const int64_t n = d.channels * s.total;
    if (n == 0) return;
    modulate_plain_kernel<T>
        <<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(n, d.one_plus, h, gamma, beta, out);
    SB_CUDA_LAUNCH("modulate");
    return;
  }
  const ModArgs a = mod_args(d, s);
  if (a.groups == 0) return;  // no segments or no channels: nothing is written (as on the CPU)
  modulate_groups_kernel<T><<<blocks_for(a.groups, 1), kGroupThreads, 0, ::sb::kern::gpu::launch_stream()>>>(
      a, h, gamma, beta, out, mean, rstd);
  SB_CUDA_LAUNCH("modulate");
}

template <class T>
void modulate_backward(const ModulateDesc& d, const Segments& s, const T* h, const T* gamma, const T* gout,
                       const T* mean, const T* rstd, T* gh, T* ggamma, T* gbeta) {
  check_device_table("modulate_backward", s);
  check_modulate_args("modulate_backward", d, s);
  const bool normed = d.norm != NormKind::None;
  if (normed)
    SB_CHECK(mean != nullptr && rstd != nullptr, "[modulate_backward] expected saved mean and rstd, got null");
  if (!gh && !ggamma && !gbeta) return;  // nothing asked for
  if (!normed) {
    const int64_t n = d.channels * s.total;
    if (n == 0) return;
    modulate_plain_backward_kernel<T><<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(
        n, d.one_plus, h, gamma, gout, gh, ggamma, gbeta);
    SB_CUDA_LAUNCH("modulate_backward");
    return;
  }
  const ModArgs a = mod_args(d, s);
  if (a.groups == 0) return;
  modulate_backward_groups_kernel<T><<<blocks_for(a.groups, 1), kGroupThreads, 0, ::sb::kern::gpu::launch_stream()>>>(
      a, h, gamma, gout, mean, rstd, gh, ggamma, gbeta);
  SB_CUDA_LAUNCH("modulate_backward");
}

SB_INSTANTIATE_GPU_KERNELS(SB_MODULATE_KERNELS)

}  // namespace sb::kern::gpu
