// CUDA twins of the gathers, scatter-adds, cross product and batched GEMM (kernels/index_linalg.h; CPU
// reference kernels/cpu/index_linalg.cpp). Determinism without atomics: index_add has each output
// element gather its sources in ascending j; matmul accumulates each output in ascending k through
// shared-memory tiles. Built with --fmad=false.
// Checked against the CPU kernels by tests/parity/parity_table.cpp (tag [cuda]).
#include <cuda_runtime.h>
#include <math_constants.h>

#include <algorithm>
#include <cstdint>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/index_linalg.h"

namespace sb::kern::gpu {

namespace {

constexpr int kTile = 16;  // matmul tile edge (kTile x kTile threads per block)

__device__ inline int64_t d_min(int64_t a, int64_t b) { return a < b ? a : b; }
__device__ inline float d_nan(float) { return CUDART_NAN_F; }
__device__ inline double d_nan(double) { return CUDART_NAN; }

// ---- gathers, scatter-adds, cross product ---------------------------------------------------------------

// t over y (outer, n_idx, inner): y[o, j, i] = x[o, idx[j], i]; an index outside [0, n_in) gives NaN.
template <class T>
__global__ void index_select_kernel(int64_t outer, int64_t n_in, int64_t inner, const int64_t* idx, int64_t n_idx,
                                    const T* x, T* y) {
  const int64_t total = outer * n_idx * inner;
  for (int64_t t = first_index(); t < total; t += grid_step()) {
    const int64_t o = t / (n_idx * inner), rem = t % (n_idx * inner);
    const int64_t j = rem / inner, i = rem % inner;
    const int64_t s = idx[j];
    y[t] = (s >= 0 && s < n_in) ? x[(o * n_in + s) * inner + i] : d_nan(T(0));
  }
}

// t over y (outer, n_out, inner): y[o, q, i] = sum over j ascending with idx[j] == q of x[o, j, i]
// (indices outside [0, n_out) match no output).
template <class T>
__global__ void index_add_kernel(int64_t outer, int64_t n_out, int64_t inner, const int64_t* idx, int64_t n_idx,
                                 const T* x, T* y) {
  const int64_t total = outer * n_out * inner;
  for (int64_t t = first_index(); t < total; t += grid_step()) {
    const int64_t o = t / (n_out * inner), rem = t % (n_out * inner);
    const int64_t q = rem / inner, i = rem % inner;
    const T* px = x + o * n_idx * inner + i;
    T acc = T(0);
    for (int64_t j = 0; j < n_idx; ++j)
      if (idx[j] == q) acc += px[j * inner];
    y[t] = acc;
  }
}

// One thread per (o, i) of the (outer, 3, inner) layout.
template <class T>
__global__ void cross3_kernel(int64_t outer, int64_t inner, const T* a, const T* b, T* c) {
  for (int64_t oi = first_index(); oi < outer * inner; oi += grid_step()) {
    const int64_t o = oi / inner, i = oi % inner;
    const T* pa = a + o * 3 * inner + i;
    const T* pb = b + o * 3 * inner + i;
    T* pc = c + o * 3 * inner + i;
    const T a0 = pa[0], a1 = pa[inner], a2 = pa[2 * inner];
    const T b0 = pb[0], b1 = pb[inner], b2 = pb[2 * inner];
    pc[0] = a1 * b2 - a2 * b1;
    pc[inner] = a2 * b0 - a0 * b2;
    pc[2 * inner] = a0 * b1 - a1 * b0;
  }
}

// ---- batched GEMM ------------------------------------------------------------------------------------

// Block (kTile, kTile) computes the kTile x kTile tile (tm, tn) of batch item bi: thread (ty, tx) owns
// c[row = tm kTile + ty][col = tn kTile + tx]. Tiles of a and b pass through shared memory; each
// output adds a[row][kk] b[kk][col] for kk = 0, 1, ..., k-1 in order. Every loop bound depends only on
// the block, so all threads of a block meet the same __syncthreads.
template <class T>
__global__ void matmul_kernel(int64_t batch, int64_t m, int64_t k, int64_t n, const T* a, const T* b, T* c) {
  __shared__ T as[kTile][kTile];
  __shared__ T bs[kTile][kTile];
  const int tx = threadIdx.x, ty = threadIdx.y;
  const int64_t tiles_m = (m + kTile - 1) / kTile, tiles_n = (n + kTile - 1) / kTile;
  for (int64_t bi = blockIdx.z; bi < batch; bi += gridDim.z) {
    const T* A = a + bi * m * k;
    const T* B = b + bi * k * n;
    T* C = c + bi * m * n;
    for (int64_t tm = blockIdx.y; tm < tiles_m; tm += gridDim.y) {
      for (int64_t tn = blockIdx.x; tn < tiles_n; tn += gridDim.x) {
        const int64_t row = tm * kTile + ty, col = tn * kTile + tx;
        T acc = T(0);
        for (int64_t k0 = 0; k0 < k; k0 += kTile) {
          as[ty][tx] = (row < m && k0 + tx < k) ? A[row * k + k0 + tx] : T(0);
          bs[ty][tx] = (k0 + ty < k && col < n) ? B[(k0 + ty) * n + col] : T(0);
          __syncthreads();
          const int kk_end = static_cast<int>(d_min(kTile, k - k0));
          for (int kk = 0; kk < kk_end; ++kk) acc += as[ty][kk] * bs[kk][tx];
          __syncthreads();
        }
        if (row < m && col < n) C[row * n + col] = acc;
      }
    }
  }
}

}  // namespace

template <class T>
void index_select(int64_t outer, int64_t n_in, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y) {
  const int64_t total = outer * n_idx * inner;
  if (total <= 0) return;
  index_select_kernel<T>
      <<<blocks_for(total), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(outer, n_in, inner, idx, n_idx, x, y);
  SB_CUDA_LAUNCH("index_select");
}

template <class T>
void index_add(int64_t outer, int64_t n_out, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y) {
  const int64_t total = outer * n_out * inner;
  if (total <= 0) return;
  index_add_kernel<T>
      <<<blocks_for(total), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(outer, n_out, inner, idx, n_idx, x, y);
  SB_CUDA_LAUNCH("index_add");
}

template <class T>
void cross3(int64_t outer, int64_t inner, const T* a, const T* b, T* c) {
  if (outer * inner <= 0) return;
  cross3_kernel<T><<<blocks_for(outer * inner), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(outer, inner, a, b, c);
  SB_CUDA_LAUNCH("cross3");
}

template <class T>
void matmul(int64_t batch, int64_t m, int64_t k, int64_t n, const T* a, const T* b, T* c) {
  if (batch <= 0 || m <= 0 || n <= 0) return;
  const int64_t tiles_m = (m + kTile - 1) / kTile, tiles_n = (n + kTile - 1) / kTile;
  const dim3 grid(static_cast<unsigned>(std::min<int64_t>(tiles_n, kMaxGridX)),
                  static_cast<unsigned>(std::min<int64_t>(tiles_m, 65535)),
                  static_cast<unsigned>(std::min<int64_t>(batch, 65535)));
  const dim3 block(kTile, kTile);
  matmul_kernel<T><<<grid, block, 0, ::sb::kern::gpu::launch_stream()>>>(batch, m, k, n, a, b, c);
  SB_CUDA_LAUNCH("matmul");
}

SB_INSTANTIATE_GPU_KERNELS(SB_INDEX_LINALG_KERNELS)

}  // namespace sb::kern::gpu
