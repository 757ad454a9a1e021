// Adam update kernels (PyTorch's formulation, no weight decay; the formula: kernels/adam_formula.h):
//   m = b1 m + (1-b1) g;  v = b2 v + (1-b2) g^2;  t = *step (already incremented)
//   p -= (lr / (1 - b1^t)) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)
// The step count is read through a pointer (a tensor's data), never passed by value, so a captured CUDA graph
// can replay the update. Checked by tests/kernels/test_adam.cpp, tests/engine/test_training_step.cpp against
// hand-computed steps and on the GPU by tests/parity/parity_table.cpp; the run form by
// tests/engine/test_adam_masked.cpp; the multi-tensor form against per-tensor updates, bit for bit, by
// tests/kernels/test_adam.cpp and tests/engine/test_adam_masked.cpp.
#pragma once
#include <cstdint>

#include "kernels/adam_formula.h"
#include "kernels/kernel_list.h"

namespace sb::kern {

// One tensor of a multi-tensor update: its parameter and moments (n elements each) and, CPU only, the
// element runs [runs[2r], runs[2r+1]) of adam_update_runs (nruns = 0: every element). The CUDA twin
// updates every element and refuses runs.
template <class T>
struct AdamSlot {
  T* p = nullptr;
  T* m = nullptr;
  T* v = nullptr;
  int64_t n = 0;
  int64_t nruns = 0;
  const int64_t* runs = nullptr;
};

// Elements per CUDA block of adam_update_multi (tensor i owns blocks [chunk_start[i], chunk_start[i+1]),
// adam_chunk_owner), and tensors per launch: their gradient pointers (1 KiB) travel in its parameters.
constexpr int64_t kAdamChunk = 2048;
constexpr int kAdamWindow = 128;

// Every tensor of an optimizer group. The host arrays (slots: its pointers are the backend's; chunk_start:
// count + 1 prefix sums of ceil(n / kAdamChunk)) check and size the update; the CUDA twin reads the device
// copies d_slots and d_chunk_start of the same arrays (null on the CPU), which engine/adam.cpp uploads once
// and keeps while the tensors stay the same, so a captured step copies nothing.
template <class T>
struct AdamTable {
  int64_t count = 0;
  const AdamSlot<T>* slots = nullptr;
  const int64_t* chunk_start = nullptr;
  const AdamSlot<T>* d_slots = nullptr;
  const int64_t* d_chunk_start = nullptr;
};

// adam_update: one step over n elements, the step count read through `step`.
// adam_update_multi: one step of every tensor of `t` whose gradient g[i] (a HOST array of count
//   gradient pointers of the backend) is non-null; tensor i gets exactly adam_update's (or, with runs,
//   adam_update_runs') bits, the others are left untouched, moments included. One launch on the GPU
//   (the gradient pointers travel in its parameters, a window of tensors per launch). g2 (null, or a
//   HOST array of count pointers, each null or n elements) is a second term of the gradient: tensor i's
//   gradient is then g[i][k] + g2[i][k], rounded once as the engine's add rounds it, so a gradient of
//   two terms (the critic's Wasserstein and penalty gradients) costs no add kernel of its own.
// gpu::increment_step: *step += 1 on the device (the CPU increments its step tensor in place).
#define SB_ADAM_KERNELS(X, T)                                                                                \
  X(T, FLOATS, void, adam_update, "adam_update",                                                             \
    (int64_t n, T * p, const T* g, T* m, T* v, const int64_t* step, const AdamHyper& h))                     \
  X(T, FLOATS, void, adam_update_multi, "adam_update_multi",                                                 \
    (const AdamTable<T>& t, const T* const* g, const T* const* g2, const int64_t* step, const AdamHyper& h)) \
  X(T, GPU_INT64, void, increment_step, "increment_step", (T * step))

SB_DECLARE_CPU_KERNELS(SB_ADAM_KERNELS)

// chunk_start of a table: count + 1 prefix sums of ceil(slots[i].n / kAdamChunk).
template <class T>
void adam_chunk_starts(int64_t count, const AdamSlot<T>* slots, int64_t* chunk_start) {
  chunk_start[0] = 0;
  for (int64_t i = 0; i < count; ++i) chunk_start[i + 1] = chunk_start[i] + (slots[i].n + kAdamChunk - 1) / kAdamChunk;
}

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
