// The arithmetic of the counter-based draws (kernels/random.h) as inline functions compiled for the host
// and, under nvcc, for the device: Random123's Philox4x32-10 rounds, the key and counter layout, and the
// uniform / Box-Muller transforms. kernels/cpu/random.cpp and kernels/cuda/random.cu both draw
// through these, so the two backends cannot drift apart; the Random123 known-answer test
// (tests/kernels/test_random.cpp) and the GPU parity test (tests/parity/parity_table.cpp) pin them.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstring>

#include "kernels/host_device.h"

// Always inlined: the CPU kernel's lane loops vectorise only with the whole transform inside them.
#if defined(__CUDACC__)
#define SB_PHILOX_INLINE __host__ __device__ __forceinline__
#elif defined(__GNUC__)
#define SB_PHILOX_INLINE __attribute__((always_inline)) inline
#else
#define SB_PHILOX_INLINE inline
#endif

namespace sb::kern::philox {

constexpr uint32_t kM0 = 0xD2511F53u;
constexpr uint32_t kM1 = 0xCD9E8D57u;
constexpr uint32_t kW0 = 0x9E3779B9u;  // golden ratio
constexpr uint32_t kW1 = 0xBB67AE85u;  // sqrt(3) - 1
constexpr double kTwoPow24Inv = 1.0 / 16777216.0;

struct Words4 {
  uint32_t w[4];
};
struct Key2 {
  uint32_t k0, k1;
};

SB_PHILOX_INLINE uint32_t mulhi32(uint32_t a, uint32_t b) {
#if defined(__CUDA_ARCH__)
  return __umulhi(a, b);
#else
  return static_cast<uint32_t>((static_cast<uint64_t>(a) * static_cast<uint64_t>(b)) >> 32);
#endif
}

// One round: (c0, c1, c2, c3) -> (hi(M1 c2) ^ c1 ^ k0, lo(M1 c2), hi(M0 c0) ^ c3 ^ k1, lo(M0 c0)). By
// reference so that the CPU kernel can run it over arrays of counters (one vector lane per counter).
SB_PHILOX_INLINE void round1(uint32_t& c0, uint32_t& c1, uint32_t& c2, uint32_t& c3, uint32_t k0, uint32_t k1) {
  const uint32_t hi0 = mulhi32(kM0, c0), lo0 = kM0 * c0;
  const uint32_t hi1 = mulhi32(kM1, c2), lo1 = kM1 * c2;
  c0 = hi1 ^ c1 ^ k0;
  c1 = lo1;
  c2 = hi0 ^ c3 ^ k1;
  c3 = lo0;
}

// Ten rounds, the key bumped by the Weyl constants between rounds (nine bumps).
SB_PHILOX_INLINE Words4 rounds10(Words4 c, uint32_t k0, uint32_t k1) {
  for (int round = 0; round < 10; ++round) {
    if (round > 0) {
      k0 += kW0;
      k1 += kW1;
    }
    round1(c.w[0], c.w[1], c.w[2], c.w[3], k0, k1);
  }
  return c;
}

// key = (lo32(seed), hi32(seed) ^ lo32(stream)): the key word is 32 bits wide, so only the low 32 bits of
// the stream id take part.
SB_PHILOX_INLINE Key2 make_key(uint64_t seed, uint64_t stream) {
  return {static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32) ^ static_cast<uint32_t>(stream)};
}

// ctr = (lo32(idx), hi32(idx), 0, 0); counter arithmetic is modulo 2^64.
SB_PHILOX_INLINE Words4 draw(uint64_t idx, Key2 k) {
  const Words4 ctr{{static_cast<uint32_t>(idx), static_cast<uint32_t>(idx >> 32), 0u, 0u}};
  return rounds10(ctr, k.k0, k.k1);
}

// (r0 >> 8) 2^-24 in [0, 1): 24 bits fit a float mantissa exactly, so float and double draws are equal.
template <class T>
SB_PHILOX_INLINE T uniform_at(uint64_t idx, Key2 k) {
  const Words4 r = draw(idx, k);
  return static_cast<T>(static_cast<double>(r.w[0] >> 8) * kTwoPow24Inv);
}

// Normals come four to a Philox block, as Box-Muller gives two per pair of uniforms: global index j reads
// block j >> 2 (the counter), lanes 0 and 1 are r cos(theta) and r sin(theta) of the pair (w0, w1), lanes 2
// and 3 those of (w2, w3), with r = sqrt(-2 ln u1), u1 = ((wa >> 8) + 1) 2^-24 in (0, 1] (the log stays
// finite), theta = 2 pi u2, u2 = (wb >> 8) 2^-24. In double, rounded once to T.
//
// ln and sin/cos are computed here (log_u24, sincos_turn24), not by the math library: only 2^24 arguments
// of each occur, so the argument reduction is exact integer work, and what remains is a short polynomial
// in double adds, multiplies, one divide and one square root. Each of those is rounded to nearest by
// IEEE 754 on every host SIMD width and on the device, and nothing is fused (the project compiles with
// -ffp-contract=off; on the device each operation is an explicit __d*_rn intrinsic), so the CPU kernel's
// vector loops (kernels/cpu/random.cpp), the scalar normal_at and the GPU compute identical bits. Errors,
// measured over all 2^24 arguments by tests/kernels/test_random.cpp: ln within 0.74 ulp, sin and cos of
// the exact angle 2 pi u2 within 0.78 ulp (2 pi u2 is never rounded to double on the way).
constexpr uint64_t kNormalBlockMask = (uint64_t(1) << 62) - 1;  // block indices of a 64-bit counter space

