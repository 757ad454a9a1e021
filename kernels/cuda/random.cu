// CUDA twins of the counter-based random draws (kernels/random.h, SPEC §5; CPU reference
// kernels/cpu/random.cpp). Philox4x32-10 and the draw transforms come from kernels/philox_core.h, shared
// with the CPU kernels (__umulhi on the device); the counter offset is read from device memory inside the
// kernel. Both draws equal the CPU's bit for bit: the normals' ln and sin/cos are philox_core.h's own
// polynomials, each double operation an explicit round-to-nearest intrinsic (no fused multiply-add).
// One thread per element (normal_at: its block's pair, one lane), grid-stride; add_to_counter advances a
// draw offset on the device. Checked by tests/parity/parity_table.cpp.
#include <cmath>
#include <cstdint>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/philox_core.h"
#include "kernels/random.h"

namespace sb::kern::gpu {
namespace {

using philox::Key2;
using philox::make_key;
using philox::normal_at;
using philox::uniform_at;

// Counter arithmetic is modulo 2^64 (the offset is a signed tensor value; its bits are what count).
template <class T>
__global__ void uniform_kernel(T* out, int64_t n, Key2 k, const int64_t* offset) {
  const uint64_t base = static_cast<uint64_t>(*offset);
  for (int64_t i = first_index(); i < n; i += grid_step()) out[i] = uniform_at<T>(base + static_cast<uint64_t>(i), k);
}
template <class T>
__global__ void normal_kernel(T* out, int64_t n, Key2 k, const int64_t* offset) {
  const uint64_t base = static_cast<uint64_t>(*offset);
  for (int64_t i = first_index(); i < n; i += grid_step()) out[i] = normal_at<T>(base + static_cast<uint64_t>(i), k);
}

// Counters stay on the device: advancing one needs no host read or synchronisation.
template <class T>
__global__ void add_to_counter_kernel(T* offset, int64_t n) {
  if (blockIdx.x == 0 && threadIdx.x == 0) *offset += n;
}

}  // namespace

template <class T>
void random_uniform(T* out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset) {
  SB_CHECK(n >= 0, "[random_uniform] expected a non-negative element count, got {}", n);
  if (n == 0) return;
  SB_CHECK(out != nullptr && offset != nullptr, "[random_uniform] expected output and offset pointers, got null");
  uniform_kernel<T>
      <<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(out, n, make_key(seed, stream), offset);
  SB_CUDA_LAUNCH("random_uniform");
}

template <class T>
void random_normal(T* out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset) {
  SB_CHECK(n >= 0, "[random_normal] expected a non-negative element count, got {}", n);
  if (n == 0) return;
  SB_CHECK(out != nullptr && offset != nullptr, "[random_normal] expected output and offset pointers, got null");
  normal_kernel<T>
      <<<blocks_for(n), kThreads, 0, ::sb::kern::gpu::launch_stream()>>>(out, n, make_key(seed, stream), offset);
  SB_CUDA_LAUNCH("random_normal");
}

template <class T>
void add_to_counter(T* offset, int64_t n) {
  add_to_counter_kernel<T><<<1, 1, 0, ::sb::kern::gpu::launch_stream()>>>(offset, n);
  SB_CUDA_LAUNCH("add_to_counter");
}

SB_INSTANTIATE_GPU_KERNELS(SB_RANDOM_KERNELS)

}  // namespace sb::kern::gpu
