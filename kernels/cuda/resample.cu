// CUDA twins of the linear resampling kernels (kernels/resample.h; CPU reference kernels/cpu/resample.cpp):
// the forward and its gather adjoint, one thread per output element (launch_map_index of
// kernels/cuda/common.cuh), finding its segment by binary search. The adjoint gathers in the CPU's order
// (ascending j), so both are bit-identical to the CPU. No atomics. Checked by
// tests/parity/parity_table.cpp (parity with the CPU).
#include <cmath>
#include <cstdint>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/resample.h"

namespace sb::kern::gpu {
namespace {

// Where output frame j of a L_in -> L_out resampling reads: the CPU's tap (kernels/cpu/resample.cpp)
// operation for operation in double, so the taps are the same bits (no contraction: --fmad=false).
struct Tap {
  int64_t i0, i1;
  double w;  // weight of i1
};
__host__ __device__ inline Tap tap(int64_t j, int64_t L_in, int64_t L_out) {
  const double scale = static_cast<double>(L_in) / static_cast<double>(L_out);
  const double raw = scale * (static_cast<double>(j) + 0.5) - 0.5;
  const double src = (0.0 < raw) ? raw : 0.0;  // std::max(0.0, raw)
  int64_t i0 = static_cast<int64_t>(floor(src));
  if (i0 > L_in - 1) i0 = L_in - 1;
  const int64_t i1 = i0 + 1 < L_in - 1 ? i0 + 1 : L_in - 1;
  return {i0, i1, src - static_cast<double>(i0)};
}

// The element functions of the forward (y at output element i, reading src = x) and of the adjoint (gx
// at input element i, reading src = gy); kAdjoint picks the one operator() computes.
template <class T, bool kAdjoint>
struct ResampleAt {
  int64_t C;
  SegArgs in, out;
  const T* src;
  __host__ __device__ T operator()(int64_t i) const { return kAdjoint ? adjoint(i) : forward(i); }
  // Output segment k is a (C x out.len[k]) block at C * out.start[k].
  __host__ __device__ T forward(int64_t i) const {
    const SegElement e = segment_element(out, C, i);
    const int64_t Li = in.len[e.k], Lo = out.len[e.k];
    const T* xr = src + C * in.start[e.k] + e.c * Li;
    const Tap t = tap(e.t, Li, Lo);
    const T w1 = static_cast<T>(t.w);
    const T w0 = T(1) - w1;
    return w0 * xr[t.i0] + w1 * xr[t.i1];
  }
  // The outputs j that read frame ii form one range [lo, ...) (i0(j) is non-decreasing); lo is the first
  // j with i0(j) >= ii - 1 (the CPU's sweep pointer), found by bisection. Ascending j, (1-w) term before
  // the w term: the CPU's additions in the CPU's order.
  __host__ __device__ T adjoint(int64_t i) const {
    const SegElement e = segment_element(in, C, i);
    const int64_t Li = in.len[e.k], Lo = out.len[e.k], ii = e.t;
    const T* gyr = src + C * out.start[e.k] + e.c * Lo;
    int64_t lo = 0, hi = Lo;  // the answer lies in [lo, hi]
    while (lo < hi) {
      const int64_t mid = lo + (hi - lo) / 2;
      if (tap(mid, Li, Lo).i0 >= ii - 1)
        hi = mid;
      else
        lo = mid + 1;
    }
    T acc = T(0);
    for (int64_t j = lo; j < Lo; ++j) {
      const Tap t = tap(j, Li, Lo);
      if (t.i0 > ii) break;
      const T w1 = static_cast<T>(t.w);
      const T w0 = T(1) - w1;
      if (t.i0 == ii) acc += w0 * gyr[j];
      if (t.i1 == ii) acc += w1 * gyr[j];
    }
    return acc;
  }
};

}  // namespace

template <class T>
void resample_linear_forward(int64_t C, const Segments& in, const Segments& out, const T* x, T* y) {
  check_device_table("resample_linear", in);
  check_device_table("resample_linear", out);
  check_resample_args("resample_linear", C, in, out);
  launch_map_index("resample_linear", C * out.total, ResampleAt<T, false>{C, device_table(in), device_table(out), x},
                   y);
}

template <class T>
void resample_linear_adjoint(int64_t C, const Segments& in, const Segments& out, const T* gy, T* gx) {
  check_device_table("resample_linear_adjoint", in);
  check_device_table("resample_linear_adjoint", out);
  check_resample_args("resample_linear_adjoint", C, in, out);
  launch_map_index("resample_linear_adjoint", C * in.total,
                   ResampleAt<T, true>{C, device_table(in), device_table(out), gy}, gx);
}

SB_INSTANTIATE_GPU_KERNELS(SB_RESAMPLE_KERNELS)

}  // namespace sb::kern::gpu
