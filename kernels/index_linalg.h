// Gathers, scatter-adds, the cross product and batched GEMM (CPU kernels in kernels/cpu/index_linalg.cpp).
// Checked through the engine's indexing and linear-algebra ops (tests/engine/test_ops_linalg.cpp,
// tests/engine/test_ops_shape.cpp) and on the GPU by tests/cuda/test_cuda_index_linalg.cpp.
#pragma once
#include <cstdint>

namespace sb::kern {

// (outer, n, inner) layouts, contiguous.
template <class T>
void index_select(int64_t outer, int64_t n_in, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y);
// y (outer, n_out, inner) = zeros, then y[:, idx[j], :] += x[:, j, :] in ascending j (deterministic).
template <class T>
void index_add(int64_t outer, int64_t n_out, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y);
// c = a x b along a middle axis of size 3: layout (outer, 3, inner).
template <class T>
void cross3(int64_t outer, int64_t inner, const T* a, const T* b, T* c);
// Batched row-major GEMM: c[i] = a[i] (m x k) * b[i] (k x n), batch contiguous.
template <class T>
void matmul(int64_t batch, int64_t m, int64_t k, int64_t n, const T* a, const T* b, T* c);

}  // namespace sb::kern
