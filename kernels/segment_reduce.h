// Per-channel sums over the frames of ragged segments, and the adjoint broadcast (used for biases' gradients,
// instance/batch statistics in composites, per-motion means), and the per-segment mix of two tensors. Deterministic:
// each output is summed by one thread in frame order. Checked by tests/kernels/test_segment_reduce.cpp,
// tests/engine/test_ops_segment_reduce.cpp and on the GPU by tests/parity/parity_table.cpp.
#pragma once
#include <cstdint>

#include "kernels/kernel_list.h"
#include "kernels/segments.h"

namespace sb::kern {

// segment_channel_sum: per_segment: y (count x C), y[k,c] = sum_t x_k[c,t]; else y (C) summed over all
//   segments too.
// segment_channel_broadcast: the adjoint, x_k[c,t] = v[k,c] (per_segment) or v[c].
// segment_mix: out_k = x_k (.) a_k + y_k (.) (1 - a_k), a_k = alpha[k] (alpha[0] for every segment when
//   shared_alpha): the critic's interpolates (SPEC §7) in one pass, each element rounded as the composite
//   add(mul(x, a), mul(y, rsub(1, a))) over a broadcast alpha rounds it, so the two agree bit for bit.
#define SB_SEGMENT_REDUCE_KERNELS(X, T)                                      \
  X(T, FLOATS, void, segment_channel_sum, "segment_channel_sum",             \
    (int64_t C, const Segments& s, bool per_segment, const T* x, T* y))      \
  X(T, FLOATS, void, segment_channel_broadcast, "segment_channel_broadcast", \
    (int64_t C, const Segments& s, bool per_segment, const T* v, T* x))      \
  X(T, FLOATS, void, segment_mix, "segment_mix",                             \
    (int64_t C, const Segments& s, bool shared_alpha, const T* x, const T* y, const T* alpha, T* out))

SB_DECLARE_CPU_KERNELS(SB_SEGMENT_REDUCE_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_SEGMENT_REDUCE_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
