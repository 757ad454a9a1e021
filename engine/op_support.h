// Internal helpers shared by the op implementations (engine/ops_*.cpp): dtype dispatch, device
// dispatch, input checks. Not part of the public API.
#pragma once
#include "engine/autograd.h"
#include "engine/ops.h"
#include "kernels/cuda_backend.h"

namespace sb::detail {

// Calls f(T{}) with T = float or double for the tensor's dtype; int64 is an error for math ops.
template <class F>
decltype(auto) dispatch_float(const char* op, DType d, F&& f) {
  if (d == DType::F32) return f(float{});
  if (d == DType::F64) return f(double{});
  SB_FAIL("[{}] expected a float32 or float64 tensor, got int64", op);
}

// The kernel of `name` for `device`: the CPU kernel or its CUDA twin of the same signature, both
// declared in kernels/<family>.h from the family's list (kernels/kernel_list.h), e.g.
// SB_KERNEL(x.device(), unary<T>)(op, n, x, y, p).
#define SB_KERNEL(device, ...) \
  ((device) == ::sb::Device::CUDA ? &::sb::kern::gpu::__VA_ARGS__ : &::sb::kern::__VA_ARGS__)

inline void check_same(const char* op, const Tensor& a, const Tensor& b) {
  SB_CHECK(a.defined() && b.defined(), "[{}] expected defined tensors", op);
  SB_CHECK(a.dtype() == b.dtype(), "[{}] expected matching dtypes, got {} and {}", op, a.describe(), b.describe());
  SB_CHECK(a.device() == b.device(), "[{}] expected one device, got {} and {}", op, a.describe(), b.describe());
}

inline int64_t norm_axis(const char* op, int64_t axis, int64_t ndim) {
  const int64_t a = axis < 0 ? axis + ndim : axis;
  SB_CHECK(a >= 0 && a < ndim, "[{}] axis {} out of range for a {}-d tensor", op, axis, ndim);
  return a;
}

}  // namespace sb::detail
