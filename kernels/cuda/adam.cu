// CUDA twin of the Adam update (kernels/adam.h; CPU reference kernels/cpu/adam.cpp), with increment_step.
// Adam reads the step from device memory and follows kernels/cpu/adam.cpp operation for operation in the
// same precisions; only pow (bias corrections) comes from the device's libm. One thread per element,
// grid-stride; no reductions. Checked by tests/parity/parity_table.cpp.
#include <cmath>
#include <cstdint>

#include "base/check.h"
#include "kernels/adam.h"
#include "kernels/cuda/common.cuh"

namespace sb::kern::gpu {
namespace {

__host__ __device__ inline float sqrt_t(float x) { return sqrtf(x); }
__host__ __device__ inline double sqrt_t(double x) { return sqrt(x); }

// The hyperparameters rounded to T on the host (static_cast<T>, as the CPU); beta1/beta2 also in double
// for the bias corrections, which need the step and so are computed on the device.
template <class T>
struct AdamArgs {
  double beta1, beta2;
  T lr, b1, b2, eps;
};

// One element of kernels/cpu/adam.cpp's loop, same expressions in the same order.
template <class T>
__host__ __device__ inline void adam_at(int64_t i, T* p, const T* g, T* m, T* v, T step_size, T bc2_sqrt,
                                        const AdamArgs<T>& a) {
  const T gi = g[i];
  m[i] = a.b1 * m[i] + (T(1) - a.b1) * gi;
  v[i] = a.b2 * v[i] + (T(1) - a.b2) * gi * gi;
  const T denom = sqrt_t(v[i]) / bc2_sqrt + a.eps;
  p[i] = p[i] - step_size * (m[i] / denom);
}

// The CPU's per-update scalars from the step count: bias corrections in double, rounded to T.
template <class T>
struct AdamScalars {
  T step_size, bc2_sqrt;
};
template <class T>
__host__ __device__ inline AdamScalars<T> adam_scalars(int64_t step, const AdamArgs<T>& a) {
  const double t = static_cast<double>(step);
  const T bc1 = static_cast<T>(1.0 - pow(a.beta1, t));
  const T bc2_sqrt = static_cast<T>(sqrt(1.0 - pow(a.beta2, t)));
  return {a.lr / bc1, bc2_sqrt};
}

template <class T>
__global__ void adam_kernel(int64_t n, T* p, const T* g, T* m, T* v, const int64_t* step, AdamArgs<T> a) {
  const AdamScalars<T> sc = adam_scalars(*step, a);  // every thread computes the same values
  for (int64_t i = first_index(); i < n; i += grid_step()) adam_at(i, p, g, m, v, sc.step_size, sc.bc2_sqrt, a);
}

template <class T>
__global__ void increment_step_kernel(T* step) {
  if (blockIdx.x == 0 && threadIdx.x == 0) *step += 1;
}

}  // namespace

template <class T>
void adam_update(int64_t n, T* p, const T* g, T* m, T* v, const int64_t* step, const AdamHyper& h) {
  SB_CHECK(n >= 0, "[adam_update] expected a non-negative element count, got {}", n);
  if (n == 0) return;
  SB_CHECK(p != nullptr && g != nullptr && m != nullptr && v != nullptr && step != nullptr,
           "[adam_update] expected parameter, gradient, moment and step pointers, got null");
  AdamArgs<T> a;
  a.beta1 = h.beta1;
  a.beta2 = h.beta2;
  a.lr = static_cast<T>(h.lr);
  a.b1 = static_cast<T>(h.beta1);
  a.b2 = static_cast<T>(h.beta2);
  a.eps = static_cast<T>(h.eps);
  adam_kernel<T><<<blocks_for(n), kThreads>>>(n, p, g, m, v, step, a);
  SB_CUDA_LAUNCH("adam_update");
}

template <class T>
void increment_step(T* step) {
  SB_CHECK(step != nullptr, "[increment_step] expected a step pointer, got null");
  increment_step_kernel<T><<<1, 1>>>(step);
  SB_CUDA_LAUNCH("increment_step");
}

SB_INSTANTIATE_GPU_KERNELS(SB_ADAM_KERNELS)

}  // namespace sb::kern::gpu
