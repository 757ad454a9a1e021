// CPU kernels for gathers along an axis, their scatter-add adjoint, the 3-vector cross product and
// batched GEMM (kernels/index_linalg.h). index_add sums each output in ascending source order, so it is
// deterministic; GEMM uses Eigen single-threaded per batch item (EIGEN_DONT_PARALLELIZE), batches in
// parallel. Checked by tests/engine/test_ops_shape.cpp and test_ops_index_linalg.cpp.
#include <Eigen/Dense>
#include <cstring>

#include "base/check.h"
#include "kernels/index_linalg.h"
#include "kernels/parallel.h"

namespace sb::kern {

template <class T>
void index_select(int64_t outer, int64_t n_in, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y) {
  for (int64_t j = 0; j < n_idx; ++j)
    SB_CHECK(idx[j] >= 0 && idx[j] < n_in, "[index_select] index {} out of range [0, {})", idx[j], n_in);
  parallel_for(outer * n_idx, [&](int64_t oj) {
    const int64_t o = oj / n_idx, j = oj % n_idx;
    std::memcpy(y + (o * n_idx + j) * inner, x + (o * n_in + idx[j]) * inner, sizeof(T) * inner);
  });
}

template <class T>
void index_add(int64_t outer, int64_t n_out, int64_t inner, const int64_t* idx, int64_t n_idx, const T* x, T* y) {
  for (int64_t j = 0; j < n_idx; ++j)
    SB_CHECK(idx[j] >= 0 && idx[j] < n_out, "[index_add] index {} out of range [0, {})", idx[j], n_out);
  parallel_for(outer, [&](int64_t o) {
    T* py = y + o * n_out * inner;
    std::memset(py, 0, sizeof(T) * n_out * inner);
    for (int64_t j = 0; j < n_idx; ++j) {
      const T* px = x + (o * n_idx + j) * inner;
      T* row = py + idx[j] * inner;
      for (int64_t i = 0; i < inner; ++i) row[i] += px[i];
    }
  });
}

template <class T>
void cross3(int64_t outer, int64_t inner, const T* a, const T* b, T* c) {
  parallel_for(outer, [&](int64_t o) {
    const T* pa = a + o * 3 * inner;
    const T* pb = b + o * 3 * inner;
    T* pc = c + o * 3 * inner;
    for (int64_t i = 0; i < inner; ++i) {
      const T a0 = pa[i], a1 = pa[inner + i], a2 = pa[2 * inner + i];
      const T b0 = pb[i], b1 = pb[inner + i], b2 = pb[2 * inner + i];
      pc[i] = a1 * b2 - a2 * b1;
      pc[inner + i] = a2 * b0 - a0 * b2;
      pc[2 * inner + i] = a0 * b1 - a1 * b0;
    }
  });
}

template <class T>
void matmul(int64_t batch, int64_t m, int64_t k, int64_t n, const T* a, const T* b, T* c) {
  using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  parallel_for(
      batch,
      [&](int64_t i) {
        Eigen::Map<const Mat> A(a + i * m * k, m, k);
        Eigen::Map<const Mat> B(b + i * k * n, k, n);
        Eigen::Map<Mat> C(c + i * m * n, m, n);
        if (k == 0) {
          C.setZero();
        } else {
          C.noalias() = A * B;
        }
      },
      2);
}

SB_INSTANTIATE_CPU_KERNELS(SB_INDEX_LINALG_KERNELS)

}  // namespace sb::kern
