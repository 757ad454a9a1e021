// CUDA twins of the reflect-padding kernels (kernels/pad.h; CPU reference kernels/cpu/pad.cpp): one thread
// per output element (launch_map_index of kernels/cuda/common.cuh), finding its segment by binary search;
// the adjoint gathers in the CPU's order (left mirror, the frame itself, right mirror), so both are
// bit-identical to the CPU.
// Checked by tests/parity/parity_table.cpp (parity with the CPU).
#include <cmath>
#include <cstdint>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/pad.h"

namespace sb::kern::gpu {
namespace {

// The element functions of the forward (y at padded element i, reading src = x) and of the adjoint (gx at
// input element i, reading src = gy); kAdjoint picks the one operator() computes.
template <class T, bool kAdjoint>
struct PadAt {
  int64_t C;
  SegArgs in;
  int64_t pad;
  const T* src;
  __host__ __device__ T operator()(int64_t i) const { return kAdjoint ? adjoint(i) : forward(i); }
  // Segment k's (C x (L + 2 pad)) padded block starts at C * (start[k] + 2 pad k).
  __host__ __device__ T forward(int64_t i) const {
    const SegElement e = segment_element(in, C, i, 2 * pad);
    const int64_t L = in.len[e.k];
    return src[C * in.start[e.k] + e.c * L + reflect_index(e.t - pad, L)];
  }
  // The padded frames that copy x[ii], in ascending padded position (the CPU's order): the left mirror
  // pad - ii, the frame itself, the right mirror pad + 2 (L-1) - ii.
  __host__ __device__ T adjoint(int64_t i) const {
    const SegElement e = segment_element(in, C, i);
    const int64_t L = in.len[e.k], Lp = L + 2 * pad, ii = e.t;
    const T* gyr = src + C * (in.start[e.k] + 2 * pad * e.k) + e.c * Lp;
    T acc = T(0);
    if (ii >= 1 && ii <= pad) acc += gyr[pad - ii];
    acc += gyr[pad + ii];
    if (ii <= L - 2 && ii >= L - 1 - pad) acc += gyr[pad + 2 * (L - 1) - ii];
    return acc;
  }
};

}  // namespace

template <class T>
void reflect_pad_forward(int64_t C, const Segments& in, int64_t pad, const T* x, T* y) {
  check_device_table("reflect_pad", in);
  check_reflect_pad_args("reflect_pad", C, in, pad);
  launch_map_index("reflect_pad", C * (in.total + 2 * pad * in.count), PadAt<T, false>{C, device_table(in), pad, x}, y);
}

template <class T>
void reflect_pad_adjoint(int64_t C, const Segments& in, int64_t pad, const T* gy, T* gx) {
  check_device_table("reflect_pad_adjoint", in);
  check_reflect_pad_args("reflect_pad_adjoint", C, in, pad);
  launch_map_index("reflect_pad_adjoint", C * in.total, PadAt<T, true>{C, device_table(in), pad, gy}, gx);
}

SB_INSTANTIATE_GPU_KERNELS(SB_PAD_KERNELS)

}  // namespace sb::kern::gpu
