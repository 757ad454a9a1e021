// CPU kernels for elementwise maps, strided copies and broadcasting binary ops (kernels/elementwise.h).
// Elementwise results do not depend on threading (each element is computed once), so plain OpenMP
// loops are deterministic. Checked by tests/engine/test_ops_elementwise.cpp.
#include <cmath>
#include <cstring>

#include "kernels/check.h"
#include "kernels/elementwise.h"
#include "kernels/elementwise_formulas.h"
#include "kernels/parallel.h"

namespace sb::kern {

namespace {
constexpr int64_t kGrain = 1 << 14;  // elements per parallel work item

// Walks an N-d index over `shape` for the flat range [begin, end), calling f(flat, offsets...) with the
// strided offsets of each operand. The last dimension runs as an inner loop.
template <int N, class F>
void strided_walk(int ndim, const int64_t* shape, const int64_t* const* strides, int64_t begin, int64_t end, F&& f) {
  if (ndim == 0) {
    int64_t off[N] = {};
    for (int64_t i = begin; i < end; ++i) f(i, off, 1, nullptr);
    return;
  }
  int64_t idx[16];
  int64_t rem = begin;
  for (int d = ndim - 1; d >= 0; --d) {
    idx[d] = rem % shape[d];
    rem /= shape[d];
  }
  int64_t off[N];
  for (int o = 0; o < N; ++o) {
    off[o] = 0;
    for (int d = 0; d < ndim; ++d) off[o] += idx[d] * strides[o][d];
  }
  const int64_t last = shape[ndim - 1];
  int64_t inner_step[N];
  for (int o = 0; o < N; ++o) inner_step[o] = strides[o][ndim - 1];
  int64_t i = begin;
  while (i < end) {
    int64_t run = std::min<int64_t>(last - idx[ndim - 1], end - i);
    f(i, off, run, inner_step);
    i += run;
    // advance the index by `run` along the last dimension, carrying into earlier ones
    for (int o = 0; o < N; ++o) off[o] += run * inner_step[o];
    idx[ndim - 1] += run;
    for (int d = ndim - 1; d > 0 && idx[d] == shape[d]; --d) {
      for (int o = 0; o < N; ++o) off[o] -= shape[d] * strides[o][d] - strides[o][d - 1];
      idx[d] = 0;
      ++idx[d - 1];
    }
  }
}

int64_t numel_of(int ndim, const int64_t* shape) {
  int64_t n = 1;
  for (int d = 0; d < ndim; ++d) n *= shape[d];
  return n;
}
}  // namespace

template <class T>
void unary(UnaryOp op, int64_t n, const T* x, T* y, double p) {
  const T pp = static_cast<T>(p);
  const int64_t chunks = (n + kGrain - 1) / kGrain;
  parallel_for(chunks, [&](int64_t c) {
    const int64_t b = c * kGrain, e = std::min(n, b + kGrain);
    for (int64_t i = b; i < e; ++i) y[i] = apply_unary(op, x[i], pp);
  });
}

template <class T>
void binary(BinaryOp op, int ndim, const int64_t* shape, const T* a, const int64_t* sa, const T* b, const int64_t* sb,
            T* out) {
  SB_CHECK(ndim <= 16, "[binary] at most 16 dimensions, got {}", ndim);
  const int64_t n = numel_of(ndim, shape);
  const int64_t* strides[2] = {sa, sb};
  const int64_t chunks = (n + kGrain - 1) / kGrain;
  parallel_for(chunks, [&](int64_t c) {
    const int64_t bgn = c * kGrain, end = std::min(n, bgn + kGrain);
    strided_walk<2>(ndim, shape, strides, bgn, end, [&](int64_t i, const int64_t* off, int64_t run, const int64_t* st) {
      if (!st) {
        out[i] = apply_binary(op, a[0], b[0]);
        return;
      }
      const T* pa = a + off[0];
      const T* pb = b + off[1];
      T* po = out + i;
      const int64_t s0 = st[0], s1 = st[1];
      if (s0 == 1 && s1 == 1) {
        for (int64_t r = 0; r < run; ++r) po[r] = apply_binary(op, pa[r], pb[r]);
      } else {
        for (int64_t r = 0; r < run; ++r) po[r] = apply_binary(op, pa[r * s0], pb[r * s1]);
      }
    });
  });
}

template <class T>
void where(int ndim, const int64_t* shape, const T* mask, const int64_t* sm, const T* a, const int64_t* sa, const T* b,
           const int64_t* sb, T* out) {
  const int64_t n = numel_of(ndim, shape);
  const int64_t* strides[3] = {sm, sa, sb};
  const int64_t chunks = (n + kGrain - 1) / kGrain;
  parallel_for(chunks, [&](int64_t c) {
    const int64_t bgn = c * kGrain, end = std::min(n, bgn + kGrain);
    strided_walk<3>(ndim, shape, strides, bgn, end, [&](int64_t i, const int64_t* off, int64_t run, const int64_t* st) {
      if (!st) {
        out[i] = mask[0] != T(0) ? a[0] : b[0];
        return;
      }
      for (int64_t r = 0; r < run; ++r)
        out[i + r] = mask[off[0] + r * st[0]] != T(0) ? a[off[1] + r * st[1]] : b[off[2] + r * st[2]];
    });
  });
}

template <class T>
void copy_strided(int ndim, const int64_t* shape, const T* src, const int64_t* ss, T* dst) {
  const int64_t n = numel_of(ndim, shape);
  const int64_t* strides[1] = {ss};
  const int64_t chunks = (n + kGrain - 1) / kGrain;
  parallel_for(chunks, [&](int64_t c) {
    const int64_t bgn = c * kGrain, end = std::min(n, bgn + kGrain);
    strided_walk<1>(ndim, shape, strides, bgn, end, [&](int64_t i, const int64_t* off, int64_t run, const int64_t* st) {
      if (!st) {
        dst[i] = src[0];
        return;
      }
      const T* p = src + off[0];
      if (st[0] == 1) {
        std::memcpy(dst + i, p, sizeof(T) * run);
      } else {
        for (int64_t r = 0; r < run; ++r) dst[i + r] = p[r * st[0]];
      }
    });
  });
}

template <class T>
void copy_into_axis(int64_t outer, int64_t n_src, int64_t inner, const T* src, int64_t n_dst, int64_t dst_off, T* dst) {
  parallel_for(
      outer,
      [&](int64_t o) {
        std::memcpy(dst + (o * n_dst + dst_off) * inner, src + o * n_src * inner, sizeof(T) * n_src * inner);
      },
      64);
}

template <class T>
void convert(int64_t n, const T* src, other_float_t<T>* dst) {
  for (int64_t i = 0; i < n; ++i) dst[i] = static_cast<other_float_t<T>>(src[i]);
}

template <class T>
int64_t count_nonfinite(int64_t n, const T* x) {
  int64_t bad = 0;
  for (int64_t i = 0; i < n; ++i) bad += !std::isfinite(x[i]);
  return bad;
}

SB_INSTANTIATE_CPU_KERNELS(SB_ELEMENTWISE_KERNELS)

}  // namespace sb::kern
