// Linear resampling along time (align_corners = False, SPEC §4) per ragged segment, and its adjoint
// written as a gather (contract in kernels/resample.h). One row (segment k, channel c) is a contiguous run
// of frames; rows are independent, so both directions parallelise over rows with no shared writes.
// Checked by tests/kernels/test_resample.cpp (naive loops, naive scatter, <Ax,y> = <x,A^T y>).
#include "kernels/resample.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"
#include "kernels/parallel.h"

namespace sb::kern {
namespace {

// Where output frame j of a L_in -> L_out resampling reads. Forward and adjoint both call this one
// function, so they agree on every tap bit for bit (a tap computed twice in two slightly different
// ways could land on different sides of an integer and break the adjoint).
struct Tap {
  int64_t i0, i1;
  double w;  // weight of i1; (1 - w) goes to i0
};
inline Tap tap(int64_t j, int64_t L_in, int64_t L_out) {
  const double scale = static_cast<double>(L_in) / static_cast<double>(L_out);
  const double src = std::max(0.0, scale * (static_cast<double>(j) + 0.5) - 0.5);
  int64_t i0 = static_cast<int64_t>(std::floor(src));
  // src <= L_in - 0.5 - scale/2 < L_in, so i0 <= L_in - 1 already; the clamp only guards the contract.
  i0 = std::min(i0, L_in - 1);
  return {i0, std::min(i0 + 1, L_in - 1), src - static_cast<double>(i0)};
}

// Rows below this many are done on one thread (a row is a few hundred frames at most).
constexpr int64_t kMinParallelRows = 8;

}  // namespace

void check_resample_args(const char* op, int64_t C, const Segments& in, const Segments& out) {
  SB_CHECK(C >= 0, "[{}] expected a non-negative channel count, got {}", op, C);
  SB_CHECK(in.count == out.count, "[{}] expected as many output segments as input segments, got {} and {}", op,
           in.count, out.count);
  for (int64_t k = 0; k < in.count; ++k) {
    SB_CHECK(in.len[k] >= 1 && out.len[k] >= 1, "[{}] expected segment lengths >= 1, got {} -> {} for segment {}", op,
             in.len[k], out.len[k], k);
  }
}

template <class T>
void resample_linear_forward(int64_t C, const Segments& in, const Segments& out, const T* x, T* y) {
  check_resample_args("resample_linear", C, in, out);
  parallel_for(
      in.count * C,
      [&](int64_t r) {
        const int64_t k = r / C, c = r % C;
        const int64_t Li = in.len[k], Lo = out.len[k];
        const T* xr = x + C * in.start[k] + c * Li;
        T* yr = y + C * out.start[k] + c * Lo;
        for (int64_t j = 0; j < Lo; ++j) {
          const Tap t = tap(j, Li, Lo);
          // Weights rounded to T once (as PyTorch does with its lambdas), then (1-w) x0 + w x1 in T.
          const T w1 = static_cast<T>(t.w);
          const T w0 = T(1) - w1;
          yr[j] = w0 * xr[t.i0] + w1 * xr[t.i1];
        }
      },
      kMinParallelRows);
}

template <class T>
void resample_linear_adjoint(int64_t C, const Segments& in, const Segments& out, const T* gy, T* gx) {
  check_resample_args("resample_linear_adjoint", C, in, out);
  parallel_for(
      in.count * C,
      [&](int64_t r) {
        const int64_t k = r / C, c = r % C;
        const int64_t Li = in.len[k], Lo = out.len[k];
        const T* gyr = gy + C * out.start[k] + c * Lo;
        T* gxr = gx + C * in.start[k] + c * Li;
        // Input frame i is read by exactly the outputs j with i0(j) in {i-1, i} (i1 = i0 + 1, or i0 itself at
        // the clamped end). i0(j) is non-decreasing in j, so those j form one contiguous range [lo, hi) and
        // the range start only moves forward as i grows: one forward sweep of a pointer finds them all.
        int64_t lo = 0;
        for (int64_t i = 0; i < Li; ++i) {
          while (lo < Lo && tap(lo, Li, Lo).i0 < i - 1) ++lo;
          T acc = T(0);
          // Ascending j, and per j the (1-w) term before the w term: the same additions in the same order
          // as the naive scatter, so gather and scatter agree bit for bit.
          for (int64_t j = lo; j < Lo; ++j) {
            const Tap t = tap(j, Li, Lo);
            if (t.i0 > i) break;
            const T w1 = static_cast<T>(t.w);
            const T w0 = T(1) - w1;
            if (t.i0 == i) acc += w0 * gyr[j];
            if (t.i1 == i) acc += w1 * gyr[j];
          }
          gxr[i] = acc;
        }
      },
      kMinParallelRows);
}

SB_INSTANTIATE_CPU_KERNELS(SB_RESAMPLE_KERNELS)

}  // namespace sb::kern