// Double operations rounded to nearest and never contracted into a fused multiply-add.
SB_PHILOX_INLINE double add_rn(double a, double b) {
#if defined(__CUDA_ARCH__)
  return __dadd_rn(a, b);
#else
  return a + b;
#endif
}
SB_PHILOX_INLINE double sub_rn(double a, double b) {
#if defined(__CUDA_ARCH__)
  return __dsub_rn(a, b);
#else
  return a - b;
#endif
}
SB_PHILOX_INLINE double mul_rn(double a, double b) {
#if defined(__CUDA_ARCH__)
  return __dmul_rn(a, b);
#else
  return a * b;
#endif
}
SB_PHILOX_INLINE double div_rn(double a, double b) {
#if defined(__CUDA_ARCH__)
  return __ddiv_rn(a, b);
#else
  return a / b;
#endif
}
SB_PHILOX_INLINE double sqrt_rn(double a) {
#if defined(__CUDA_ARCH__)
  return __dsqrt_rn(a);
#else
  return std::sqrt(a);
#endif
}
// c0 + z (c1 + z (c2 + ...)), Horner's order, unrolled at compile time (a loop here would keep GCC at -O2
// from vectorising the CPU kernel's loop around it).
SB_PHILOX_INLINE double horner(double, double c) { return c; }
template <class... Rest>
SB_PHILOX_INLINE double horner(double z, double c, Rest... rest) {
  return add_rn(c, mul_rn(z, horner(z, rest...)));
}
SB_PHILOX_INLINE uint32_t float_bits(float f) {
#if defined(__CUDA_ARCH__)
  return __float_as_uint(f);
#else
  uint32_t b;
  std::memcpy(&b, &f, sizeof b);
  return b;
#endif
}
SB_PHILOX_INLINE float bits_float(uint32_t b) {
#if defined(__CUDA_ARCH__)
  return __uint_as_float(b);
#else
  float f;
  std::memcpy(&f, &b, sizeof f);
  return f;
#endif
}

// ln(u1), u1 = ((wa >> 8) + 1) 2^-24. m = (wa >> 8) + 1 <= 2^24 is exact in float, whose bits give
// m = 2^e f with f in [sqrt(1/2), sqrt(2)); then ln u1 = (e - 24) ln 2 + ln f, ln f = 2 atanh(s) with
// s = (f - 1) / (f + 1), |s| <= 0.1716, in the arrangement f - f^2/2 + s (f^2/2 + R) that leaves the
// divide's rounding only in the small terms; ln 2 is split in two so that (e - 24) ln2_hi is exact. R is
// the series 2 s^2/3 + 2 s^4/5 + ... to s^20 (truncation below 2^-60 relative).
SB_PHILOX_INLINE double log_u24(uint32_t wa) {
  constexpr double kLn2Hi = 0x1.62e42ff000000p-1, kLn2Lo = -0x1.718432a1b0e26p-35;
  const uint32_t b = float_bits(static_cast<float>(static_cast<int32_t>((wa >> 8) + 1u)));
  const uint32_t mant = b & 0x7FFFFFu;
  const uint32_t big = mant >= 0x3504F3u ? 1u : 0u;                // 1.mant >= sqrt(2): halve f
  const float f = bits_float(mant | (0x3F800000u - (big << 23)));  // exponent 0, or -1 when halved
  const double dk = static_cast<double>(static_cast<int32_t>((b >> 23) + big) - (127 + 24));
  const double x = sub_rn(static_cast<double>(f), 1.0);  // exact
  const double hfsq = mul_rn(mul_rn(0.5, x), x);
  const double s = div_rn(x, add_rn(2.0, x)), z = mul_rn(s, s);
  // 2 / (2k + 1), k = 1..10
  const double r = mul_rn(z, horner(z, 0.6666666666666666, 0.4, 0.2857142857142857, 0.2222222222222222,
                                    0.18181818181818182, 0.15384615384615385, 0.13333333333333333, 0.11764705882352941,
                                    0.10526315789473684, 0.09523809523809523));
  return sub_rn(mul_rn(dk, kLn2Hi), sub_rn(sub_rn(hfsq, add_rn(mul_rn(s, add_rn(hfsq, r)), mul_rn(dk, kLn2Lo))), x));
}

