// Counter-based random numbers (SPEC §5): Philox4x32-10 keyed by (seed, stream), counter = element index
// plus a per-draw offset held in a tensor by the trainer (so a captured CUDA graph replays with a new
// offset and CPU and GPU draw the same numbers).
//   key   = (lo32(seed) , hi32(seed) ^ stream)
//   ctr   = (lo32(idx), hi32(idx), 0, 0) with idx = offset + element index
//   uniform: (r0 >> 8) * 2^-24, in [0, 1)
//   normal : four per Philox block: index idx reads ctr(idx >> 2); lanes (0, 1) use the words (r0, r1),
//            lanes (2, 3) the words (r2, r3): u1 = ((ra >> 8) + 1) * 2^-24 (in (0, 1]), u2 = (rb >> 8) * 2^-24,
//            z = sqrt(-2 ln u1) cos(2 pi u2) for the even lane, sqrt(-2 ln u1) sin(2 pi u2) for the odd one,
//            in double (ln, sin and cos within 0.8 ulp, the angle exact), rounded to T (kernels/philox_core.h)
// Element i of a draw depends only on idx = offset + i, never on the tensor's size.
// Checked by tests/kernels/test_random.cpp against the Random123 known-answer vectors.
#pragma once
#include <array>
#include <cstdint>

#include "kernels/kernel_list.h"

namespace sb::kern {

std::array<uint32_t, 4> philox4x32_10(std::array<uint32_t, 4> ctr, std::array<uint32_t, 2> key);

// random_uniform, random_normal: `offset` points to the draw's counter offset (a one-element int64
//   tensor's data). The GPU draws use the CPU's counters and arithmetic: equal bit for bit (the normals'
//   ln and sin/cos are kernels/philox_core.h's own, in IEEE double operations the device rounds alike).
// gpu::add_to_counter: *offset += n on the device (the CPU adds in ops::advance_offset).
#define SB_RANDOM_KERNELS(X, T)                                                  \
  X(T, FLOATS, void, random_uniform, "random_uniform",                           \
    (T * out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset)) \
  X(T, FLOATS, void, random_normal, "random_normal",                             \
    (T * out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset)) \
  X(T, GPU_INT64, void, add_to_counter, "add_to_counter", (T * offset, int64_t n))

SB_DECLARE_CPU_KERNELS(SB_RANDOM_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_RANDOM_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
