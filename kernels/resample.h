// 1-D linear resampling along time with align_corners = False (SPEC §4), per ragged segment, and its
// adjoint. src_j = max(0, (L_in/L_out)(j+0.5) - 0.5) computed in double; i0 = floor(src_j),
// i1 = min(i0+1, L_in-1), w = src_j - i0; y_j = (1-w) x_i0 + w x_i1.
// The adjoint is written as a gather (each input frame sums the outputs that read it, in ascending j),
// never with atomics, so it is deterministic on every backend.
// Checked by tests/kernels/test_resample.cpp (naive scatter adjoint, <Ax,y> = <x,A^T y>).
#pragma once
#include <cstdint>

#include "kernels/kernel_list.h"
#include "kernels/segments.h"

namespace sb::kern {

// The host-side checks both backends run first: C >= 0, as many output as input segments, lengths >= 1
// (host tables). Defined in kernels/cpu/resample.cpp.
void check_resample_args(const char* op, int64_t C, const Segments& in, const Segments& out);

// resample_linear_forward: x segments (C x in.len[k]) -> y segments (C x out.len[k]); in.count == out.count.
// resample_linear_adjoint: gx = A^T gy (overwrites gx).
#define SB_RESAMPLE_KERNELS(X, T)                                           \
  X(T, FLOATS, void, resample_linear_forward, "resample_linear",            \
    (int64_t C, const Segments& in, const Segments& out, const T* x, T* y)) \
  X(T, FLOATS, void, resample_linear_adjoint, "resample_linear_adjoint",    \
    (int64_t C, const Segments& in, const Segments& out, const T* gy, T* gx))

SB_DECLARE_CPU_KERNELS(SB_RESAMPLE_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_RESAMPLE_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
