// Reflect padding along time per ragged segment (SPEC §4) and its adjoint.
// x[-m] = x[m], x[L-1+m] = x[L-1-m] for m = 1..pad; needs L >= pad + 1 (L >= 3 for pad 2).
// Output segment k has L_k + 2 pad frames. The adjoint folds pad gradients back onto their mirrored
// sources (accumulating), written as a gather per input frame.
// Checked by tests/kernels/test_pad.cpp.
#pragma once
#include <cstdint>

#include "kernels/segments.h"

namespace sb::kern {

// x: segments (C x L_k) described by `in`; y: (C x (L_k + 2 pad)) at C*(in.start[k] + 2 pad k).
template <class T>
void reflect_pad_forward(int64_t C, const Segments& in, int64_t pad, const T* x, T* y);

// gx (C x L_k) = P^T gy (overwrites gx).
template <class T>
void reflect_pad_adjoint(int64_t C, const Segments& in, int64_t pad, const T* gy, T* gx);

}  // namespace sb::kern
