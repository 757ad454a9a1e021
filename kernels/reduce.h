// Row reductions and scans (CPU kernels in kernels/cpu/reduce.cpp): sums, maxima and L2 norms over the
// last axis of a contiguous matrix, cumulative sums along a middle axis. Sums use fixed chunks combined in
// chunk order, so the result does not depend on the thread count. Checked through the engine's reduction
// ops (tests/engine/test_ops_reduce.cpp) and on the GPU by tests/cuda/test_cuda_reduce.cpp.
#pragma once
#include <cstdint>

namespace sb::kern {

// Reductions over the last axis of a contiguous (rows x n) matrix.
template <class T>
void sum_rows(int64_t rows, int64_t n, const T* x, T* y);
template <class T>
void max_rows(int64_t rows, int64_t n, const T* x, T* y, int64_t* argmax);  // first maximum
template <class T>
void norm_rows(int64_t rows, int64_t n, const T* x, T* y);  // L2 norm, sqrt of chunked sum of squares

// (outer, n, inner) layouts, contiguous.
template <class T>
void cumsum(int64_t outer, int64_t n, int64_t inner, bool reverse, const T* x, T* y);

}  // namespace sb::kern
