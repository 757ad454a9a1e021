// Gathers, scatter-adds, the cross product and batched GEMM (CPU kernels in kernels/cpu/index_linalg.cpp).
// Checked directly by tests/kernels/test_index_linalg.cpp, through the engine's indexing and linear-algebra
// ops (tests/engine/test_ops_index_linalg.cpp, tests/engine/test_ops_shape.cpp) and on the GPU by
// tests/parity/parity_table.cpp.
#pragma once
#include <cstdint>

#include "kernels/kernel_list.h"

namespace sb::kern {

// (outer, n, inner) layouts, contiguous.
// index_select: y (outer, n_idx, inner) = x[:, idx[j], :].
// index_add: y (outer, n_out, inner) = zeros, then y[:, idx[j], :] += x[:, j, :] in ascending j
//   (deterministic).
// cross3: c = a x b along a middle axis of size 3: layout (outer, 3, inner).
// matmul: batched row-major GEMM, c[i] = a[i] (m x k) * b[i] (k x n), batch contiguous.
#define SB_INDEX_LINALG_KERNELS(X, T)                                                                   \
  X(T, FLOATS, void, index_select, "index_select",                                                      \
    (int64_t outer, int64_t n_in, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y))  \
  X(T, FLOATS, void, index_add, "index_add",                                                            \
    (int64_t outer, int64_t n_out, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y)) \
  X(T, FLOATS, void, cross3, "cross3", (int64_t outer, int64_t inner, const T* a, const T* b, T* c))    \
  X(T, FLOATS, void, matmul, "matmul", (int64_t batch, int64_t m, int64_t k, int64_t n, const T* a, const T* b, T* c))

SB_DECLARE_CPU_KERNELS(SB_INDEX_LINALG_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_INDEX_LINALG_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
