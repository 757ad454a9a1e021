// The one helper header of the CUDA kernel families (every kernels/cuda/<family>.cu includes it): the
// launch check, grid sizing, the grid-stride loop and the one-thread-per-output map kernel, by-value
// shape/stride packs for strided kernels, the device segment table with its host-side check, and the
// segment lookup (segment_of, segment_element) and reflect index that match the CPU kernels'
// definitions (kernels/segments.h, kernels/pad.h). The index helpers are __host__ __device__ so a host
// program can drive a kernel's index logic. Checked through every family's cases of the parity table
// (tests/parity/parity_table.cpp).
#pragma once
#include <cuda_runtime.h>

#include <cstdint>

#include "base/check.h"
#include "kernels/cuda/profile.h"
#include "kernels/segments.h"

// Throws sb::Error "[op] CUDA error: ..." with file and line when a CUDA call fails.
#define SB_CUDA_CHECK(op, call)                                                                              \
  do {                                                                                                       \
    cudaError_t sb_err_ = (call);                                                                            \
    if (sb_err_ != cudaSuccess) SB_FAIL("[{}] CUDA error: {} ({})", op, cudaGetErrorString(sb_err_), #call); \
  } while (0)
// After a <<<...>>> launch: a bad configuration or an earlier asynchronous fault surfaces here; while the
// kernel profile is on (kernels/cuda/profile.h), the launch is also timed.
#define SB_CUDA_LAUNCH(op)                                                       \
  do {                                                                           \
    SB_CUDA_CHECK(op, cudaGetLastError());                                       \
    if (::sb::cuda::profile::g_on) ::sb::cuda::profile::on_launch(__FILE__, op); \
  } while (0)

namespace sb::kern::gpu {

// The stream every launch of this thread goes to: the per-thread default stream, or a side stream while a
// StreamFork (engine/stream_fork.h) has put this thread on one (kernels/cuda/runtime.cu).
cudaStream_t launch_stream();

constexpr int kThreads = 256;
constexpr int kMaxDims = 8;
constexpr int64_t kMaxGridX = 65535LL * 16;  // blocks along x at most (kernels grid-stride past it)

// Blocks for n independent items at `threads` per block (at least 1; capped, kernels grid-stride).
inline unsigned blocks_for(int64_t n, int threads = kThreads) {
  int64_t b = (n + threads - 1) / threads;
  if (b < 1) b = 1;
  if (b > kMaxGridX) b = kMaxGridX;
  return static_cast<unsigned>(b);
}

// The grid-stride loop over [0, n): for (int64_t i = first_index(); i < n; i += grid_step()).
__device__ inline int64_t first_index() { return static_cast<int64_t>(blockIdx.x) * blockDim.x + threadIdx.x; }
__device__ inline int64_t grid_step() { return static_cast<int64_t>(blockDim.x) * gridDim.x; }

// The kernel of an op that computes each output element on its own: out[i] = at(i) for i in [0, n),
// grid-stride. `at` is a small functor holding the op's arguments by value (pad.cu, resample.cu), with a
// __host__ __device__ operator() so a host program can evaluate the same element.
template <class T, class At>
__global__ void map_index_kernel(int64_t n, At at, T* out) {
  for (int64_t i = first_index(); i < n; i += grid_step()) out[i] = at(i);
}

// Launches map_index_kernel over n outputs (nothing for n == 0) and checks the launch under op's name.
template <class T, class At>
void launch_map_index(const char* op, int64_t n, const At& at, T* out) {
  if (n == 0) return;
  map_index_kernel<T, At><<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(n, at, out);
  SB_CUDA_LAUNCH(op);
}

// Shape and strides of a strided operand, passed by value to the kernel.
struct StridePack {
  int ndim = 0;
  int64_t shape[kMaxDims];
  int64_t stride[kMaxDims];
};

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

// The same with 32-bit index arithmetic (i and every extent below 2^31): a 64-bit division costs several
// times a 32-bit one, and the small elementwise kernels spend most of their time on the index.
__device__ inline int64_t strided_offset_narrow(const StridePack& p, uint32_t i) {
  int64_t off = 0;
  for (int d = p.ndim - 1; d >= 0; --d) {
    const uint32_t e = static_cast<uint32_t>(p.shape[d]);
    const uint32_t q = i % e;
    i /= e;
    off += static_cast<int64_t>(q) * p.stride[d];
  }
  return off;
}

// N operands of one elementwise launch over a shared shape, with dimensions merged where that changes no
// element's offset: size-1 dimensions dropped, and neighbours d, d+1 merged where every operand has
// stride[d] == stride[d+1] * shape[d+1]. Row-major order is kept, so linear index i still names the same
// element of each operand; two contiguous operands of one shape become one dimension.
template <int N>
struct Coalesced {
  int ndim = 0;
  int64_t shape[kMaxDims];
  int64_t stride[N][kMaxDims];
  StridePack pack(int k) const {
    StridePack p;
    p.ndim = ndim;
    for (int d = 0; d < ndim; ++d) {
      p.shape[d] = shape[d];
      p.stride[d] = stride[k][d];
    }
    return p;
  }
};

template <int N>
inline Coalesced<N> coalesce(const char* op, int ndim, const int64_t* shape, const int64_t* const (&strides)[N]) {
  SB_CHECK(ndim >= 0 && ndim <= kMaxDims, "[{}] CUDA kernels take at most {} dimensions, got {}", op, kMaxDims, ndim);
  Coalesced<N> c;
  for (int d = 0; d < ndim; ++d) {
    if (shape[d] == 1) continue;
    const int j = c.ndim;
    bool merge = j > 0;
    for (int k = 0; k < N && merge; ++k) {
      const int64_t s = strides[k] ? strides[k][d] : 0;
      merge = c.stride[k][j - 1] == s * shape[d];
    }
    if (merge) {
      c.shape[j - 1] *= shape[d];
      for (int k = 0; k < N; ++k) c.stride[k][j - 1] = strides[k] ? strides[k][d] : 0;
      continue;
    }
    c.shape[j] = shape[d];
    for (int k = 0; k < N; ++k) c.stride[k][j] = strides[k] ? strides[k][d] : 0;
    ++c.ndim;
  }
  return c;
}

// ---- ragged segments ----------------------------------------------------------------------------------

// The device segment table, by value (the arrays are Segments::d_start / d_len).
struct SegArgs {
  const int64_t* start = nullptr;  // device
  const int64_t* len = nullptr;    // device
  int64_t count = 0;
  int64_t total = 0;
};

inline SegArgs device_table(const Segments& s) {
  SegArgs a;
  a.start = s.d_start;
  a.len = s.d_len;
  a.count = s.count;
  a.total = s.total;
  return a;
}

// The host-side checks of a segment table a kernel launch relies on: the host arrays size the launch,
// the device copies are what the kernels read.
inline void check_device_table(const char* op, const Segments& s) {
  SB_CHECK(s.count >= 0, "[{}] expected a non-negative segment count, got {}", op, s.count);
  SB_CHECK(s.count == 0 || (s.len != nullptr && s.start != nullptr), "[{}] expected host segment arrays, got null", op);
  SB_CHECK(s.count == 0 || (s.d_len != nullptr && s.d_start != nullptr),
           "[{}] expected device copies of the segment table (d_len, d_start), got null", op);
}

// The segment holding frame f: the last k with start[k] + extra * k <= f (binary search). extra = 0 is
// the plain table (start[k] <= f); extra = 2 pad finds the padded segment of pad.h's layout. With empty
// segments the last of equal starts is the one holding f.
__host__ __device__ inline int64_t segment_of(const int64_t* start, int64_t count, int64_t f, int64_t extra = 0) {
  int64_t lo = 0, hi = count - 1;
  while (lo < hi) {
    const int64_t mid = lo + (hi - lo + 1) / 2;
    if (start[mid] + extra * mid <= f)
      lo = mid;
    else
      hi = mid - 1;
  }
  return lo;
}

// Where flat element i of a ragged layout lies: segment k, channel c, frame t. Segment k is a
// (C x (len[k] + extra)) block at C * (start[k] + extra * k): extra = 0 is the plain layout
// (kernels/segments.h), extra = 2 pad the padded one of kernels/pad.h.
struct SegElement {
  int64_t k, c, t;
};
__host__ __device__ inline SegElement segment_element(const SegArgs& s, int64_t C, int64_t i, int64_t extra = 0) {
  const int64_t k = segment_of(s.start, s.count, i / C, extra);
  const int64_t L = s.len[k] + extra, local = i - C * (s.start[k] + extra * k);
  return {k, local / L, local % L};
}

// Reflect index into [0, L): x[-m] = x[m], x[L-1+m] = x[L-1-m] (valid for |overhang| <= L-1).
__host__ __device__ inline int64_t reflect_index(int64_t t, int64_t L) {
  if (t < 0) return -t;
  if (t >= L) return 2 * (L - 1) - t;
  return t;
}

}  // namespace sb::kern::gpu
