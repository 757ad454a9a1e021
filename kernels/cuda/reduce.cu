// CUDA twins of the row reductions and scans (kernels/reduce.h; CPU reference kernels/cpu/reduce.cpp).
// Determinism without atomics: sum_rows/sum_rows_weighted/norm_rows add in the CPU's order (chunks of kChunk elements,
// four interleaved accumulators inside a chunk, chunk partials added in chunk order; one thread per row
// for short rows, four lanes per chunk for longer ones, then one block per row adding its partials);
// max_rows picks the first NaN, else the first
// maximum (a total order on (value, index), so any reduction tree agrees); cumsum scans sequentially per
// (outer, inner) column. Built with --fmad=false.
// Checked against the CPU kernels by tests/parity/parity_table.cpp (tag [cuda]).
#include <cuda_runtime.h>
#include <math_constants.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/reduce.h"

namespace sb::kern::gpu {

namespace {

constexpr int64_t kChunk = kSumChunk;  // as kernels/cpu/reduce.cpp

// One block per item for `items` items (the kernels grid-stride over blockIdx.x).
inline unsigned grid_for_items(int64_t items) { return static_cast<unsigned>(std::min<int64_t>(items, kMaxGridX)); }

__device__ inline int64_t d_min(int64_t a, int64_t b) { return a < b ? a : b; }
__device__ inline float d_sqrt(float x) { return sqrtf(x); }
__device__ inline double d_sqrt(double x) { return sqrt(x); }
__device__ inline bool d_isnan(float x) { return isnan(x); }
__device__ inline bool d_isnan(double x) { return isnan(x); }

// ---- sums: the CPU's chunked order ----------------------------------------------------------------

// Term i of a sum: p[i], its square (Sq, norms) or, with weights q (sum_rows_weighted), p[i] * q[i].
template <class T, bool Sq>
__device__ inline T term(const T* p, const T* q, int64_t i) {
  const T v = p[i];
  return Sq ? v * v : q ? v * q[i] : v;
}

template <class T, bool Sq>
__device__ inline T finish(T total) {
  return Sq ? d_sqrt(total) : total;
}

// Rows of at most kShortRow elements: one thread per row, its terms in the CPU's order (one chunk: four
// interleaved accumulators, then (a0 + a1) + (a2 + a3), added to 0).
constexpr int64_t kShortRow = 32;

template <class T, bool Sq>
__global__ void rows_sum_thread(int64_t rows, int64_t n, const T* x, const T* w, T* y) {
  for (int64_t r = first_index(); r < rows; r += grid_step()) {
    const T* p = x + r * n;
    const T* q = w ? w + r * n : nullptr;
    T acc0 = T(0), acc1 = T(0), acc2 = T(0), acc3 = T(0);
    int64_t i = 0;
    for (; i + 4 <= n; i += 4) {
      acc0 += term<T, Sq>(p, q, i);
      acc1 += term<T, Sq>(p, q, i + 1);
      acc2 += term<T, Sq>(p, q, i + 2);
      acc3 += term<T, Sq>(p, q, i + 3);
    }
    for (; i < n; ++i) acc0 += term<T, Sq>(p, q, i);
    y[r] = finish<T, Sq>(T(0) + ((acc0 + acc1) + (acc2 + acc3)));
  }
}

// Longer rows, chunk by chunk. A block takes a tile of kTileChunks<T> consecutive chunks of the (rows x
// nchunks) chunk list: its threads stage the chunks' terms in shared memory with coalesced loads, then
// four lanes per chunk (lane k: accumulator k, the terms k, k + 4, ... in order; lane 0 also the tail
// past the last multiple of 4) add them, and shuffles combine the four as (a0 + a1) + (a2 + a3). A
// chunk's partial goes to `part` (rows of several chunks) or, finished, to y (rows of one chunk).
// The tile fills one warp's lanes (32 / 4 chunks of floats; doubles take half a warp, the staging of
// 4 chunks is as large), and kPad words between staged chunks put lane 4c + k's reads of word 4j + k in
// distinct banks.
template <class T>
constexpr int kTileChunks = sizeof(T) == 4 ? 8 : 4;
constexpr int kPad = 4;

template <class T, bool Sq>
__global__ void chunk_sums(int64_t rows, int64_t n, const T* x, const T* w, T* part, T* y) {
  constexpr int C = kTileChunks<T>;
  constexpr int64_t S = kChunk + kPad;
  __shared__ T stage[C * S];
  const int64_t nchunks = (n + kChunk - 1) / kChunk, items = rows * nchunks;
  const int tid = threadIdx.x;
  for (int64_t t0 = static_cast<int64_t>(blockIdx.x) * C; t0 < items; t0 += static_cast<int64_t>(gridDim.x) * C) {
    for (int c = 0; c < C && t0 + c < items; ++c) {
      const int64_t item = t0 + c, r = item / nchunks, b = (item % nchunks) * kChunk;
      const int64_t len = d_min(kChunk, n - b), at = r * n + b;
      for (int64_t i = tid; i < len; i += blockDim.x) stage[c * S + i] = term<T, Sq>(x + at, w ? w + at : nullptr, i);
    }
    __syncthreads();
    if (tid < 4 * C) {
      const unsigned mask = 4 * C == 32 ? 0xffffffffu : (1u << (4 * C)) - 1u;
      const int c = tid / 4, k = tid % 4;
      const int64_t item = t0 + c;
      T acc = T(0);
      if (item < items) {
        const int64_t len = d_min(kChunk, n - (item % nchunks) * kChunk), main = len & ~int64_t(3);
        const T* s = stage + c * S;
#pragma unroll 8
        for (int64_t i = k; i < main; i += 4) acc += s[i];
        if (k == 0)
          for (int64_t i = main; i < len; ++i) acc += s[i];
      }
      const T pair = acc + __shfl_down_sync(mask, acc, 1);     // lane 4c: a0 + a1; lane 4c + 2: a2 + a3
      const T chunk = pair + __shfl_down_sync(mask, pair, 2);  // lane 4c: (a0 + a1) + (a2 + a3)
      if (k == 0 && item < items) {
        if (nchunks == 1)
          y[item] = finish<T, Sq>(T(0) + chunk);
        else
          part[item] = chunk;
      }
    }
    __syncthreads();
  }
}

// A row's chunk partials added in chunk order from 0, as the CPU does: one block per row stages up to
// kThreads partials with coalesced loads, thread 0 adds them.
template <class T, bool Sq>
__global__ void ordered_sums(int64_t rows, int64_t nchunks, const T* part, T* y) {
  __shared__ T staged[kThreads];
  const int tid = threadIdx.x;
  for (int64_t r = blockIdx.x; r < rows; r += gridDim.x) {
    T total = T(0);  // meaningful in thread 0 only
    for (int64_t g = 0; g < nchunks; g += kThreads) {
      const int64_t m = d_min(kThreads, nchunks - g);
      if (tid < m) staged[tid] = part[r * nchunks + g + tid];
      __syncthreads();
      if (tid == 0)
        for (int64_t t = 0; t < m; ++t) total += staged[t];
      __syncthreads();
    }
    if (tid == 0) y[r] = finish<T, Sq>(total);
  }
}

template <class T, bool Sq>
void rows_sum(const char* op, int64_t rows, int64_t n, const T* x, const T* w, T* y, T* work) {
  if (rows <= 0) return;
  const cudaStream_t st = ::sb::kern::gpu::launch_stream();
  if (n <= kShortRow) {
    rows_sum_thread<T, Sq><<<blocks_for(rows), kThreads, 0, st>>>(rows, n, x, w, y);
    SB_CUDA_LAUNCH(op);
    return;
  }
  const int64_t nchunks = (n + kChunk - 1) / kChunk;
  SB_CHECK(nchunks == 1 || work, "[{}] {} rows of {}: expected a workspace of {} partials, got none", op, rows, n,
           row_sum_work(rows, n));
  const int64_t tiles = (rows * nchunks + kTileChunks<T> - 1) / kTileChunks<T>;
  chunk_sums<T, Sq><<<grid_for_items(tiles), kThreads, 0, st>>>(rows, n, x, w, work, y);
  SB_CUDA_LAUNCH(op);
  if (nchunks == 1) return;
  ordered_sums<T, Sq><<<grid_for_items(rows), kThreads, 0, st>>>(rows, nchunks, work, y);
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

}  // namespace

template <class T>
void sum_rows(int64_t rows, int64_t n, const T* x, T* y, T* work) {
  rows_sum<T, false>("sum_rows", rows, n, x, static_cast<const T*>(nullptr), y, work);
}

template <class T>
void sum_rows_weighted(int64_t rows, int64_t n, const T* x, const T* w, T* y, T* work) {
  rows_sum<T, false>("sum_rows_weighted", rows, n, x, w, y, work);
}

template <class T>
void norm_rows(int64_t rows, int64_t n, const T* x, T* y, T* work) {
  rows_sum<T, true>("norm_rows", rows, n, x, static_cast<const T*>(nullptr), y, work);
}

template <class T>
void max_rows(int64_t rows, int64_t n, const T* x, T* y, int64_t* argmax) {
  if (rows <= 0) return;
  SB_CHECK(n > 0, "[max_rows] expected non-empty rows, got {} rows of 0", rows);
  if (n <= kChunk) {
    max_rows_thread<T><<<blocks_for(rows), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(rows, n, x, y, argmax);
  } else {
    max_rows_block<T><<<grid_for_items(rows), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(rows, n, x, y, argmax);
  }
  SB_CUDA_LAUNCH("max_rows");
}

template <class T>
void cumsum(int64_t outer, int64_t n, int64_t inner, bool reverse, const T* x, T* y) {
  if (outer * inner <= 0 || n <= 0) return;
  cumsum_kernel<T>
      <<<blocks_for(outer * inner), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(outer, n, inner, reverse, x, y);
  SB_CUDA_LAUNCH("cumsum");
}

SB_INSTANTIATE_GPU_KERNELS(SB_REDUCE_KERNELS)

}  // namespace sb::kern::gpu
