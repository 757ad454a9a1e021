// CUDA twins of the per-channel segment sums and their broadcast (kernels/segment_reduce.h; CPU reference
// kernels/cpu/segment_reduce.cpp): one thread per output, summing in T in the CPU's exact order (frames,
// then segments), so the sums are bit-identical; the broadcast is a copy; the mix is a thread per element with
// the CPU's two products and sum (bit-identical too). Checked by
// tests/parity/parity_table.cpp (parity with the CPU).
#include <cmath>
#include <cstdint>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/segment_reduce.h"

namespace sb::kern::gpu {
namespace {

// Row (segment k, channel c) summed left to right in T, as the CPU.
template <class T>
__host__ __device__ T row_sum(int64_t C, const SegArgs& s, int64_t k, int64_t c, const T* x) {
  const int64_t L = s.len[k];
  const T* p = x + C * s.start[k] + c * L;
  T acc = T(0);
  for (int64_t t = 0; t < L; ++t) acc += p[t];
  return acc;
}
// Output r: per_segment y[k * C + c] = row_sum(k, c); else y[c] = the rows of channel c added in segment order.
template <class T>
__host__ __device__ T segment_sum_at(int64_t r, int64_t C, const SegArgs& s, bool per_segment, const T* x) {
  if (per_segment) return row_sum(C, s, r / C, r % C, x);
  T acc = T(0);
  for (int64_t k = 0; k < s.count; ++k) acc += row_sum(C, s, k, r, x);
  return acc;
}
template <class T>
__host__ __device__ T broadcast_at(int64_t i, int64_t C, const SegArgs& s, bool per_segment, const T* v) {
  const int64_t k = segment_of(s.start, s.count, i / C);
  const int64_t c = (i - C * s.start[k]) / s.len[k];
  return per_segment ? v[k * C + c] : v[c];
}

template <class T>
__global__ void segment_sum_kernel(int64_t n, int64_t C, SegArgs s, bool per_segment, const T* x, T* y) {
  for (int64_t r = first_index(); r < n; r += grid_step()) y[r] = segment_sum_at(r, C, s, per_segment, x);
}
template <class T>
__global__ void broadcast_kernel(int64_t n, int64_t C, SegArgs s, bool per_segment, const T* v, T* x) {
  for (int64_t i = first_index(); i < n; i += grid_step()) x[i] = broadcast_at(i, C, s, per_segment, v);
}

// Element i of the mix: the same products and sum as the CPU's (no contraction: --fmad=false).
template <class T>
__host__ __device__ T mix_at(int64_t i, int64_t C, const SegArgs& s, bool shared_alpha, const T* x, const T* y,
                             const T* alpha) {
  const T a = alpha[shared_alpha ? 0 : segment_of(s.start, s.count, i / C)], b = T(1) - a;
  return x[i] * a + y[i] * b;
}
template <class T>
__global__ void mix_kernel(int64_t n, int64_t C, SegArgs s, bool shared_alpha, const T* x, const T* y, const T* alpha,
                           T* out) {
  for (int64_t i = first_index(); i < n; i += grid_step()) out[i] = mix_at(i, C, s, shared_alpha, x, y, alpha);
}

void check_reduce(const char* op, int64_t C, const Segments& s) {
  check_device_table(op, s);
  SB_CHECK(C >= 0, "[{}] expected a non-negative channel count, got {}", op, C);
  for (int64_t k = 0; k < s.count; ++k)
    SB_CHECK(s.len[k] >= 0, "[{}] expected segment lengths >= 0, got {} for segment {}", op, s.len[k], k);
}

}  // namespace

template <class T>
void segment_channel_sum(int64_t C, const Segments& s, bool per_segment, const T* x, T* y) {
  check_reduce("segment_channel_sum", C, s);
  const int64_t n = per_segment ? s.count * C : C;
  if (n == 0) return;
  segment_sum_kernel<T>
      <<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(n, C, device_table(s), per_segment, x, y);
  SB_CUDA_LAUNCH("segment_channel_sum");
}

template <class T>
void segment_channel_broadcast(int64_t C, const Segments& s, bool per_segment, const T* v, T* x) {
  check_reduce("segment_channel_broadcast", C, s);
  const int64_t n = C * s.total;
  if (n == 0) return;
  broadcast_kernel<T>
      <<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(n, C, device_table(s), per_segment, v, x);
  SB_CUDA_LAUNCH("segment_channel_broadcast");
}

template <class T>
void segment_mix(int64_t C, const Segments& s, bool shared_alpha, const T* x, const T* y, const T* alpha, T* out) {
  check_reduce("segment_mix", C, s);
  const int64_t n = C * s.total;
  if (n == 0) return;
  mix_kernel<T><<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(n, C, device_table(s), shared_alpha,
                                                                                  x, y, alpha, out);
  SB_CUDA_LAUNCH("segment_mix");
}

SB_INSTANTIATE_GPU_KERNELS(SB_SEGMENT_REDUCE_KERNELS)

}  // namespace sb::kern::gpu
