// CUDA twin of the gradient-penalty seed (kernels/gradient_penalty.h; CPU reference
// kernels/cpu/gradient_penalty.cpp): one block per segment; a thread per frame (strided) computes the
// norm over C channels ascending, writes the seed column, and keeps its (||g_t|| - 1)^2 sum; a fixed
// tree in shared memory gives the segment's penalty (no atomics, so a call repeats its bits). Checked
// against the CPU kernel by tests/parity/parity_table.cpp (tag [cuda]).
#include <cuda_runtime.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/gradient_penalty.h"

namespace sb::kern::gpu {
namespace {

constexpr int kGpThreads = 256;  // threads of a penalty block (a power of two)

template <class T>
struct PenaltyArgs {
  SegArgs s;
  int64_t C;
  const T* g;
  const T* coef;
  T* penalty;
  T* seed;
  bool weighted;  // penalty[k] * coef[k]
};

// Frame t of segment k: writes the seed column (when requested) and returns (||g_t|| - 1)^2.
template <class T>
__host__ __device__ inline T penalty_point(const PenaltyArgs<T>& a, int64_t k, int64_t t) {
  const int64_t L = a.s.len[k];
  const T* gk = a.g + a.C * a.s.start[k] + t;
  T sq = T(0);
  for (int64_t c = 0; c < a.C; ++c) sq = sq + gk[c * L] * gk[c * L];
#ifdef __CUDA_ARCH__
  const T nrm = sqrt(sq);
#else
  const T nrm = std::sqrt(sq);
#endif
  if (a.seed) {
    const T c2 = a.coef[k] * (T(2) / static_cast<T>(L));
    const T scale = nrm > T(0) ? c2 * (nrm - T(1)) / nrm : T(0);
    T* out = a.seed + a.C * a.s.start[k] + t;
    for (int64_t c = 0; c < a.C; ++c) out[c * L] = scale * gk[c * L];
  }
  return (nrm - T(1)) * (nrm - T(1));
}

template <class T>
__host__ __device__ inline T penalty_partial(const PenaltyArgs<T>& a, int64_t k, int64_t tid, int64_t nth) {
  T acc = T(0);
  for (int64_t t = tid; t < a.s.len[k]; t += nth) acc = acc + penalty_point(a, k, t);
  return acc;
}

template <class T>
__global__ void __launch_bounds__(kGpThreads) penalty_kernel(PenaltyArgs<T> a) {
  __shared__ T red[kGpThreads];
  const int64_t tid = threadIdx.x;
  for (int64_t k = blockIdx.x; k < a.s.count; k += gridDim.x) {
    red[tid] = penalty_partial(a, k, tid, kGpThreads);
    __syncthreads();
    for (int64_t half = kGpThreads / 2; half > 0; half /= 2) {
      if (tid < half) red[tid] = red[tid] + red[tid + half];
      __syncthreads();
    }
    if (tid == 0 && a.penalty) {
      const T pk = red[0] / static_cast<T>(a.s.len[k]);
      a.penalty[k] = a.weighted ? pk * a.coef[k] : pk;
    }
    __syncthreads();
  }
}

}  // namespace

template <class T>
void gradient_penalty_seed(int64_t C, const Segments& s, const T* g, const T* coef, bool weighted, T* penalty,
                           T* seed) {
  check_gradient_penalty_args(C, s, g, coef, weighted, seed);
  if (s.count == 0) return;
  SB_CHECK(
      s.d_len != nullptr && s.d_start != nullptr,
      "[skeleton_conv] gradient_penalty_seed expected device copies of the segment table (d_len, d_start), got null");
  if (!penalty && !seed) return;
  const PenaltyArgs<T> a{device_table(s), C, g, coef, penalty, seed, weighted};
  penalty_kernel<T><<<static_cast<unsigned>(std::min<int64_t>(s.count, kMaxGridX)), kGpThreads, 0,
                      ::sb::kern::gpu::launch_stream()>>>(a);
  SB_CUDA_LAUNCH("skeleton_conv");
}

SB_INSTANTIATE_GPU_KERNELS(SB_GRADIENT_PENALTY_KERNELS)

}  // namespace sb::kern::gpu
