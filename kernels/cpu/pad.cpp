// Reflect padding along time per ragged segment (SPEC §4) and its adjoint as a gather (contract in
// kernels/pad.h). Rows (segment k, channel c) are independent; each adjoint output sums at most three
// padded frames (left mirror, itself, right mirror), so no scatter or atomics are needed.
// Checked by tests/kernels/test_pad.cpp (naive loops, naive scatter, dot-product identity).
#include "kernels/pad.h"

#include "base/check.h"
#include "kernels/parallel.h"

namespace sb::kern {
namespace {

constexpr int64_t kMinParallelRows = 8;

}  // namespace

void check_reflect_pad_args(const char* op, int64_t C, const Segments& in, int64_t pad) {
  SB_CHECK(C >= 0, "[{}] expected a non-negative channel count, got {}", op, C);
  SB_CHECK(pad >= 0, "[{}] expected a non-negative pad, got {}", op, pad);
  for (int64_t k = 0; k < in.count; ++k) {
    // A mirror of depth pad needs pad frames beyond the edge frame itself.
    SB_CHECK(in.len[k] >= pad + 1, "[{}] expected segment length >= pad + 1 = {}, got {} for segment {}", op, pad + 1,
             in.len[k], k);
  }
}

template <class T>
void reflect_pad_forward(int64_t C, const Segments& in, int64_t pad, const T* x, T* y) {
  check_reflect_pad_args("reflect_pad", C, in, pad);
  parallel_for(
      in.count * C,
      [&](int64_t r) {
        const int64_t k = r / C, c = r % C;
        const int64_t L = in.len[k], Lp = L + 2 * pad;
        const T* xr = x + C * in.start[k] + c * L;
        T* yr = y + C * (in.start[k] + 2 * pad * k) + c * Lp;
        for (int64_t m = 1; m <= pad; ++m) yr[pad - m] = xr[m];
        for (int64_t i = 0; i < L; ++i) yr[pad + i] = xr[i];
        for (int64_t m = 1; m <= pad; ++m) yr[pad + L - 1 + m] = xr[L - 1 - m];
      },
      kMinParallelRows);
}

template <class T>
void reflect_pad_adjoint(int64_t C, const Segments& in, int64_t pad, const T* gy, T* gx) {
  check_reflect_pad_args("reflect_pad_adjoint", C, in, pad);
  parallel_for(
      in.count * C,
      [&](int64_t r) {
        const int64_t k = r / C, c = r % C;
        const int64_t L = in.len[k], Lp = L + 2 * pad;
        const T* gyr = gy + C * (in.start[k] + 2 * pad * k) + c * Lp;
        T* gxr = gx + C * in.start[k] + c * L;
        for (int64_t i = 0; i < L; ++i) {
          // Padded frames that copy x[i], in ascending padded position: the left mirror pad - i (for
          // 1 <= i <= pad), the frame itself, the right mirror pad + 2(L-1) - i (for L-1-pad <= i <= L-2).
          // Near L = pad + 1 one frame can be both mirrored sources; it then gets all three terms.
          T acc = T(0);
          if (i >= 1 && i <= pad) acc += gyr[pad - i];
          acc += gyr[pad + i];
          if (i <= L - 2 && i >= L - 1 - pad) acc += gyr[pad + 2 * (L - 1) - i];
          gxr[i] = acc;
        }
      },
      kMinParallelRows);
}

SB_INSTANTIATE_CPU_KERNELS(SB_PAD_KERNELS)

}  // namespace sb::kern
