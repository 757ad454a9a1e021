// Reflect padding along time per ragged segment (SPEC §4) and its adjoint.
// x[-m] = x[m], x[L-1+m] = x[L-1-m] for m = 1..pad; needs L >= pad + 1 (L >= 3 for pad 2).
// Output segment k has L_k + 2 pad frames. The adjoint folds pad gradients back onto their mirrored
// sources (accumulating), written as a gather per input frame.
// Checked by tests/kernels/test_pad.cpp.
#pragma once
#include <cstdint>

#include "kernels/kernel_list.h"
#include "kernels/segments.h"

namespace sb::kern {

// The host-side checks both backends run first: C >= 0, pad >= 0, segment lengths >= pad + 1 (host
// table). Defined in kernels/cpu/pad.cpp.
void check_reflect_pad_args(const char* op, int64_t C, const Segments& in, int64_t pad);

// reflect_pad_forward: x segments (C x L_k) described by `in`; y (C x (L_k + 2 pad)) at
//   C*(in.start[k] + 2 pad k).
// reflect_pad_adjoint: gx (C x L_k) = P^T gy (overwrites gx).
#define SB_PAD_KERNELS(X, T)                                        \
  X(T, FLOATS, void, reflect_pad_forward, "reflect_pad",            \
    (int64_t C, const Segments& in, int64_t pad, const T* x, T* y)) \
  X(T, FLOATS, void, reflect_pad_adjoint, "reflect_pad_adjoint",    \
    (int64_t C, const Segments& in, int64_t pad, const T* gy, T* gx))

SB_DECLARE_CPU_KERNELS(SB_PAD_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_PAD_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
