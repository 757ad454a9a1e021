// Elementwise, copy, reduction, indexing and small linear-algebra CPU kernels used by the engine's
// basic ops. They work on raw pointers; the engine makes inputs contiguous (or passes broadcast strides)
// and owns shapes. Checked through the engine ops' forward tests and finite-difference gradchecks
// (tests/engine/test_ops_*.cpp).
#pragma once
#include <cstdint>

namespace sb::kern {

enum class UnaryOp : int {
  Neg, Abs, Exp, Log, Sqrt, Sigmoid, Tanh, Square,
  LeakyRelu,        // p = slope
  LeakyMask,        // 1 if x > 0 else p (the derivative of leaky_relu, piecewise constant)
  PowScalar,        // x^p
  AddScalar,        // x + p
  MulScalar,        // x * p
  RsubScalar,       // p - x
  ClampMin,         // max(x, p)
  StepGt,           // 1 if x > p else 0
  ReciprocalOrZero, // 1/x if x != 0 else 0 (norm gradients are 0 at 0)
  Sign,             // -1, 0, 1
};

enum class BinaryOp : int { Add, Sub, Mul, Div };

// y[i] = op(x[i]) over n contiguous elements.
template <class T>
void unary(UnaryOp op, int64_t n, const T* x, T* y, double p);

// out (contiguous, `shape`) = op(a, b) with element strides sa, sb (0 for broadcast dimensions).
template <class T>
void binary(BinaryOp op, int ndim, const int64_t* shape, const T* a, const int64_t* sa, const T* b,
            const int64_t* sb, T* out);

// out = mask ? a : b, all strided like binary (mask is 0/1 in T).
template <class T>
void where(int ndim, const int64_t* shape, const T* mask, const int64_t* sm, const T* a, const int64_t* sa,
           const T* b, const int64_t* sb, T* out);

// dst (contiguous, `shape`) = src read with element strides ss. Works for any trivially copyable T.
template <class T>
void copy_strided(int ndim, const int64_t* shape, const T* src, const int64_t* ss, T* dst);

// Writes a contiguous (outer, n_src, inner) block into a contiguous (outer, n_dst, inner) tensor at
// position dst_off along the middle axis (concatenation).
template <class T>
void copy_into_axis(int64_t outer, int64_t n_src, int64_t inner, const T* src, int64_t n_dst, int64_t dst_off, T* dst);
// dst[i] = D(src[i]) (dtype conversion).
template <class S, class D>
void convert(int64_t n, const S* src, D* dst);

// Reductions over the last axis of a contiguous (rows x n) matrix. Sums use fixed chunks combined in
// chunk order, so the result does not depend on the thread count.
template <class T>
void sum_rows(int64_t rows, int64_t n, const T* x, T* y);
template <class T>
void max_rows(int64_t rows, int64_t n, const T* x, T* y, int64_t* argmax);  // first maximum
template <class T>
void norm_rows(int64_t rows, int64_t n, const T* x, T* y);  // L2 norm, sqrt of chunked sum of squares

// (outer, n, inner) layouts, contiguous.
template <class T>
void cumsum(int64_t outer, int64_t n, int64_t inner, bool reverse, const T* x, T* y);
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
// Number of non-finite values among n (for SKELBLEND_CHECK_NUMERICS).
template <class T>
int64_t count_nonfinite(int64_t n, const T* x);

}  // namespace sb::kern
