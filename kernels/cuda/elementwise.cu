// CUDA twins of the elementwise, copy and conversion kernels (kernels/elementwise.h, CPU reference
// kernels/cpu/elementwise.cpp), plus fill and count_nonfinite.
// One thread per output element in grid-stride loops; each element is computed once with the CPU's
// formula (no fused multiply-add: built with --fmad=false), so only the device's exp/log/tanh/pow may
// round differently from the host's. count_nonfinite sums integer per-block partials in block order.
// Checked against the CPU kernels by tests/parity/parity_table.cpp (tag [cuda]).
#include <cuda_runtime.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/elementwise.h"
#include "kernels/elementwise_formulas.h"

namespace sb::kern::gpu {

namespace {

__device__ inline bool d_finite(float x) { return isfinite(x); }
__device__ inline bool d_finite(double x) { return isfinite(x); }

int64_t numel_of(int ndim, const int64_t* shape) {
  int64_t n = 1;
  for (int d = 0; d < ndim; ++d) n *= shape[d];
  return n;
}

template <class T>
__global__ void unary_kernel(UnaryOp op, int64_t n, const T* x, T* y, T p) {
  for (int64_t i = first_index(); i < n; i += grid_step()) y[i] = apply_unary(op, x[i], p);
}

// The strided kernels below take their operands' packs after coalesce() and an index mode: kLinear
// (at most one dimension left: offset = i * stride, no division), kNarrow (32-bit index arithmetic, n <
// 2^31) or kWide. The element each thread computes, and so every result bit, is the same in all modes.
enum IndexMode { kLinear, kNarrow, kWide };

template <int M>
__device__ inline int64_t offset_of(const StridePack& p, int64_t i) {
  if (M == kLinear) return p.ndim == 0 ? 0 : i * p.stride[0];
  if (M == kNarrow) return strided_offset_narrow(p, static_cast<uint32_t>(i));
  return strided_offset(p, i);
}

// out[i] (contiguous) = op(a at its strided offset of i, b likewise); pa/pb share the shape.
template <class T, int M>
__global__ void binary_kernel(BinaryOp op, int64_t n, StridePack pa, const T* a, StridePack pb, const T* b, T* out) {
  for (int64_t i = first_index(); i < n; i += grid_step())
    out[i] = apply_binary(op, a[offset_of<M>(pa, i)], b[offset_of<M>(pb, i)]);
}

template <class T, int M>
__global__ void where_kernel(int64_t n, StridePack pm, const T* mask, StridePack pa, const T* a, StridePack pb,
                             const T* b, T* out) {
  for (int64_t i = first_index(); i < n; i += grid_step())
    out[i] = mask[offset_of<M>(pm, i)] != T(0) ? a[offset_of<M>(pa, i)] : b[offset_of<M>(pb, i)];
}

template <class T, int M>
__global__ void copy_strided_kernel(int64_t n, StridePack ps, const T* src, T* dst) {
  for (int64_t i = first_index(); i < n; i += grid_step()) dst[i] = src[offset_of<M>(ps, i)];
}

// The index mode of n elements whose coalesced packs have `ndim` dimensions.
int index_mode(int ndim, int64_t n) {
  if (ndim <= 1) return kLinear;
  return n < (int64_t(1) << 31) ? kNarrow : kWide;
}

// Launches kernel<M> for the mode chosen at run time.
#define SB_LAUNCH_BY_MODE(mode, KERNEL, T, GRID, ...)                                             \
  do {                                                                                            \
    switch (mode) {                                                                               \
      case kLinear:                                                                               \
        KERNEL<T, kLinear><<<GRID, kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(__VA_ARGS__); \
        break;                                                                                    \
      case kNarrow:                                                                               \
        KERNEL<T, kNarrow><<<GRID, kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(__VA_ARGS__); \
        break;                                                                                    \
      default:                                                                                    \
        KERNEL<T, kWide><<<GRID, kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(__VA_ARGS__);   \
        break;                                                                                    \
    }                                                                                             \
  } while (0)

// t runs over the source block (outer, n_src, inner): o = t / (n_src inner), r = t % (n_src inner);
// the destination row of o starts at (o n_dst + dst_off) inner.
template <class T>
__global__ void copy_into_axis_kernel(int64_t total, int64_t n_src, int64_t inner, const T* src, int64_t n_dst,
                                      int64_t dst_off, T* dst) {
  const int64_t block = n_src * inner;
  for (int64_t t = first_index(); t < total; t += grid_step()) {
    const int64_t o = t / block, r = t % block;
    dst[(o * n_dst + dst_off) * inner + r] = src[t];
  }
}

template <class S, class D>
__global__ void convert_kernel(int64_t n, const S* src, D* dst) {
  for (int64_t i = first_index(); i < n; i += grid_step()) dst[i] = static_cast<D>(src[i]);
}

template <class T>
__global__ void fill_kernel(int64_t n, T* dst, T v) {
  for (int64_t i = first_index(); i < n; i += grid_step()) dst[i] = v;
}

// Sums kThreads per-thread values of a block in shared memory (a fixed tree); thread 0 gets the total.
__device__ inline int64_t block_sum(int64_t v, int64_t* sh) {
  sh[threadIdx.x] = v;
  __syncthreads();
  for (int s = kThreads / 2; s > 0; s >>= 1) {
    if (static_cast<int>(threadIdx.x) < s) sh[threadIdx.x] += sh[threadIdx.x + s];
    __syncthreads();
  }
  return sh[0];
}

// Stage 1: partial[block] = the non-finite count of the block's grid-stride share of x.
template <class T>
__global__ void count_nonfinite_partial(int64_t n, const T* x, int64_t* partial) {
  __shared__ int64_t sh[kThreads];
  int64_t c = 0;
  for (int64_t i = first_index(); i < n; i += grid_step()) c += d_finite(x[i]) ? 0 : 1;
  const int64_t total = block_sum(c, sh);
  if (threadIdx.x == 0) partial[blockIdx.x] = total;
}

// Stage 2 (one block): *out = the sum of the nb partials.
__global__ void count_nonfinite_total(int64_t nb, const int64_t* partial, int64_t* out) {
  __shared__ int64_t sh[kThreads];
  int64_t c = 0;
  for (int64_t i = threadIdx.x; i < nb; i += blockDim.x) c += partial[i];
  const int64_t total = block_sum(c, sh);
  if (threadIdx.x == 0) *out = total;
}

// Scratch device memory freed on every path (also when a check throws).
struct DeviceScratch {
  void* p = nullptr;
  ~DeviceScratch() {
    if (p) cudaFree(p);
  }
};

}  // namespace

template <class T>
void unary(UnaryOp op, int64_t n, const T* x, T* y, double p) {
  if (n <= 0) return;
  unary_kernel<T><<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(op, n, x, y, static_cast<T>(p));
  SB_CUDA_LAUNCH("unary");
}

template <class T>
void binary(BinaryOp op, int ndim, const int64_t* shape, const T* a, const int64_t* sa, const T* b, const int64_t* sb,
            T* out) {
  const int64_t n = numel_of(ndim, shape);
  if (n <= 0) return;
  const auto c = coalesce<2>("binary", ndim, shape, {sa, sb});
  const StridePack pa = c.pack(0), pb = c.pack(1);
  SB_LAUNCH_BY_MODE(index_mode(c.ndim, n), binary_kernel, T, blocks_for(n), op, n, pa, a, pb, b, out);
  SB_CUDA_LAUNCH("binary");
}

template <class T>
void where(int ndim, const int64_t* shape, const T* mask, const int64_t* sm, const T* a, const int64_t* sa, const T* b,
           const int64_t* sb, T* out) {
  const int64_t n = numel_of(ndim, shape);
  if (n <= 0) return;
  const auto c = coalesce<3>("where", ndim, shape, {sm, sa, sb});
  const StridePack pm = c.pack(0), pa = c.pack(1), pb = c.pack(2);
  SB_LAUNCH_BY_MODE(index_mode(c.ndim, n), where_kernel, T, blocks_for(n), n, pm, mask, pa, a, pb, b, out);
  SB_CUDA_LAUNCH("where");
}

template <class T>
void copy_strided(int ndim, const int64_t* shape, const T* src, const int64_t* ss, T* dst) {
  const int64_t n = numel_of(ndim, shape);
  if (n <= 0) return;
  const auto c = coalesce<1>("copy_strided", ndim, shape, {ss});
  const StridePack ps = c.pack(0);
  SB_LAUNCH_BY_MODE(index_mode(c.ndim, n), copy_strided_kernel, T, blocks_for(n), n, ps, src, dst);
  SB_CUDA_LAUNCH("copy_strided");
}

template <class T>
void copy_into_axis(int64_t outer, int64_t n_src, int64_t inner, const T* src, int64_t n_dst, int64_t dst_off, T* dst) {
  SB_CHECK(dst_off >= 0 && dst_off + n_src <= n_dst, "[copy_into_axis] block [{}, {}) outside an axis of {}", dst_off,
           dst_off + n_src, n_dst);
  const int64_t total = outer * n_src * inner;
  if (total <= 0) return;
  copy_into_axis_kernel<T><<<blocks_for(total), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(
      total, n_src, inner, src, n_dst, dst_off, dst);
  SB_CUDA_LAUNCH("copy_into_axis");
}

template <class T>
void convert(int64_t n, const T* src, other_float_t<T>* dst) {
  if (n <= 0) return;
  convert_kernel<T, other_float_t<T>><<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(n, src, dst);
  SB_CUDA_LAUNCH("convert");
}

template <class T>
void fill(int64_t n, T* dst, double v) {
  if (n <= 0) return;
  fill_kernel<T><<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(n, dst, static_cast<T>(v));
  SB_CUDA_LAUNCH("fill");
}

template <class T>
int64_t count_nonfinite(int64_t n, const T* x) {
  if (n <= 0) return 0;
  const unsigned nb = std::min<unsigned>(blocks_for(n), 1024u);
  DeviceScratch scratch;  // nb partials, then the total
  SB_CUDA_CHECK("count_nonfinite", cudaMalloc(&scratch.p, (nb + 1) * sizeof(int64_t)));
  int64_t* partial = static_cast<int64_t*>(scratch.p);
  count_nonfinite_partial<T><<<nb, kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(n, x, partial);
  SB_CUDA_LAUNCH("count_nonfinite");
  count_nonfinite_total<<<1, kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(nb, partial, partial + nb);
  SB_CUDA_LAUNCH("count_nonfinite");
  int64_t bad = 0;
  SB_CUDA_CHECK("count_nonfinite",
                cudaMemcpyAsync(&bad, partial + nb, sizeof(int64_t), cudaMemcpyDeviceToHost, launch_stream()));
  SB_CUDA_CHECK("count_nonfinite", cudaStreamSynchronize(launch_stream()));
  return bad;
}

#undef SB_LAUNCH_BY_MODE

SB_INSTANTIATE_GPU_KERNELS(SB_ELEMENTWISE_KERNELS)

}  // namespace sb::kern::gpu
