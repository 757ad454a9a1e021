// Row reductions and scans (CPU kernels in kernels/cpu/reduce.cpp): sums, maxima and L2 norms over the last
// axis of a contiguous matrix, cumulative sums along a middle axis. Sums use fixed chunks combined in chunk
// order, so the result does not depend on the thread count. Checked directly by tests/kernels/test_reduce.cpp,
// through the engine's reduction ops (tests/engine/test_ops_reduce.cpp) and on the GPU by
// tests/parity/parity_table.cpp.
#pragma once
#include <cstdint>

#include "kernels/kernel_list.h"

namespace sb::kern {

// Reductions over the last axis of a contiguous (rows x n) matrix: sum_rows, max_rows (values and the
// first maximum's index; on the GPU argmax is a device array and may be null), norm_rows (L2 norm, sqrt
// of the chunked sum of squares). cumsum: along the middle axis of a contiguous (outer, n, inner) layout.
// sum_rows_weighted: y[r] = sum_i x[r,i] w[r,i], each product rounded, then added in sum_rows's order: the
// bits of sum_rows over mul(x, w) in one pass (the losses' weighted sums).
// The sums take a workspace `work` of row_sum_work(rows, n) elements (null where that is 0): one partial per
// chunk of a row longer than a chunk, so the chunks of a few long rows are summed in parallel (on every
// core, on every SM) and their partials still added in chunk order.
#define SB_REDUCE_KERNELS(X, T)                                                                                       \
  X(T, FLOATS, void, sum_rows, "sum_rows", (int64_t rows, int64_t n, const T* x, T* y, T* work))                      \
  X(T, FLOATS, void, sum_rows_weighted, "sum_rows", (int64_t rows, int64_t n, const T* x, const T* w, T* y, T* work)) \
  X(T, FLOATS, void, max_rows, "max_rows", (int64_t rows, int64_t n, const T* x, T* y, int64_t* argmax))              \
  X(T, FLOATS, void, norm_rows, "norm_rows", (int64_t rows, int64_t n, const T* x, T* y, T* work))                    \
  X(T, FLOATS, void, cumsum, "cumsum", (int64_t outer, int64_t n, int64_t inner, bool reverse, const T* x, T* y))

// The sums' chunk length, a constant: a sum's bits depend on n alone, not on the thread count or the device.
constexpr int64_t kSumChunk = 1024;

// Elements of workspace sum_rows, sum_rows_weighted and norm_rows need for a (rows x n) matrix: a partial
// per chunk when a row spans more than one chunk, else none.
inline int64_t row_sum_work(int64_t rows, int64_t n) {
  return n > kSumChunk ? rows * ((n + kSumChunk - 1) / kSumChunk) : 0;
}

SB_DECLARE_CPU_KERNELS(SB_REDUCE_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_REDUCE_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
