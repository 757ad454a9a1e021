// CUDA twins of the fused contact loss (kernels/contact_loss.h; CPU reference kernels/cpu/contact_loss.cpp),
// each frame computed with the CPU's functions (kernels/contact_loss_core.h). Forward: one block of
// kContactThreads threads for the whole batch — the threads write every frame's local positions, then, per
// segment, each lane adds its frames in the CPU's order and the lanes fold in the CPU's tree in shared
// memory; thread 0 adds the segments in order (no atomics, one launch for every motion). Backward: one
// thread per frame (grid-stride), which writes all of its frame's channels. The chains are a
// __grid_constant__ parameter, read in place. Checked against the CPU kernels by
// tests/parity/parity_table.cpp (tag [cuda]).
#include <cuda_runtime.h>

#include <cstdint>

#include "base/check.h"
#include "kernels/contact_loss.h"
#include "kernels/contact_loss_core.h"
#include "kernels/cuda/common.cuh"

namespace sb::kern::gpu {
namespace {

template <class T>
__global__ void __launch_bounds__(kContactThreads)
    contact_forward_kernel(const __grid_constant__ ContactChains g, SegArgs s, const T* f, const T* offsets, T scale,
                           T* local, T* seg_loss, T* out) {
  __shared__ T lanes[kContactThreads];
  const int lane = static_cast<int>(threadIdx.x);
  const int64_t C = g.channels(), nc = g.contacts, J = g.joints;
  for (int64_t i = lane; i < s.total; i += kContactThreads) {
    const int64_t k = segment_of(s.start, s.count, i);
    const int64_t st = s.start[k], L = s.len[k];
    const contact::Frame<T> fr{f + C * st, L, i - st};
    for (int c = 0; c < g.contacts; ++c)
      contact::contact_local(g, c, fr, offsets + k * J * 3, local + (i * nc + c) * 3);
  }
  __syncthreads();  // makes the block's global writes of local visible to the whole block
  T total = T(0);
  for (int64_t k = 0; k < s.count; ++k) {
    const int64_t st = s.start[k], L = s.len[k];
    const T* fk = f + C * st;
    const T* loc = local + st * nc * 3;
    T acc = T(0);
    for (int64_t t = 1 + lane; t < L; t += kContactThreads) acc += contact::frame_term(g, {fk, L, t}, loc);
    lanes[lane] = acc;
    __syncthreads();
    for (int h = kContactThreads / 2; h >= 1; h /= 2) {
      contact::fold_step(lanes, lane, h);
      __syncthreads();
    }
    if (lane == 0) {
      const T loss = lanes[0] * static_cast<T>(1.0 / static_cast<double>(L * nc));
      seg_loss[k] = loss;
      total += loss;
    }
    __syncthreads();  // lanes is reused by the next segment
  }
  if (lane == 0) out[0] = total * scale;
}

template <class T>
__global__ void contact_backward_kernel(const __grid_constant__ ContactChains g, SegArgs s, const T* f,
                                        const T* offsets, const T* local, const T* gout, T scale, T* gf) {
  const int64_t C = g.channels(), nc = g.contacts, J = g.joints;
  for (int64_t i = first_index(); i < s.total; i += grid_step()) {
    const int64_t k = segment_of(s.start, s.count, i);
    const int64_t st = s.start[k], L = s.len[k];
    const T kappa = gout[0] * scale * static_cast<T>(1.0 / static_cast<double>(L * nc));
    contact::frame_backward(g, {f + C * st, L, i - st}, offsets + k * J * 3, local + st * nc * 3, kappa, gf + C * st);
  }
}

}  // namespace

template <class T>
void contact_loss_forward(const ContactChains& g, const Segments& s, const T* f, const T* offsets, T scale, T* local,
                          T* seg_loss, T* out) {
  check_contact_loss_args(g, s);
  check_device_table("contact_loss", s);
  contact_forward_kernel<T><<<1, kContactThreads, 0, ::sb::kern::gpu::launch_stream()>>>(g, device_table(s), f, offsets,
                                                                                         scale, local, seg_loss, out);
  SB_CUDA_LAUNCH("contact_loss");
}

template <class T>
void contact_loss_backward(const ContactChains& g, const Segments& s, const T* f, const T* offsets, const T* local,
                           const T* gout, T scale, T* gf) {
  check_contact_loss_args(g, s);
  check_device_table("contact_loss", s);
  if (s.total == 0) return;
  contact_backward_kernel<T><<<blocks_for(s.total), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(
      g, device_table(s), f, offsets, local, gout, scale, gf);
  SB_CUDA_LAUNCH("contact_loss");
}

SB_INSTANTIATE_GPU_KERNELS(SB_CONTACT_LOSS_KERNELS)

}  // namespace sb::kern::gpu
