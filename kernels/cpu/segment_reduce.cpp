// CPU kernels for per-channel sums over ragged segments and their broadcast adjoint
// and the per-segment mix (kernels/segment_reduce.h). Each (segment, channel) row is summed left to right by
// one thread.
#include "kernels/segment_reduce.h"

#include <cstddef>
#include <vector>

#include "kernels/parallel.h"

namespace sb::kern {

template <class T>
void segment_channel_sum(int64_t C, const Segments& s, bool per_segment, const T* x, T* y) {
  std::vector<T> rows(static_cast<size_t>(s.count * C));
  parallel_for(
      s.count * C,
      [&](int64_t r) {
        const int64_t k = r / C, c = r % C, L = s.len[k];
        const T* p = x + C * s.start[k] + c * L;
        T acc = T(0);
        for (int64_t t = 0; t < L; ++t) acc += p[t];
        rows[r] = acc;
      },
      8);
  if (per_segment) {
    for (int64_t r = 0; r < s.count * C; ++r) y[r] = rows[r];
    return;
  }
  for (int64_t c = 0; c < C; ++c) {
    T acc = T(0);
    for (int64_t k = 0; k < s.count; ++k) acc += rows[k * C + c];
    y[c] = acc;
  }
}

template <class T>
void segment_channel_broadcast(int64_t C, const Segments& s, bool per_segment, const T* v, T* x) {
  parallel_for(
      s.count * C,
      [&](int64_t r) {
        const int64_t k = r / C, c = r % C, L = s.len[k];
        T* p = x + C * s.start[k] + c * L;
        const T val = per_segment ? v[r] : v[c];
        for (int64_t t = 0; t < L; ++t) p[t] = val;
      },
      8);
}

template <class T>
void segment_mix(int64_t C, const Segments& s, bool shared_alpha, const T* x, const T* y, const T* alpha, T* out) {
  parallel_for(
      s.count * C,
      [&](int64_t r) {
        const int64_t k = r / C, L = s.len[k], off = C * s.start[k] + (r % C) * L;
        const T a = alpha[shared_alpha ? 0 : k], b = T(1) - a;  // rsub(1, a), once per row: the same value
        for (int64_t t = off; t < off + L; ++t) out[t] = x[t] * a + y[t] * b;
      },
      8);
}

SB_INSTANTIATE_CPU_KERNELS(SB_SEGMENT_REDUCE_KERNELS)

}  // namespace sb::kern
