// The Adam update of one element and the per-step scalars it needs (kernels/adam.h's formula), one
// definition compiled for the host and, under nvcc, for the device: kernels/cpu/adam.cpp and
// kernels/cuda/adam.cu both update with these, the per-tensor and the multi-tensor kernels alike, so an
// element gets the same expression in the same order on every path (std:: math resolves to the device's
// functions under nvcc; only pow, in the bias corrections, may round differently there), and the
// multi-tensor kernel's block lookup. Checked by tests/kernels/test_adam.cpp and by
// tests/parity/parity_table.cpp, on the GPU and through host twins (tests/parity/host_twins.h).
#pragma once
#include <cmath>
#include <cstdint>

#include "kernels/host_device.h"

namespace sb::kern {

struct AdamHyper {
  double lr = 1e-4, beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
};

// The scalars of one update: the bias corrections from the step count in double, then rounded to T.
template <class T>
struct AdamCoef {
  T step_size, bc2_sqrt, b1, b2, eps;
};

template <class T>
SB_HOST_DEVICE inline AdamCoef<T> adam_coef(int64_t step, const AdamHyper& h) {
  const double t = static_cast<double>(step);
  const T bc1 = static_cast<T>(1.0 - std::pow(h.beta1, t));
  AdamCoef<T> c;
  c.bc2_sqrt = static_cast<T>(std::sqrt(1.0 - std::pow(h.beta2, t)));
  c.b1 = static_cast<T>(h.beta1);
  c.b2 = static_cast<T>(h.beta2);
  c.eps = static_cast<T>(h.eps);
  c.step_size = static_cast<T>(h.lr) / bc1;
  return c;
}

// One element: m = b1 m + (1-b1) g; v = b2 v + (1-b2) g^2; p -= step_size * m / (sqrt(v) / bc2_sqrt + eps).
template <class T>
SB_HOST_DEVICE inline void adam_element(T& p, T& m, T& v, T g, const AdamCoef<T>& c) {
  m = c.b1 * m + (T(1) - c.b1) * g;
  v = c.b2 * v + (T(1) - c.b2) * g * g;
  const T denom = std::sqrt(v) / c.bc2_sqrt + c.eps;
  p = p - c.step_size * (m / denom);
}

// Element i of a gradient of one or two terms (adam_update_multi's g2): one rounded add, the engine's.
template <class T>
SB_HOST_DEVICE inline T gradient_at(const T* g, const T* g2, int64_t i) {
  return g2 ? g[i] + g2[i] : g[i];
}

// adam_update_multi's CUDA block layout (kernels/adam.h): tensor i of a table owns the blocks
// [chunk_start[i], chunk_start[i+1]), one per kAdamChunk elements; a launch serves a window of tensors
// [first, first + count). The window's tensor that owns block `chunk`: the last one starting at or
// before it (an empty tensor never is: the next one starts where it does).
SB_HOST_DEVICE inline int adam_chunk_owner(const int64_t* chunk_start, int64_t first, int count, int64_t chunk) {
  int lo = 0, hi = count - 1;
  while (lo < hi) {
    const int mid = (lo + hi + 1) / 2;
    if (chunk_start[first + mid] <= chunk)
      lo = mid;
    else
      hi = mid - 1;
  }
  return lo;
}

}  // namespace sb::kern
