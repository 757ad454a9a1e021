// The arithmetic of the counter-based draws (kernels/random.h) as inline functions compiled for the host
// and, under nvcc, for the device: Random123's Philox4x32-10 rounds, the key and counter layout, and the
// uniform / Box-Muller transforms. kernels/cpu/random.cpp and kernels/cuda/random.cu both draw
// through these, so the two backends cannot drift apart; the Random123 known-answer test
// (tests/kernels/test_random.cpp) and the GPU parity test (tests/parity/parity_table.cpp) pin them.
#pragma once
#include <cmath>
#include <cstdint>

#include "kernels/host_device.h"

namespace sb::kern::philox {

constexpr uint32_t kM0 = 0xD2511F53u;
constexpr uint32_t kM1 = 0xCD9E8D57u;
constexpr uint32_t kW0 = 0x9E3779B9u;  // golden ratio
constexpr uint32_t kW1 = 0xBB67AE85u;  // sqrt(3) - 1
constexpr double kTwoPow24Inv = 1.0 / 16777216.0;
constexpr double kTwoPi = 6.283185307179586476925286766559;

struct Words4 {
  uint32_t w[4];
};
struct Key2 {
  uint32_t k0, k1;
};

SB_HOST_DEVICE inline uint32_t mulhi32(uint32_t a, uint32_t b) {
#if defined(__CUDA_ARCH__)
  return __umulhi(a, b);
#else
  return static_cast<uint32_t>((static_cast<uint64_t>(a) * static_cast<uint64_t>(b)) >> 32);
#endif
}

// Per round (c0, c1, c2, c3) -> (hi(M1 c2) ^ c1 ^ k0, lo(M1 c2), hi(M0 c0) ^ c3 ^ k1, lo(M0 c0)), with the
// key bumped by the Weyl constants between rounds (10 rounds, 9 bumps).
SB_HOST_DEVICE inline Words4 rounds10(Words4 c, uint32_t k0, uint32_t k1) {
  for (int round = 0; round < 10; ++round) {
    if (round > 0) {
      k0 += kW0;
      k1 += kW1;
    }
    const uint32_t hi0 = mulhi32(kM0, c.w[0]), lo0 = kM0 * c.w[0];
    const uint32_t hi1 = mulhi32(kM1, c.w[2]), lo1 = kM1 * c.w[2];
    const Words4 n{{hi1 ^ c.w[1] ^ k0, lo1, hi0 ^ c.w[3] ^ k1, lo0}};
    c = n;
  }
  return c;
}

// key = (lo32(seed), hi32(seed) ^ lo32(stream)): the key word is 32 bits wide, so only the low 32 bits of
// the stream id take part.
SB_HOST_DEVICE inline Key2 make_key(uint64_t seed, uint64_t stream) {
  return {static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32) ^ static_cast<uint32_t>(stream)};
}

// ctr = (lo32(idx), hi32(idx), 0, 0); counter arithmetic is modulo 2^64.
SB_HOST_DEVICE inline Words4 draw(uint64_t idx, Key2 k) {
  const Words4 ctr{{static_cast<uint32_t>(idx), static_cast<uint32_t>(idx >> 32), 0u, 0u}};
  return rounds10(ctr, k.k0, k.k1);
}

// (r0 >> 8) 2^-24 in [0, 1): 24 bits fit a float mantissa exactly, so float and double draws are equal.
template <class T>
SB_HOST_DEVICE inline T uniform_at(uint64_t idx, Key2 k) {
  const Words4 r = draw(idx, k);
  return static_cast<T>(static_cast<double>(r.w[0] >> 8) * kTwoPow24Inv);
}

// Normals come four to a Philox block, as Box-Muller gives two per pair of uniforms: global index j reads
// block j >> 2 (the counter), lanes 0 and 1 are r cos(theta) and r sin(theta) of the pair (w0, w1), lanes 2
// and 3 those of (w2, w3), with r = sqrt(-2 ln u1), u1 = ((wa >> 8) + 1) 2^-24 in (0, 1] (the log stays
// finite), theta = 2 pi u2, u2 = (wb >> 8) 2^-24. In double, rounded once to T. One log and one Philox call
// per two and four normals respectively: drawing the training noise is a fifth of a CPU iteration at the
// largest stage, mostly log and cos.
constexpr uint64_t kNormalBlockMask = (uint64_t(1) << 62) - 1;  // block indices of a 64-bit counter space

SB_HOST_DEVICE inline double box_muller_radius(uint32_t wa) {
  return std::sqrt(-2.0 * std::log(static_cast<double>((wa >> 8) + 1u) * kTwoPow24Inv));
}
SB_HOST_DEVICE inline double box_muller_angle(uint32_t wb) {
  return kTwoPi * (static_cast<double>(wb >> 8) * kTwoPow24Inv);
}

// Normal number idx (one element; the GPU kernels draw this way).
template <class T>
SB_HOST_DEVICE inline T normal_at(uint64_t idx, Key2 k) {
  const Words4 r = draw(idx >> 2, k);
  const unsigned lane = static_cast<unsigned>(idx & 3u), p = 2u * (lane >> 1);
  const double rad = box_muller_radius(r.w[p]), theta = box_muller_angle(r.w[p + 1]);
  return static_cast<T>((lane & 1u) ? rad * std::sin(theta) : rad * std::cos(theta));
}

// The four normals of block blk (indices 4 blk .. 4 blk + 3) from one Philox call and two logs: the same
// expressions as normal_at, lane by lane (the CPU kernel draws whole blocks).
template <class T>
SB_HOST_DEVICE inline void normal_block(uint64_t blk, Key2 k, T out[4]) {
  const Words4 r = draw(blk, k);
  for (unsigned p = 0; p < 4; p += 2) {
    const double rad = box_muller_radius(r.w[p]), theta = box_muller_angle(r.w[p + 1]);
    out[p] = static_cast<T>(rad * std::cos(theta));
    out[p + 1] = static_cast<T>(rad * std::sin(theta));
  }
}

}  // namespace sb::kern::philox
