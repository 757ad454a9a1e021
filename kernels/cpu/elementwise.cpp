// CPU kernels for elementwise maps, strided copies and broadcasting binary ops (kernels/elementwise.h).
// Elementwise results do not depend on threading (each element is computed once), so plain OpenMP
// loops are deterministic. Checked by tests/engine/test_ops_elementwise.cpp.
#include <cmath>
#include <cstring>
#include <type_traits>

#include "base/check.h"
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

// A strided view with its dimensions merged where that changes no offset: size-1 dimensions dropped, and
// dimension d folded into d + 1 when every operand steps over it as over one longer row (stride[d] ==
// stride[d+1] * shape[d+1]). The output is contiguous, so it never stops a merge. Elements keep their flat
// order, so results do not change; the walk just gets long inner runs (a [N, C, T] + [N, C, 1] add becomes
// N*C runs of T, a contiguous add one run).
template <int N>
struct Coalesced {
  int ndim = 0;
  int64_t shape[16];
  int64_t stride[N][16];
  const int64_t* strides[N];
  Coalesced(int nd, const int64_t* sh, const int64_t* const* st) {
    for (int d = 0; d < nd; ++d) {
      if (sh[d] == 1) continue;
      bool merge = ndim > 0;
      for (int o = 0; o < N && merge; ++o) merge = stride[o][ndim - 1] == st[o][d] * sh[d];
      if (merge) {
        shape[ndim - 1] *= sh[d];
        for (int o = 0; o < N; ++o) stride[o][ndim - 1] = st[o][d];
        continue;
      }
      shape[ndim] = sh[d];
      for (int o = 0; o < N; ++o) stride[o][ndim] = st[o][d];
      ++ndim;
    }
    if (ndim == 0) {  // a one-element tensor: one dimension of 1 keeps the walk's run logic
      shape[0] = 1;
      for (int o = 0; o < N; ++o) stride[o][0] = 0;
      ndim = 1;
    }
    for (int o = 0; o < N; ++o) strides[o] = stride[o];
  }
};

// Calls f with the op as a compile-time constant, so each inner loop below is one straight vectorisable
// loop instead of a switch per element.
template <class F>
void with_binary_op(BinaryOp op, F&& f) {
  switch (op) {
    case BinaryOp::Add:
      return f(std::integral_constant<BinaryOp, BinaryOp::Add>{});
    case BinaryOp::Sub:
      return f(std::integral_constant<BinaryOp, BinaryOp::Sub>{});
    case BinaryOp::Mul:
      return f(std::integral_constant<BinaryOp, BinaryOp::Mul>{});
    case BinaryOp::Div:
      return f(std::integral_constant<BinaryOp, BinaryOp::Div>{});
  }
}

// One run of a binary op: the contiguous and broadcast-scalar cases get their own loops (the common
// shapes of bias adds and modulation), anything else the strided loop. Every element is apply_binary of
// its two operands, whichever loop computes it.
template <BinaryOp OP, class T>
inline void binary_run(const T* pa, int64_t s0, const T* pb, int64_t s1, T* po, int64_t run) {
  if (s0 == 1 && s1 == 1) {
#pragma omp simd
    for (int64_t r = 0; r < run; ++r) po[r] = apply_binary(OP, pa[r], pb[r]);
  } else if (s0 == 1 && s1 == 0) {
    const T bv = pb[0];
#pragma omp simd
    for (int64_t r = 0; r < run; ++r) po[r] = apply_binary(OP, pa[r], bv);
  } else if (s0 == 0 && s1 == 1) {
    const T av = pa[0];
#pragma omp simd
    for (int64_t r = 0; r < run; ++r) po[r] = apply_binary(OP, av, pb[r]);
  } else {
    for (int64_t r = 0; r < run; ++r) po[r] = apply_binary(OP, pa[r * s0], pb[r * s1]);
  }
}

