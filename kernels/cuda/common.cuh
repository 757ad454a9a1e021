// Shared device-side helpers of the CUDA kernel families (kernels/cuda/*.cu): the launch check, grid
// sizing, by-value shape/stride packs for strided kernels, segment lookup and reflect indexing that
// match the CPU kernels' definitions (kernels/segments.h, kernels/pad.h).
#pragma once
#include <cuda_runtime.h>

#include <cstdint>

#include "kernels/check.h"
#include "kernels/segments.h"

// Throws sb::Error "[op] CUDA error: ..." with file and line when a CUDA call fails.
#define SB_CUDA_CHECK(op, call)                                                                  \
  do {                                                                                           \
    cudaError_t sb_err_ = (call);                                                                \
    if (sb_err_ != cudaSuccess) SB_FAIL("[{}] CUDA error: {} ({})", op, cudaGetErrorString(sb_err_), #call); \
  } while (0)
// After a <<<...>>> launch: a bad configuration or an earlier asynchronous fault surfaces here.
#define SB_CUDA_LAUNCH(op) SB_CUDA_CHECK(op, cudaGetLastError())

namespace sb::kern::gpu {

constexpr int kThreads = 256;
constexpr int kMaxDims = 8;

// Blocks for n independent items at kThreads per block (at least 1; capped, kernels grid-stride).
inline unsigned blocks_for(int64_t n, int threads = kThreads) {
  int64_t b = (n + threads - 1) / threads;
  if (b < 1) b = 1;
  if (b > 65535LL * 16) b = 65535LL * 16;
  return static_cast<unsigned>(b);
}

// Shape and strides of a strided operand, passed by value to the kernel.
struct StridePack {
  int ndim = 0;
  int64_t shape[kMaxDims];
  int64_t stride[kMaxDims];
};

inline StridePack make_pack(const char* op, int ndim, const int64_t* shape, const int64_t* strides) {
  SB_CHECK(ndim >= 0 && ndim <= kMaxDims, "[{}] CUDA kernels take at most {} dimensions, got {}", op, kMaxDims, ndim);
  StridePack p;
  p.ndim = ndim;
  for (int i = 0; i < ndim; ++i) {
    p.shape[i] = shape[i];
    p.stride[i] = strides ? strides[i] : 0;
  }
  return p;
}

// Element offset of linear (row-major) index i of `shape` under `stride`.
__device__ inline int64_t strided_offset(const StridePack& p, int64_t i) {
  int64_t off = 0;
  for (int d = p.ndim - 1; d >= 0; --d) {
    const int64_t q = i % p.shape[d];
    i /= p.shape[d];
    off += q * p.stride[d];
  }
  return off;
}

// The segment holding frame f (0 <= f < total): the last k with d_start[k] <= f (binary search).
__device__ inline int64_t segment_of(const int64_t* d_start, int64_t count, int64_t f) {
  int64_t lo = 0, hi = count - 1;
  while (lo < hi) {
    const int64_t mid = (lo + hi + 1) / 2;
    if (d_start[mid] <= f) lo = mid; else hi = mid - 1;
  }
  return lo;
}

// Reflect index into [0, L): x[-m] = x[m], x[L-1+m] = x[L-1-m] (valid for |overhang| <= L-1).
__device__ inline int64_t reflect_index(int64_t t, int64_t L) {
  if (t < 0) return -t;
  if (t >= L) return 2 * (L - 1) - t;
  return t;
}

}  // namespace sb::kern::gpu
