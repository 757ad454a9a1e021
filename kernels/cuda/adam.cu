// CUDA twins of the Adam updates (kernels/adam.h; CPU reference kernels/cpu/adam.cpp), with increment_step.
// Both updates read the step from device memory and evaluate kernels/adam_formula.h, the CPU's formula,
// in the same precisions; only pow (bias corrections) comes from the device's libm. adam_update: one
// thread per element, grid-stride. adam_update_multi: one launch per window of up to kAdamWindow
// tensors, one block per kAdamChunk elements of a tensor (the table's chunk_start, on the device, says
// which tensor a block serves: adam_chunk_owner), the window's gradient pointers (both terms') in the
// launch parameters — so the device table stays the same while the gradients move, and a captured step
// copies nothing. No reductions. Checked by tests/parity/parity_table.cpp.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "base/check.h"
#include "kernels/adam.h"
#include "kernels/cuda/common.cuh"

namespace sb::kern::gpu {
namespace {

template <class T>
struct GradWindow {
  const T* g[kAdamWindow];
  const T* g2[kAdamWindow];  // second gradient terms (null: none)
  int64_t first;             // the table index of g[0]
  int count;                 // tensors in the window
};

template <class T>
__global__ void adam_kernel(int64_t n, T* p, const T* g, T* m, T* v, const int64_t* step, AdamHyper h) {
  const AdamCoef<T> c = adam_coef<T>(*step, h);  // every thread computes the same values
  for (int64_t i = first_index(); i < n; i += grid_step()) adam_element(p[i], m[i], v[i], g[i], c);
}

// Block b serves chunk chunk0 + b (grid-stride over `chunks`): the window's tensor whose chunks hold it,
// elements [k kAdamChunk, min(n, (k+1) kAdamChunk)) of that tensor for its k-th chunk.
template <class T>
__global__ void adam_multi_kernel(const AdamSlot<T>* slots, const int64_t* chunk_start, GradWindow<T> w, int64_t chunk0,
                                  int64_t chunks, const int64_t* step, AdamHyper h) {
  const AdamCoef<T> c = adam_coef<T>(*step, h);
  for (int64_t b = blockIdx.x; b < chunks; b += gridDim.x) {
    const int64_t chunk = chunk0 + b;
    const int lo = adam_chunk_owner(chunk_start, w.first, w.count, chunk);
    const T* g = w.g[lo];
    if (g == nullptr) continue;  // no gradient: the tensor is left untouched
    const T* g2 = w.g2[lo];
    const AdamSlot<T> s = slots[w.first + lo];
    const int64_t begin = (chunk - chunk_start[w.first + lo]) * kAdamChunk;
    const int64_t end = s.n < begin + kAdamChunk ? s.n : begin + kAdamChunk;
    for (int64_t i = begin + threadIdx.x; i < end; i += blockDim.x)
      adam_element(s.p[i], s.m[i], s.v[i], gradient_at(g, g2, i), c);
  }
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
  adam_kernel<T><<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(n, p, g, m, v, step, h);
  SB_CUDA_LAUNCH("adam_update");
}

template <class T>
void adam_update_multi(const AdamTable<T>& t, const T* const* g, const T* const* g2, const int64_t* step,
                       const AdamHyper& h) {
  SB_CHECK(t.count >= 0, "[adam_update_multi] expected a non-negative tensor count, got {}", t.count);
  if (t.count == 0) return;
  SB_CHECK(t.slots != nullptr && t.chunk_start != nullptr && t.d_slots != nullptr && t.d_chunk_start != nullptr &&
               g != nullptr && step != nullptr,
           "[adam_update_multi] expected host and device tables, gradient pointers and a step pointer, got null");
  for (int64_t i = 0; i < t.count; ++i) {
    const AdamSlot<T>& s = t.slots[i];
    SB_CHECK(s.nruns == 0, "[adam_update_multi] tensor {}: element runs are a CPU form, the GPU updates every element",
             i);
    SB_CHECK(s.n >= 0 && t.chunk_start[i + 1] - t.chunk_start[i] == (s.n + kAdamChunk - 1) / kAdamChunk,
             "[adam_update_multi] tensor {}: chunk_start does not cover its {} elements", i, s.n);
    SB_CHECK(g[i] == nullptr || s.n == 0 || (s.p != nullptr && s.m != nullptr && s.v != nullptr),
             "[adam_update_multi] tensor {}: expected parameter and moment pointers for {} elements", i, s.n);
  }
  for (int64_t first = 0; first < t.count; first += kAdamWindow) {
    GradWindow<T> w;
    w.first = first;
    w.count = static_cast<int>(std::min<int64_t>(kAdamWindow, t.count - first));
    bool any = false;
    for (int k = 0; k < w.count; ++k) {
      w.g[k] = g[first + k];
      w.g2[k] = g2 ? g2[first + k] : nullptr;
      any = any || (w.g[k] != nullptr && t.slots[first + k].n > 0);
    }
    for (int k = w.count; k < kAdamWindow; ++k) w.g[k] = w.g2[k] = nullptr;
    const int64_t chunk0 = t.chunk_start[first], chunks = t.chunk_start[first + w.count] - chunk0;
    if (!any || chunks == 0) continue;
    const unsigned grid = static_cast<unsigned>(std::min<int64_t>(chunks, kMaxGridX));
    adam_multi_kernel<T><<<grid, kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(t.d_slots, t.d_chunk_start, w, chunk0,
                                                                                  chunks, step, h);
    SB_CUDA_LAUNCH("adam_update_multi");
  }
}

template <class T>
void increment_step(T* step) {
  SB_CHECK(step != nullptr, "[increment_step] expected a step pointer, got null");
  increment_step_kernel<T><<<1, 1, 0, ::sb::kern::gpu::launch_stream()>>>(step);
  SB_CUDA_LAUNCH("increment_step");
}

SB_INSTANTIATE_GPU_KERNELS(SB_ADAM_KERNELS)

}  // namespace sb::kern::gpu
