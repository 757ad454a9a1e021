// Philox4x32-10 and the uniform/normal draws built on it (contract and bit layout in kernels/random.h,
// SPEC §5). Each element owns one counter index (offset + index), so a draw is embarrassingly parallel and
// its bits depend neither on the thread count nor on the tensor size.
// Checked by tests/kernels/test_random.cpp (Random123 known answers, statistics, offsets, threads).
#include "kernels/random.h"

#include <cmath>

#include "base/check.h"
#include "kernels/parallel.h"
#include "kernels/philox_core.h"

namespace sb::kern {
namespace {

// Below this many elements a draw is not worth waking the thread team.
constexpr int64_t kMinParallel = 4096;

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
  // Whole blocks of four normals (philox_core.h), the first and last one possibly shared with the draws
  // before and after; element i is lane (base + i) & 3 of block (base + i) >> 2, counted modulo 2^64.
  const int64_t nblocks = static_cast<int64_t>(((base & 3u) + static_cast<uint64_t>(n) + 3u) >> 2);
  parallel_for(
      nblocks,
      [&](int64_t bi) {
        const uint64_t blk = ((base >> 2) + static_cast<uint64_t>(bi)) & philox::kNormalBlockMask;
        T v[4];
        philox::normal_block<T>(blk, k, v);
        for (uint64_t lane = 0; lane < 4; ++lane) {
          const uint64_t i = ((blk << 2) | lane) - base;  // element index, modulo 2^64
          if (i < static_cast<uint64_t>(n)) out[i] = v[lane];
        }
      },
      kMinParallel / 4);
}

SB_INSTANTIATE_CPU_KERNELS(SB_RANDOM_KERNELS)

}  // namespace sb::kern
