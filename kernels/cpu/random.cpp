// Philox4x32-10 and the uniform/normal draws built on it (contract and bit layout in kernels/random.h,
// SPEC §5). Each element owns one counter value (offset + index), so a draw is embarrassingly parallel and
// its bits depend neither on the thread count nor on the tensor size.
// Checked by tests/kernels/test_random.cpp (Random123 known answers, statistics, offsets, threads).
#include "kernels/random.h"

#include <cmath>

#include "kernels/check.h"
#include "kernels/parallel.h"

namespace sb::kern {
namespace {

constexpr uint32_t kPhiloxM0 = 0xD2511F53u;
constexpr uint32_t kPhiloxM1 = 0xCD9E8D57u;
constexpr uint32_t kPhiloxW0 = 0x9E3779B9u;  // golden ratio
constexpr uint32_t kPhiloxW1 = 0xBB67AE85u;  // sqrt(3) - 1
constexpr double kTwoPow24Inv = 1.0 / 16777216.0;
constexpr double kTwoPi = 6.283185307179586476925286766559;

inline void mulhilo(uint32_t a, uint32_t b, uint32_t& hi, uint32_t& lo) {
  const uint64_t p = static_cast<uint64_t>(a) * static_cast<uint64_t>(b);
  hi = static_cast<uint32_t>(p >> 32);
  lo = static_cast<uint32_t>(p);
}

// The two words every draw needs: r0 (and r1 for Box-Muller) of philox(ctr = idx, key).
struct Key2 {
  uint32_t k0, k1;
};
inline Key2 make_key(uint64_t seed, uint64_t stream) {
  // The key word is 32 bits wide, so only the low 32 bits of the stream id take part (see random.h).
  return {static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32) ^ static_cast<uint32_t>(stream)};
}
inline std::array<uint32_t, 4> draw(uint64_t idx, Key2 k) {
  return philox4x32_10({static_cast<uint32_t>(idx), static_cast<uint32_t>(idx >> 32), 0u, 0u}, {k.k0, k.k1});
}

// Below this many elements a draw is not worth waking the thread team.
constexpr int64_t kMinParallel = 4096;

}  // namespace

std::array<uint32_t, 4> philox4x32_10(std::array<uint32_t, 4> ctr, std::array<uint32_t, 2> key) {
  // Random123's round: (c0, c1, c2, c3) -> (hi(M1 c2) ^ c1 ^ k0, lo(M1 c2), hi(M0 c0) ^ c3 ^ k1, lo(M0 c0)),
  // with the key bumped by the Weyl constants between rounds (10 rounds, 9 bumps).
  uint32_t k0 = key[0], k1 = key[1];
  for (int round = 0; round < 10; ++round) {
    if (round > 0) {
      k0 += kPhiloxW0;
      k1 += kPhiloxW1;
    }
    uint32_t hi0, lo0, hi1, lo1;
    mulhilo(kPhiloxM0, ctr[0], hi0, lo0);
    mulhilo(kPhiloxM1, ctr[2], hi1, lo1);
    ctr = {hi1 ^ ctr[1] ^ k0, lo1, hi0 ^ ctr[3] ^ k1, lo0};
  }
  return ctr;
}

template <class T>
void random_uniform(T* out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset) {
  SB_CHECK(n >= 0, "[random_uniform] expected a non-negative element count, got {}", n);
  if (n == 0) return;
  SB_CHECK(out != nullptr && offset != nullptr, "[random_uniform] expected output and offset pointers, got null");
  const Key2 k = make_key(seed, stream);
  // Counter arithmetic is modulo 2^64 (the offset is a signed tensor value, its bits are what count).
  const uint64_t base = static_cast<uint64_t>(*offset);
  parallel_for(
      n,
      [&](int64_t i) {
        const auto r = draw(base + static_cast<uint64_t>(i), k);
        // 24 bits fit a float mantissa exactly, so float and double draws are the same numbers.
        out[i] = static_cast<T>(static_cast<double>(r[0] >> 8) * kTwoPow24Inv);
      },
      kMinParallel);
}

template <class T>
void random_normal(T* out, int64_t n, uint64_t seed, uint64_t stream, const int64_t* offset) {
  SB_CHECK(n >= 0, "[random_normal] expected a non-negative element count, got {}", n);
  if (n == 0) return;
  SB_CHECK(out != nullptr && offset != nullptr, "[random_normal] expected output and offset pointers, got null");
  const Key2 k = make_key(seed, stream);
  const uint64_t base = static_cast<uint64_t>(*offset);
  parallel_for(
      n,
      [&](int64_t i) {
        const auto r = draw(base + static_cast<uint64_t>(i), k);
        // u1 in (0, 1] keeps the log finite; the whole transform runs in double and is rounded once, so a
        // float32 draw is the float64 draw correctly rounded.
        const double u1 = static_cast<double>((r[0] >> 8) + 1u) * kTwoPow24Inv;
        const double u2 = static_cast<double>(r[1] >> 8) * kTwoPow24Inv;
        const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
        out[i] = static_cast<T>(z);
      },
      kMinParallel);
}

template void random_uniform<float>(float*, int64_t, uint64_t, uint64_t, const int64_t*);
template void random_uniform<double>(double*, int64_t, uint64_t, uint64_t, const int64_t*);
template void random_normal<float>(float*, int64_t, uint64_t, uint64_t, const int64_t*);
template void random_normal<double>(double*, int64_t, uint64_t, uint64_t, const int64_t*);

}  // namespace sb::kern
