// Elementwise, copy and conversion CPU kernels used by the engine's basic ops (row reductions and scans are
// kernels/reduce.h, gathers and small linear algebra kernels/index_linalg.h). They work on raw pointers; the
// engine makes inputs contiguous (or passes broadcast strides) and owns shapes. CPU kernels in
// kernels/cpu/elementwise.cpp, CUDA twins (gpu::) in kernels/cuda/elementwise.cu. Checked directly by
// tests/kernels/test_elementwise.cpp (known answers, naive loops, 1/2/3 threads), through the engine ops'
// forward tests and finite-difference gradchecks (tests/engine/test_ops_*.cpp) and on the GPU by
// tests/parity/parity_table.cpp.
#pragma once
#include <cstdint>
#include <type_traits>

#include "kernels/kernel_list.h"

namespace sb::kern {

enum class UnaryOp : int {
  Neg,
  Abs,
  Exp,
  Log,
  Sqrt,
  Sigmoid,
  Tanh,
  Square,
  LeakyRelu,         // p = slope
  LeakyMask,         // 1 if x > 0 else p (the derivative of leaky_relu, piecewise constant)
  PowScalar,         // x^p
  AddScalar,         // x + p
  MulScalar,         // x * p
  RsubScalar,        // p - x
  ClampMin,          // max(x, p)
  StepGt,            // 1 if x > p else 0
  ReciprocalOrZero,  // 1/x if x != 0 else 0 (norm gradients are 0 at 0)
  Sign,              // -1, 0, 1
};

enum class BinaryOp : int { Add, Sub, Mul, Div };

// The other float precision: the destination type of convert.
template <class T>
using other_float_t = std::conditional_t<std::is_same<T, float>::value, double, float>;

// unary: y[i] = op(x[i]) over n contiguous elements.
// binary: out (contiguous, `shape`) = op(a, b) with element strides sa, sb (0 for broadcast dimensions).
// where: out = mask ? a : b, all strided like binary (mask is 0/1 in T).
// copy_strided: dst (contiguous, `shape`) = src read with element strides ss.
// copy_into_axis: writes a contiguous (outer, n_src, inner) block into a contiguous (outer, n_dst, inner)
//   tensor at position dst_off along the middle axis (concatenation).
// convert: dst[i] = src[i] in the other float precision (float <-> double).
// count_nonfinite: the number of non-finite values among n (for SKELBLEND_CHECK_NUMERICS); the GPU twin
//   synchronises (it returns a host value).
// gpu::fill: dst[i] = T(v) (the CPU fills in Tensor::fill_).
#define SB_ELEMENTWISE_KERNELS(X, T)                                                                              \
  X(T, FLOATS, void, unary, "unary", (UnaryOp op, int64_t n, const T* x, T* y, double p))                         \
  X(T, FLOATS, void, binary, "binary",                                                                            \
    (BinaryOp op, int ndim, const int64_t* shape, const T* a, const int64_t* sa, const T* b, const int64_t* sb,   \
     T* out))                                                                                                     \
  X(T, FLOATS, void, where, "where",                                                                              \
    (int ndim, const int64_t* shape, const T* mask, const int64_t* sm, const T* a, const int64_t* sa, const T* b, \
     const int64_t* sb, T* out))                                                                                  \
  X(T, ALL, void, copy_strided, "copy_strided",                                                                   \
    (int ndim, const int64_t* shape, const T* src, const int64_t* ss, T* dst))                                    \
  X(T, ALL, void, copy_into_axis, "copy_into_axis",                                                               \
    (int64_t outer, int64_t n_src, int64_t inner, const T* src, int64_t n_dst, int64_t dst_off, T* dst))          \
  X(T, FLOATS, void, convert, "convert", (int64_t n, const T* src, other_float_t<T>* dst))                        \
  X(T, FLOATS, int64_t, count_nonfinite, "count_nonfinite", (int64_t n, const T* x))                              \
  X(T, GPU_ALL, void, fill, "fill", (int64_t n, T * dst, double v))

SB_DECLARE_CPU_KERNELS(SB_ELEMENTWISE_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_ELEMENTWISE_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
