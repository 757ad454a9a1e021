// Elementwise, copy and conversion CPU kernels used by the engine's basic ops (row reductions and scans
// are kernels/reduce.h, gathers and small linear algebra kernels/index_linalg.h). They work on raw
// pointers; the engine makes inputs contiguous (or passes broadcast strides) and owns shapes. Checked through the engine ops' forward tests and finite-difference gradchecks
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

// Number of non-finite values among n (for SKELBLEND_CHECK_NUMERICS).
template <class T>
int64_t count_nonfinite(int64_t n, const T* x);

}  // namespace sb::kern
