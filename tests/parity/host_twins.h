// Host twins of the CUDA kernels whose element function is host/device (kernels/host_device.h): the loop
// of kernels/cuda/elementwise.cu, kernels/cuda/random.cu and kernels/cuda/adam.cu written for the host, one output
// element at a time with the same function (apply_unary, apply_binary from kernels/elementwise_formulas.h; uniform_at,
// normal_at from kernels/philox_core.h) and the same index arithmetic (a flat output index unravelled
// into strided operand offsets; normal draws one lane of a Philox block each, where the CPU kernel draws
// whole blocks). Run by the parity table (tests/parity/parity_table.h, Impl::Host) against the CPU
// kernels, so the formulas the card evaluates are checked by every CPU build.
#pragma once
#include <algorithm>
#include <cstdint>

#include "kernels/adam.h"
#include "kernels/elementwise.h"
#include "kernels/elementwise_formulas.h"
#include "kernels/philox_core.h"

namespace sb::test::parity::host {

// kernels/cuda/adam.cu: the per-tensor update element by element, and the multi-tensor update launch
// by launch (windows of kAdamWindow tensors), block by block (adam_chunk_owner), as the card maps it.
template <class T>
void adam_update(int64_t n, T* p, const T* g, T* m, T* v, const int64_t* step, const kern::AdamHyper& h) {
  const kern::AdamCoef<T> c = kern::adam_coef<T>(*step, h);
  for (int64_t i = 0; i < n; ++i) kern::adam_element(p[i], m[i], v[i], g[i], c);
}

template <class T>
void adam_update_multi(const kern::AdamTable<T>& t, const T* const* g, const T* const* g2, const int64_t* step,
                       const kern::AdamHyper& h) {
  const kern::AdamCoef<T> c = kern::adam_coef<T>(*step, h);
  for (int64_t first = 0; first < t.count; first += kern::kAdamWindow) {
    const int count = static_cast<int>(std::min<int64_t>(kern::kAdamWindow, t.count - first));
    const int64_t chunk0 = t.chunk_start[first], chunks = t.chunk_start[first + count] - chunk0;
    for (int64_t b = 0; b < chunks; ++b) {
      const int64_t chunk = chunk0 + b;
      const int k = kern::adam_chunk_owner(t.chunk_start, first, count, chunk);
      const T* gk = g[first + k];
      if (gk == nullptr) continue;
      const T* gk2 = g2 ? g2[first + k] : nullptr;
      const kern::AdamSlot<T>& s = t.slots[first + k];
      const int64_t begin = (chunk - t.chunk_start[first + k]) * kern::kAdamChunk;
      const int64_t end = std::min(s.n, begin + kern::kAdamChunk);
      for (int64_t i = begin; i < end; ++i)
        kern::adam_element(s.p[i], s.m[i], s.v[i], kern::gradient_at(gk, gk2, i), c);
    }
  }
}

// The element offset of flat output index i in an operand of element strides st (row-major shape).
inline int64_t strided_offset(int ndim, const int64_t* shape, const int64_t* st, int64_t i) {
  int64_t off = 0;
  for (int d = ndim - 1; d >= 0; --d) {
    const int64_t q = i / shape[d];
    off += (i - q * shape[d]) * st[d];
    i = q;
  }
  return off;
}

template <class T>
void unary(kern::UnaryOp op, int64_t n, const T* x, T* y, double p) {
  const T pp = static_cast<T>(p);
  for (int64_t i = 0; i < n; ++i) y[i] = kern::apply_unary(op, x[i], pp);
}

template <class T>
void binary(kern::BinaryOp op, int ndim, const int64_t* shape, const T* a, const int64_t* sa, const T* b,
            const int64_t* sb, T* out) {
  int64_t n = 1;
  for (int d = 0; d < ndim; ++d) n *= shape[d];
  for (int64_t i = 0; i < n; ++i)
    out[i] = kern::apply_binary(op, a[strided_offset(ndim, shape, sa, i)], b[strided_offset(ndim, shape, sb, i)]);
}

template <class T>
void random_uniform(T* out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset) {
  const kern::philox::Key2 k = kern::philox::make_key(seed, stream);
  const uint64_t base = static_cast<uint64_t>(*offset);
  for (int64_t i = 0; i < n; ++i) out[i] = kern::philox::uniform_at<T>(base + static_cast<uint64_t>(i), k);
}

template <class T>
void random_normal(T* out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset) {
  const kern::philox::Key2 k = kern::philox::make_key(seed, stream);
  const uint64_t base = static_cast<uint64_t>(*offset);
  for (int64_t i = 0; i < n; ++i) out[i] = kern::philox::normal_at<T>(base + static_cast<uint64_t>(i), k);
}

}  // namespace sb::test::parity::host