// sin and cos of theta = 2 pi k 2^-24, k = wb >> 8. The quadrant (k >> 22) and the octant within it come
// from k's bits, leaving a = jj 2 pi 2^-24 in [0, pi/4] with an integer jj <= 2^21; a = x + y exactly
// up to 2^-84 relative (2 pi 2^-24 split so that jj times its high part is exact, then a two-sum). On
// [0, pi/4] the Taylor series to a^17 (sin) and a^16 (cos) are below 2^-58 relative; y enters as the
// first-order terms y (1 - x^2/2) and -x y, and cos is summed as 1 - x^2/2 plus the rounding error of that
// difference plus the rest.
SB_PHILOX_INLINE void sincos_turn24(uint32_t wb, double& sin_out, double& cos_out) {
  constexpr double kStepHi = 0x1.921fb544p-22, kStepLo = 0x1.0b4611a626331p-56;  // 2 pi 2^-24 = hi + lo
  const uint32_t k = wb >> 8, q = k >> 22, j = k & 0x3FFFFFu;
  const uint32_t mirror = j > 0x200000u ? 1u : 0u;  // angle in the quadrant past pi/4: pi/2 - a
  // jj = mirror ? 2^22 - j : j, by a mask: GCC would move the conversion below into both arms of a select,
  // and a conversion under a condition keeps the CPU kernel's loop from vectorising.
  const uint32_t mirror_mask = 0u - mirror;
  const uint32_t jj = (j & ~mirror_mask) | ((0x400000u - j) & mirror_mask);
  const double dj = static_cast<double>(static_cast<int32_t>(jj));
  const double p1 = mul_rn(dj, kStepHi), p2 = mul_rn(dj, kStepLo);  // p1 exact
  const double x = add_rn(p1, p2), y = add_rn(sub_rn(p1, x), p2);
  const double z = mul_rn(x, x), hz = mul_rn(0.5, z);
  // (-1)^k / (2k + 1)!, k = 1..8
  const double ps =
      horner(z, -0.16666666666666666, 0.008333333333333333, -0.0001984126984126984, 2.7557319223985893e-06,
             -2.505210838544172e-08, 1.6059043836821613e-10, -7.647163731819816e-13, 2.8114572543455206e-15);
  const double sa = add_rn(x, add_rn(mul_rn(mul_rn(z, x), ps), sub_rn(y, mul_rn(hz, y))));
  // (-1)^k / (2k)!, k = 2..8
  const double pc = horner(z, 0.041666666666666664, -0.001388888888888889, 2.48015873015873e-05, -2.755731922398589e-07,
                           2.08767569878681e-09, -1.1470745597729725e-11, 4.779477332387385e-14);
  const double w = sub_rn(1.0, hz);
  const double ca = add_rn(w, add_rn(sub_rn(sub_rn(1.0, w), hz), sub_rn(mul_rn(mul_rn(z, z), pc), mul_rn(x, y))));
  // Quadrant q rotates (sin, cos) by q quarter turns: a swap and signs. The signs multiply (a select of
  // v or 0 - v would put a floating-point operation under a condition, which GCC does not if-convert,
  // and the loop would not vectorise), and + 0 turns the -0 of a sign on an exact zero positive.
  const uint32_t odd = (mirror ^ q) & 1u;  // (integers, not bools: GCC vectorises no bool conversions)
  const double s = odd != 0u ? ca : sa, c = odd != 0u ? sa : ca;
  const double sign_s = (q & 2u) ? -1.0 : 1.0;         // sin < 0 in quadrants 2 and 3
  const double sign_c = ((q + 1u) & 2u) ? -1.0 : 1.0;  // cos < 0 in quadrants 1 and 2
  sin_out = add_rn(mul_rn(s, sign_s), 0.0);
  cos_out = add_rn(mul_rn(c, sign_c), 0.0);
}

SB_PHILOX_INLINE double box_muller_radius(uint32_t wa) { return sqrt_rn(mul_rn(-2.0, log_u24(wa))); }

// The pair (r cos theta, r sin theta) of the words (wa, wb).
SB_PHILOX_INLINE void box_muller(uint32_t wa, uint32_t wb, double& z_cos, double& z_sin) {
  const double rad = box_muller_radius(wa);
  double s, c;
  sincos_turn24(wb, s, c);
  z_cos = mul_rn(rad, c);
  z_sin = mul_rn(rad, s);
}

// Normal number idx (one element; the GPU kernels draw this way).
template <class T>
SB_PHILOX_INLINE T normal_at(uint64_t idx, Key2 k) {
  const Words4 r = draw(idx >> 2, k);
  const unsigned lane = static_cast<unsigned>(idx & 3u), p = 2u * (lane >> 1);
  double zc, zs;
  box_muller(r.w[p], r.w[p + 1], zc, zs);
  return static_cast<T>((lane & 1u) ? zs : zc);
}

}  // namespace sb::kern::philox
