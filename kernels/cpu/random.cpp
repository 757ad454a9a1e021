// Philox4x32-10 and the uniform/normal draws built on it (contract and bit layout in kernels/random.h,
// SPEC §5). Each element owns one counter index (offset + index), so a draw is embarrassingly parallel and
// its bits depend neither on the thread count nor on the tensor size. Normals are drawn in batches of
// Philox blocks whose loops run one block per vector lane (the Philox rounds, then ln and sin/cos of
// kernels/philox_core.h), compiled for each SIMD width (kernels/cpu/simd.h); IEEE double operations
// without contraction give the same bits at every width and as the scalar normal_at of the GPU kernel.
// Checked by tests/kernels/test_random.cpp (Random123 known answers, transform accuracy, statistics,
// offsets, threads and SIMD widths).
#include "kernels/random.h"

#include <cmath>
#include <cstring>

#include "base/check.h"
#include "kernels/cpu/simd.h"
#include "kernels/parallel.h"
#include "kernels/philox_core.h"

namespace sb::kern {
namespace {

// Below this many elements a draw is not worth waking the thread team.
constexpr int64_t kMinParallel = 4096;
// Philox blocks (four normals each) per vector batch: a whole number of vectors of 32-bit counters and of
// doubles at every width.
constexpr int kBatch = 16;

#if defined(__GNUC__) && !defined(__clang__) && (defined(__x86_64__) || defined(__i386__))
#define SB_RANDOM_WIDTHS 1  // AVX2 and AVX-512 variants by target attribute, as kernels/cpu/simd_target.h does
#define SB_RANDOM_INLINE __attribute__((always_inline)) inline
#else
#define SB_RANDOM_WIDTHS 0
#define SB_RANDOM_INLINE inline
#endif

// The 4 kBatch normals of blocks blk0 .. blk0 + kBatch - 1 (block indices modulo 2^62) into v. Inlined
// into each width's wrapper below, whose target then vectorises every lane loop.
template <class T>
SB_RANDOM_INLINE void normal_batch(uint64_t blk0, philox::Key2 key, T* v) {
  uint32_t c0[kBatch], c1[kBatch], c2[kBatch], c3[kBatch];
  for (int i = 0; i < kBatch; ++i) {
    const uint64_t blk = (blk0 + static_cast<uint64_t>(i)) & philox::kNormalBlockMask;
    c0[i] = static_cast<uint32_t>(blk);
    c1[i] = static_cast<uint32_t>(blk >> 32);
    c2[i] = 0;
    c3[i] = 0;
  }
  uint32_t k0 = key.k0, k1 = key.k1;
  for (int round = 0; round < 10; ++round) {  // philox::rounds10, one lane per block
    if (round > 0) {
      k0 += philox::kW0;
      k1 += philox::kW1;
    }
    for (int i = 0; i < kBatch; ++i) philox::round1(c0[i], c1[i], c2[i], c3[i], k0, k1);
  }
  double zc0[kBatch], zs0[kBatch], zc1[kBatch], zs1[kBatch];
  for (int i = 0; i < kBatch; ++i) philox::box_muller(c0[i], c1[i], zc0[i], zs0[i]);
  for (int i = 0; i < kBatch; ++i) philox::box_muller(c2[i], c3[i], zc1[i], zs1[i]);
  for (int i = 0; i < kBatch; ++i) {
    v[4 * i] = static_cast<T>(zc0[i]);
    v[4 * i + 1] = static_cast<T>(zs0[i]);
    v[4 * i + 2] = static_cast<T>(zc1[i]);
    v[4 * i + 3] = static_cast<T>(zs1[i]);
  }
}

template <class T>
void normal_batch_sse2(uint64_t blk0, philox::Key2 key, T* v) {
  normal_batch<T>(blk0, key, v);
}
#if SB_RANDOM_WIDTHS
template <class T>
__attribute__((target("avx2"))) void normal_batch_avx2(uint64_t blk0, philox::Key2 key, T* v) {
  normal_batch<T>(blk0, key, v);
}
template <class T>
__attribute__((target("avx512f,prefer-vector-width=512"))) void normal_batch_avx512(uint64_t blk0, philox::Key2 key,
                                                                                    T* v) {
  normal_batch<T>(blk0, key, v);
}
#endif

template <class T>
using NormalBatchFn = void (*)(uint64_t, philox::Key2, T*);

template <class T>
NormalBatchFn<T> normal_batch_for_width() {
#if SB_RANDOM_WIDTHS
  switch (cpu::simd_width()) {
    case cpu::SimdWidth::AVX512:
      return normal_batch_avx512<T>;
    case cpu::SimdWidth::AVX2:
      return normal_batch_avx2<T>;
    default:
      break;
  }
#endif
  return normal_batch_sse2<T>;
}

}  // namespace

std::array<uint32_t, 4> philox4x32_10(std::array<uint32_t, 4> ctr, std::array<uint32_t, 2> key) {
  const philox::Words4 r = philox::rounds10({{ctr[0], ctr[1], ctr[2], ctr[3]}}, key[0], key[1]);
  return {r.w[0], r.w[1], r.w[2], r.w[3]};
}

template <class T>
void random_uniform(T* out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset) {
  SB_CHECK(n >= 0, "[random_uniform] expected a non-negative element count, got {}", n);
  if (n == 0) return;
  SB_CHECK(out != nullptr && offset != nullptr, "[random_uniform] expected output and offset pointers, got null");
  const philox::Key2 k = philox::make_key(seed, stream);
  // Counter arithmetic is modulo 2^64 (the offset is a signed tensor value, its bits are what count).
  const uint64_t base = static_cast<uint64_t>(*offset);
  parallel_for(
      n, [&](int64_t i) { out[i] = philox::uniform_at<T>(base + static_cast<uint64_t>(i), k); }, kMinParallel);
}

template <class T>
void random_normal(T* out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset) {
  SB_CHECK(n >= 0, "[random_normal] expected a non-negative element count, got {}", n);
  if (n == 0) return;
  SB_CHECK(out != nullptr && offset != nullptr, "[random_normal] expected output and offset pointers, got null");
  const philox::Key2 k = philox::make_key(seed, stream);
  const uint64_t base = static_cast<uint64_t>(*offset);
  // Whole batches of kBatch blocks of four normals (philox_core.h), the first and last one possibly shared
  // with the draws before and after; element i is lane (base + i) & 3 of block (base + i) >> 2, counted
  // modulo 2^64. The last batch may run past the draw: those normals are computed and dropped.
  const uint64_t nblocks = ((base & 3u) + static_cast<uint64_t>(n) + 3u) >> 2;
  const int64_t nbatches = static_cast<int64_t>((nblocks + kBatch - 1) / kBatch);
  const NormalBatchFn<T> batch = normal_batch_for_width<T>();
  parallel_for(
      nbatches,
      [&](int64_t bi) {
        const uint64_t blk0 = ((base >> 2) + static_cast<uint64_t>(bi) * kBatch) & philox::kNormalBlockMask;
        T v[4 * kBatch];
        batch(blk0, k, v);
        const uint64_t i0 = (blk0 << 2) - base;  // element index of v[0], modulo 2^64
        const uint64_t un = static_cast<uint64_t>(n);
        if (i0 <= un && un - i0 >= 4 * kBatch) {
          std::memcpy(out + i0, v, sizeof v);
        } else {
          for (uint64_t t = 0; t < 4 * kBatch; ++t)
            if (i0 + t < un) out[i0 + t] = v[t];
        }
      },
      kMinParallel / (4 * kBatch));
}

SB_INSTANTIATE_CPU_KERNELS(SB_RANDOM_KERNELS)

}  // namespace sb::kern
