// CUDA twins of the row reductions, cumulative sums, gathers/scatter-adds, cross product and batched GEMM
// (kernels/elementwise.h; CPU references kernels/cpu/reduce.cpp and kernels/cpu/index_linalg.cpp).
// Determinism without atomics: sum_rows/norm_rows add in the CPU's order (chunks of kChunk elements,
// four interleaved accumulators inside a chunk, chunk partials added in chunk order; one thread per row
// for short rows, one block per row for long ones); max_rows picks the first NaN, else the first
// maximum (a total order on (value, index), so any reduction tree agrees); cumsum scans sequentially per
// (outer, inner) column; index_add has each output element gather its sources in ascending j; matmul
// accumulates each output in ascending k through shared-memory tiles. Built with --fmad=false.
// Checked against the CPU kernels by tests/cuda/test_cuda_reduce_index.cpp (tag [cuda]).
#include <cuda_runtime.h>
#include <math_constants.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "kernels/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/cuda/kernels.h"

namespace sb::kern::gpu {

namespace {

constexpr int64_t kChunk = 1024;  // as kernels/cpu/reduce.cpp
constexpr int kTile = 16;         // matmul tile edge (kTile x kTile threads per block)

__device__ inline int64_t first_index() { return static_cast<int64_t>(blockIdx.x) * blockDim.x + threadIdx.x; }
__device__ inline int64_t grid_step() { return static_cast<int64_t>(blockDim.x) * gridDim.x; }

// One block per item for `items` items (the kernels grid-stride over blockIdx.x).
inline unsigned grid_for_items(int64_t items) { return static_cast<unsigned>(std::min<int64_t>(items, 65535LL * 16)); }

__device__ inline int64_t d_min(int64_t a, int64_t b) { return a < b ? a : b; }
__device__ inline float d_sqrt(float x) { return sqrtf(x); }
__device__ inline double d_sqrt(double x) { return sqrt(x); }
__device__ inline bool d_isnan(float x) { return isnan(x); }
__device__ inline bool d_isnan(double x) { return isnan(x); }
__device__ inline float d_nan(float) { return CUDART_NAN_F; }
__device__ inline double d_nan(double) { return CUDART_NAN; }

// ---- sums: the CPU's chunked order ----------------------------------------------------------------

template <class T, bool Sq>
__device__ inline T term(const T* p, int64_t i) {
  const T v = p[i];
  return Sq ? v * v : v;
}

// The sum of p[0..len) (len <= kChunk) as the CPU's chunked_sum sums one chunk.
template <class T, bool Sq>
__device__ T chunk_sum(const T* p, int64_t len) {
  T acc0 = T(0), acc1 = T(0), acc2 = T(0), acc3 = T(0);
  int64_t i = 0;
  for (; i + 4 <= len; i += 4) {
    acc0 += term<T, Sq>(p, i);
    acc1 += term<T, Sq>(p, i + 1);
    acc2 += term<T, Sq>(p, i + 2);
    acc3 += term<T, Sq>(p, i + 3);
  }
  for (; i < len; ++i) acc0 += term<T, Sq>(p, i);
  return (acc0 + acc1) + (acc2 + acc3);
}

template <class T, bool Sq>
__device__ inline T finish(T total) {
  return Sq ? d_sqrt(total) : total;
}

// Short rows: one thread per row, chunks in order.
template <class T, bool Sq>
__global__ void rows_sum_thread(int64_t rows, int64_t n, const T* x, T* y) {
  for (int64_t r = first_index(); r < rows; r += grid_step()) {
    const T* p = x + r * n;
    T total = T(0);
    for (int64_t b = 0; b < n; b += kChunk) total += chunk_sum<T, Sq>(p + b, d_min(kChunk, n - b));
    y[r] = finish<T, Sq>(total);
  }
}

// Long rows: one block per row; thread t sums chunk g + t of each group of kThreads chunks, thread 0
// adds the group's partials in chunk order. Launch with kThreads threads.
template <class T, bool Sq>
__global__ void rows_sum_block(int64_t rows, int64_t n, const T* x, T* y) {
  __shared__ T part[kThreads];
  const int64_t nchunks = (n + kChunk - 1) / kChunk;
  const int tid = threadIdx.x;
  for (int64_t r = blockIdx.x; r < rows; r += gridDim.x) {
    const T* p = x + r * n;
    T total = T(0);  // meaningful in thread 0 only
    for (int64_t g = 0; g < nchunks; g += kThreads) {
      const int64_t c = g + tid;
      part[tid] = c < nchunks ? chunk_sum<T, Sq>(p + c * kChunk, d_min(kChunk, n - c * kChunk)) : T(0);
      __syncthreads();
      if (tid == 0) {
        const int64_t m = d_min(kThreads, nchunks - g);
        for (int64_t t = 0; t < m; ++t) total += part[t];
      }
      __syncthreads();
    }
    if (tid == 0) y[r] = finish<T, Sq>(total);
  }
}

template <class T, bool Sq>
void rows_sum(const char* op, int64_t rows, int64_t n, const T* x, T* y) {
  if (rows <= 0) return;
  if (n <= kChunk) {
    rows_sum_thread<T, Sq><<<blocks_for(rows), kThreads>>>(rows, n, x, y);
  } else {
    rows_sum_block<T, Sq><<<grid_for_items(rows), kThreads>>>(rows, n, x, y);
  }
  SB_CUDA_LAUNCH(op);
}

// ---- max: the first NaN, else the first maximum -----------------------------------------------------

template <class T>
struct Cand {
  T v;
  int64_t i;  // -1: no candidate
};

// The better of two candidates: a NaN beats a number, a larger number beats a smaller one, and between
// equals (two NaNs, or numbers neither greater) the lower index wins. Scanning ascending indices with
// it is exactly the CPU's rule; being a total order, any combination order gives the same winner.
template <class T>
__device__ inline Cand<T> better(Cand<T> a, Cand<T> b) {
  if (a.i < 0) return b;
  if (b.i < 0) return a;
  const bool an = d_isnan(a.v), bn = d_isnan(b.v);
  if (an != bn) return bn ? b : a;
  if (!an) {
    if (b.v > a.v) return b;
    if (a.v > b.v) return a;
  }
  return b.i < a.i ? b : a;
}

template <class T>
__global__ void max_rows_thread(int64_t rows, int64_t n, const T* x, T* y, int64_t* argmax) {
  for (int64_t r = first_index(); r < rows; r += grid_step()) {
    const T* p = x + r * n;
    Cand<T> best{p[0], 0};
    for (int64_t i = 1; i < n; ++i) best = better(best, Cand<T>{p[i], i});
    y[r] = p[best.i];
    if (argmax) argmax[r] = best.i;
  }
}

// One block per row: each thread scans i = tid, tid + kThreads, ... then a shared-memory tree.
template <class T>
__global__ void max_rows_block(int64_t rows, int64_t n, const T* x, T* y, int64_t* argmax) {
  __shared__ T sv[kThreads];
  __shared__ int64_t si[kThreads];
  const int tid = threadIdx.x;
  for (int64_t r = blockIdx.x; r < rows; r += gridDim.x) {
    const T* p = x + r * n;
    Cand<T> best{T(0), -1};
    for (int64_t i = tid; i < n; i += kThreads) best = better(best, Cand<T>{p[i], i});
    sv[tid] = best.v;
    si[tid] = best.i;
    __syncthreads();
    for (int s = kThreads / 2; s > 0; s >>= 1) {
      if (tid < s) {
        const Cand<T> c = better(Cand<T>{sv[tid], si[tid]}, Cand<T>{sv[tid + s], si[tid + s]});
        sv[tid] = c.v;
        si[tid] = c.i;
      }
      __syncthreads();
    }
    if (tid == 0) {
      y[r] = p[si[0]];
      if (argmax) argmax[r] = si[0];
    }
    __syncthreads();  // sv/si are rewritten for the next row
  }
}

// ---- scans, gathers, scatter-adds, cross product --------------------------------------------------------

// One thread per (o, in) column of the (outer, n, inner) layout, scanned like the CPU.
template <class T>
__global__ void cumsum_kernel(int64_t outer, int64_t n, int64_t inner, bool reverse, const T* x, T* y) {
  for (int64_t oi = first_index(); oi < outer * inner; oi += grid_step()) {
    const int64_t o = oi / inner, in = oi % inner;
    const T* px = x + o * n * inner + in;
    T* py = y + o * n * inner + in;
    T acc = T(0);
    if (!reverse) {
      for (int64_t i = 0; i < n; ++i) py[i * inner] = acc += px[i * inner];
    } else {
      for (int64_t i = n - 1; i >= 0; --i) py[i * inner] = acc += px[i * inner];
    }
  }
}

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
void sum_rows(int64_t rows, int64_t n, const T* x, T* y) {
  rows_sum<T, false>("sum_rows", rows, n, x, y);
}

template <class T>
void norm_rows(int64_t rows, int64_t n, const T* x, T* y) {
  rows_sum<T, true>("norm_rows", rows, n, x, y);
}

template <class T>
void max_rows(int64_t rows, int64_t n, const T* x, T* y, int64_t* argmax) {
  if (rows <= 0) return;
  SB_CHECK(n > 0, "[max_rows] expected non-empty rows, got {} rows of 0", rows);
  if (n <= kChunk) {
    max_rows_thread<T><<<blocks_for(rows), kThreads>>>(rows, n, x, y, argmax);
  } else {
    max_rows_block<T><<<grid_for_items(rows), kThreads>>>(rows, n, x, y, argmax);
  }
  SB_CUDA_LAUNCH("max_rows");
}

template <class T>
void cumsum(int64_t outer, int64_t n, int64_t inner, bool reverse, const T* x, T* y) {
  if (outer * inner <= 0 || n <= 0) return;
  cumsum_kernel<T><<<blocks_for(outer * inner), kThreads>>>(outer, n, inner, reverse, x, y);
  SB_CUDA_LAUNCH("cumsum");
}

template <class T>
void index_select(int64_t outer, int64_t n_in, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y) {
  const int64_t total = outer * n_idx * inner;
  if (total <= 0) return;
  index_select_kernel<T><<<blocks_for(total), kThreads>>>(outer, n_in, inner, idx, n_idx, x, y);
  SB_CUDA_LAUNCH("index_select");
}

template <class T>
void index_add(int64_t outer, int64_t n_out, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y) {
  const int64_t total = outer * n_out * inner;
  if (total <= 0) return;
  index_add_kernel<T><<<blocks_for(total), kThreads>>>(outer, n_out, inner, idx, n_idx, x, y);
  SB_CUDA_LAUNCH("index_add");
}

template <class T>
void cross3(int64_t outer, int64_t inner, const T* a, const T* b, T* c) {
  if (outer * inner <= 0) return;
  cross3_kernel<T><<<blocks_for(outer * inner), kThreads>>>(outer, inner, a, b, c);
  SB_CUDA_LAUNCH("cross3");
}

template <class T>
void matmul(int64_t batch, int64_t m, int64_t k, int64_t n, const T* a, const T* b, T* c) {
  if (batch <= 0 || m <= 0 || n <= 0) return;
  const int64_t tiles_m = (m + kTile - 1) / kTile, tiles_n = (n + kTile - 1) / kTile;
  const dim3 grid(static_cast<unsigned>(std::min<int64_t>(tiles_n, 65535LL * 16)),
                  static_cast<unsigned>(std::min<int64_t>(tiles_m, 65535)),
                  static_cast<unsigned>(std::min<int64_t>(batch, 65535)));
  const dim3 block(kTile, kTile);
  matmul_kernel<T><<<grid, block>>>(batch, m, k, n, a, b, c);
  SB_CUDA_LAUNCH("matmul");
}

#define SB_INST(T)                                                                                   \
  template void sum_rows<T>(int64_t, int64_t, const T*, T*);                                         \
  template void norm_rows<T>(int64_t, int64_t, const T*, T*);                                        \
  template void max_rows<T>(int64_t, int64_t, const T*, T*, int64_t*);                               \
  template void cumsum<T>(int64_t, int64_t, int64_t, bool, const T*, T*);                            \
  template void index_select<T>(int64_t, int64_t, int64_t, const int64_t*, int64_t, const T*, T*); \
  template void index_add<T>(int64_t, int64_t, int64_t, const int64_t*, int64_t, const T*, T*);    \
  template void cross3<T>(int64_t, int64_t, const T*, const T*, T*);                               \
  template void matmul<T>(int64_t, int64_t, int64_t, int64_t, const T*, const T*, T*);
SB_INST(float)
SB_INST(double)
#undef SB_INST

}  // namespace sb::kern::gpu
