// CPU reduction kernels over the last axis of a (rows x n) matrix and scans (kernels/reduce.h).
// Determinism: a row's sum is split into fixed chunks of kChunk elements (a function of n only), each
// chunk summed with four interleaved accumulators, and the partials combined in chunk order; rows are
// independent work items. So the bits never depend on the thread count, and the GPU twins add the same
// way. Checked by tests/kernels/test_reduce.cpp and tests/engine/test_ops_reduce.cpp.
#include <algorithm>
#include <cmath>

#include "base/check.h"
#include "kernels/parallel.h"
#include "kernels/reduce.h"

namespace sb::kern {

namespace {
constexpr int64_t kChunk = kSumChunk;

template <class T, class F>
T chunked_sum(int64_t n, F&& term) {
  // Within a chunk: 4 interleaved accumulators (vectorisable, fixed order), then combined.
  T total = T(0);
  for (int64_t b = 0; b < n; b += kChunk) {
    const int64_t e = std::min(n, b + kChunk);
    T acc[4] = {T(0), T(0), T(0), T(0)};
    int64_t i = b;
    for (; i + 4 <= e; i += 4) {
      acc[0] += term(i);
      acc[1] += term(i + 1);
      acc[2] += term(i + 2);
      acc[3] += term(i + 3);
    }
    for (; i < e; ++i) acc[0] += term(i);
    total += (acc[0] + acc[1]) + (acc[2] + acc[3]);
  }
  return total;
}

// For few long rows, parallelise over the chunks of each row instead of over rows (the partials in work,
// row_sum_work(rows, n) elements).
template <class T, class F>
void reduce_rows(int64_t rows, int64_t n, T* y, T* work, F&& term_of_row) {
  if (rows >= max_threads() || n < 4 * kChunk) {
    parallel_for(rows, [&](int64_t r) { y[r] = chunked_sum<T>(n, [&](int64_t i) { return term_of_row(r, i); }); });
    return;
  }
  SB_CHECK(work, "[sum_rows] {} rows of {}: expected a workspace of {} partials, got none", rows, n,
           row_sum_work(rows, n));
  const int64_t nchunks = (n + kChunk - 1) / kChunk;
  for (int64_t r = 0; r < rows; ++r) {
    T* partial = work + r * nchunks;
    parallel_for(nchunks, [&](int64_t c) {
      const int64_t b = c * kChunk, e = std::min(n, b + kChunk);
      partial[c] = chunked_sum<T>(e - b, [&](int64_t i) { return term_of_row(r, b + i); });
    });
    T total = T(0);
    for (int64_t c = 0; c < nchunks; ++c) total += partial[c];
    y[r] = total;
  }
}
}  // namespace

template <class T>
void sum_rows(int64_t rows, int64_t n, const T* x, T* y, T* work) {
  reduce_rows<T>(rows, n, y, work, [&](int64_t r, int64_t i) { return x[r * n + i]; });
}

template <class T>
void sum_rows_weighted(int64_t rows, int64_t n, const T* x, const T* w, T* y, T* work) {
  reduce_rows<T>(rows, n, y, work, [&](int64_t r, int64_t i) { return x[r * n + i] * w[r * n + i]; });
}

template <class T>
void norm_rows(int64_t rows, int64_t n, const T* x, T* y, T* work) {
  reduce_rows<T>(rows, n, y, work, [&](int64_t r, int64_t i) {
    T v = x[r * n + i];
    return v * v;
  });
  for (int64_t r = 0; r < rows; ++r) y[r] = std::sqrt(y[r]);
}

template <class T>
void max_rows(int64_t rows, int64_t n, const T* x, T* y, int64_t* argmax) {
  parallel_for(rows, [&](int64_t r) {
    const T* p = x + r * n;
    int64_t best = 0;
    for (int64_t i = 1; i < n; ++i)
      if (p[i] > p[best] || (std::isnan(p[i]) && !std::isnan(p[best]))) best = i;
    y[r] = p[best];
    if (argmax) argmax[r] = best;
  });
}

template <class T>
void cumsum(int64_t outer, int64_t n, int64_t inner, bool reverse, const T* x, T* y) {
  parallel_for(outer * inner, [&](int64_t oi) {
    const int64_t o = oi / inner, in = oi % inner;
    const T* px = x + o * n * inner + in;
    T* py = y + o * n * inner + in;
    T acc = T(0);
    if (!reverse) {
      for (int64_t i = 0; i < n; ++i) py[i * inner] = acc += px[i * inner];
    } else {
      for (int64_t i = n - 1; i >= 0; --i) py[i * inner] = acc += px[i * inner];
    }
  });
}

SB_INSTANTIATE_CPU_KERNELS(SB_REDUCE_KERNELS)

}  // namespace sb::kern