// Calls f with the unary op as a compile-time constant (as with_binary_op).
template <class F>
void with_unary_op(UnaryOp op, F&& f) {
  switch (op) {
#define SB_UNARY_CASE(name) \
  case UnaryOp::name:       \
    return f(std::integral_constant<UnaryOp, UnaryOp::name>{});
    SB_UNARY_CASE(Neg)
    SB_UNARY_CASE(Abs)
    SB_UNARY_CASE(Exp)
    SB_UNARY_CASE(Log)
    SB_UNARY_CASE(Sqrt)
    SB_UNARY_CASE(Sigmoid)
    SB_UNARY_CASE(Tanh)
    SB_UNARY_CASE(Square)
    SB_UNARY_CASE(LeakyRelu)
    SB_UNARY_CASE(LeakyMask)
    SB_UNARY_CASE(PowScalar)
    SB_UNARY_CASE(AddScalar)
    SB_UNARY_CASE(MulScalar)
    SB_UNARY_CASE(RsubScalar)
    SB_UNARY_CASE(ClampMin)
    SB_UNARY_CASE(StepGt)
    SB_UNARY_CASE(ReciprocalOrZero)
    SB_UNARY_CASE(Sign)
#undef SB_UNARY_CASE
  }
}
}  // namespace

template <class T>
void unary(UnaryOp op, int64_t n, const T* x, T* y, double p) {
  const T pp = static_cast<T>(p);
  const int64_t chunks = (n + kGrain - 1) / kGrain;
  with_unary_op(op, [&](auto opc) {
    constexpr UnaryOp OP = decltype(opc)::value;
    parallel_for(chunks, [&](int64_t c) {
      const int64_t b = c * kGrain, e = std::min(n, b + kGrain);
#pragma omp simd
      for (int64_t i = b; i < e; ++i) y[i] = apply_unary(OP, x[i], pp);
    });
  });
}

template <class T>
void binary(BinaryOp op, int ndim, const int64_t* shape, const T* a, const int64_t* sa, const T* b, const int64_t* sb,
            T* out) {
  SB_CHECK(ndim <= 16, "[binary] at most 16 dimensions, got {}", ndim);
  const int64_t n = numel_of(ndim, shape);
  if (n == 0) return;
  const int64_t* given[2] = {sa, sb};
  const Coalesced<2> cv(ndim, shape, given);
  const int64_t chunks = (n + kGrain - 1) / kGrain;
  with_binary_op(op, [&](auto opc) {
    constexpr BinaryOp OP = decltype(opc)::value;
    parallel_for(chunks, [&](int64_t c) {
      const int64_t bgn = c * kGrain, end = std::min(n, bgn + kGrain);
      strided_walk<2>(cv.ndim, cv.shape, cv.strides, bgn, end,
                      [&](int64_t i, const int64_t* off, int64_t run, const int64_t* st) {
                        binary_run<OP>(a + off[0], st[0], b + off[1], st[1], out + i, run);
                      });
    });
  });
}

template <class T>
void where(int ndim, const int64_t* shape, const T* mask, const int64_t* sm, const T* a, const int64_t* sa, const T* b,
           const int64_t* sb, T* out) {
  SB_CHECK(ndim <= 16, "[where] at most 16 dimensions, got {}", ndim);
  const int64_t n = numel_of(ndim, shape);
  if (n == 0) return;
  const int64_t* given[3] = {sm, sa, sb};
  const Coalesced<3> cv(ndim, shape, given);
  const int64_t chunks = (n + kGrain - 1) / kGrain;
  parallel_for(chunks, [&](int64_t c) {
    const int64_t bgn = c * kGrain, end = std::min(n, bgn + kGrain);
    strided_walk<3>(cv.ndim, cv.shape, cv.strides, bgn, end,
                    [&](int64_t i, const int64_t* off, int64_t run, const int64_t* st) {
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
  SB_CHECK(ndim <= 16, "[copy_strided] at most 16 dimensions, got {}", ndim);
  const int64_t n = numel_of(ndim, shape);
  if (n == 0) return;
  const int64_t* given[1] = {ss};
  const Coalesced<1> cv(ndim, shape, given);
  const int64_t chunks = (n + kGrain - 1) / kGrain;
  parallel_for(chunks, [&](int64_t c) {
    const int64_t bgn = c * kGrain, end = std::min(n, bgn + kGrain);
    strided_walk<1>(cv.ndim, cv.shape, cv.strides, bgn, end,
                    [&](int64_t i, const int64_t* off, int64_t run, const int64_t* st) {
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
