// Adam update kernel (PyTorch's formulation, no weight decay):
//   m = b1 m + (1-b1) g;  v = b2 v + (1-b2) g^2;  t = *step (already incremented)
//   p -= (lr / (1 - b1^t)) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)
// The step count is read through a pointer (a tensor's data), never passed by value, so a captured CUDA graph
// can replay the update. Checked by tests/kernels/test_adam.cpp, tests/engine/test_training_step.cpp against
// hand-computed steps and on the GPU by tests/parity/parity_table.cpp; the run form by
// tests/engine/test_adam_masked.cpp.
#pragma once
#include <cstdint>

#include "kernels/kernel_list.h"

namespace sb::kern {

struct AdamHyper {
  double lr = 1e-4, beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
};

// adam_update: one step over n elements, the step count read through `step`.
// gpu::increment_step: *step += 1 on the device (the CPU increments its step tensor in place).
#define SB_ADAM_KERNELS(X, T)                                                            \
  X(T, FLOATS, void, adam_update, "adam_update",                                         \
    (int64_t n, T * p, const T* g, T* m, T* v, const int64_t* step, const AdamHyper& h)) \
  X(T, GPU_INT64, void, increment_step, "increment_step", (T * step))

SB_DECLARE_CPU_KERNELS(SB_ADAM_KERNELS)

// CPU only (outside the family list, which pairs every kernel with a CUDA twin): the same update applied
// to the elements of `nruns` runs [runs[2r], runs[2r+1]) only, for a parameter whose other entries always
// have a zero gradient (a masked conv weight, engine/adam.h). Those entries are left untouched, which is
// exactly what the dense update does to them (m = v = 0 stay 0, p - lr*0 = p), so the bits agree.
template <class T>
void adam_update_runs(int64_t nruns, const int64_t* runs, T* p, const T* g, T* m, T* v, const int64_t* step,
                      const AdamHyper& h);
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_ADAM_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
