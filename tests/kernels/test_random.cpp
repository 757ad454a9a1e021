// Kernel-level tests of the Philox random numbers (kernels/random.h, SPEC §5): the Random123 known-answer
// vectors, the documented uniform/normal transforms, the accuracy of the normals' own ln and sin/cos over
// every argument they can get (against long double and against the C library), size, thread and SIMD
// width independence, offsets.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "kernels/cpu/simd.h"
#include "kernels/philox_core.h"
#include "kernels/random.h"

#include "support/kernel_test.h"

using namespace sb::kern;

namespace {
using sb::kern::cpu::SimdWidth;
using sb::test::random_vec;
using sb::test::same_bits;
using sb::test::Seg;
using sb::test::with_threads;

// One unit in the last place of a double of magnitude |r|.
double ulp_of(long double r) { return std::ldexp(1.0, std::ilogb(static_cast<double>(std::fabs(r))) - 52); }

// The reduction of sincos_turn24 written out again: theta = 2 pi k 2^-24 lies a = jj 2 pi 2^-24 (in
// [0, pi/4]) from the nearest multiple of pi/2 on the side given by `mirror`, and sin/cos(theta) are
// +-sin or +-cos of a. Applied to long double sinl/cosl of a (whose own argument is within 2^-63 relative),
// this is the exact value to long double precision even where sin or cos is near zero.
void sincos_reference(uint32_t k, long double& s, long double& c) {
  const long double step = 6.283185307179586476925286766559005768L / 16777216.0L;
  const uint32_t q = k >> 22, j = k & 0x3FFFFFu;
  const bool mirror = j > 0x200000u;
  const long double a = static_cast<long double>(mirror ? 0x400000u - j : j) * step;
  const bool odd = mirror != ((q & 1u) != 0u);
  s = odd ? std::cos(a) : std::sin(a);
  c = odd ? std::sin(a) : std::cos(a);
  if (q == 2 || q == 3) s = -s;
  if (q == 1 || q == 2) c = -c;
}

}  // namespace

TEST_CASE("philox4x32_10: Random123 known-answer vectors", "[kernels]") {
  using A4 = std::array<uint32_t, 4>;
  CHECK(philox4x32_10({0, 0, 0, 0}, {0, 0}) == A4{0x6627e8d5u, 0xe169c58du, 0xbc57ac4cu, 0x9b00dbd8u});
  CHECK(philox4x32_10({0xffffffffu, 0xffffffffu, 0xffffffffu, 0xffffffffu}, {0xffffffffu, 0xffffffffu}) ==
        A4{0x408f276du, 0x41c83b0eu, 0xa20bc7c6u, 0x6d5451fdu});
  CHECK(philox4x32_10({0x243f6a88u, 0x85a308d3u, 0x13198a2eu, 0x03707344u}, {0xa4093822u, 0x299f31d0u}) ==
        A4{0xd16cfe09u, 0x94fdccebu, 0x5001e420u, 0x24126ea1u});
}

TEST_CASE("random_uniform: follows the documented counter, key and 24-bit transform", "[kernels]") {
  const uint64_t seed = 0x0123456789abcdefull, stream = 7;
  const int64_t offset = 1000, n = 257;
  std::vector<double> u(n);
  random_uniform(u.data(), n, seed, stream, &offset);
  const std::array<uint32_t, 2> key{0x89abcdefu, 0x01234567u ^ 7u};
  for (int64_t i = 0; i < n; ++i) {
    const uint64_t idx = static_cast<uint64_t>(offset + i);
    const auto r = philox4x32_10({static_cast<uint32_t>(idx), static_cast<uint32_t>(idx >> 32), 0, 0}, key);
    REQUIRE(u[i] == std::ldexp(static_cast<double>(r[0] >> 8), -24));
  }
}

TEST_CASE("random_normal: follows the documented counters and Box-Muller pairs", "[kernels]") {
  const uint64_t seed = 42, stream = 3;
  const std::array<uint32_t, 2> key{42u, 3u};
  double worst = 0;
  // Block counters past 2^32 (the counter's high word), and a draw that wraps around 2^64.
  for (const int64_t offset : {(int64_t(1) << 35) + 5, int64_t(-3)}) {
    const int64_t n = 129;
    std::vector<double> z(n);
    random_normal(z.data(), n, seed, stream, &offset);
    for (int64_t i = 0; i < n; ++i) {
      // Four normals per counter value: block idx >> 2, Box-Muller pair (r0, r1) for lanes 0-1, (r2, r3) for 2-3.
      const uint64_t idx = static_cast<uint64_t>(offset + i), blk = idx >> 2;
      const auto r = philox4x32_10({static_cast<uint32_t>(blk), static_cast<uint32_t>(blk >> 32), 0, 0}, key);
      const unsigned lane = static_cast<unsigned>(idx & 3), p = 2 * (lane >> 1);
      double zc, zs;
      philox::box_muller(r[p], r[p + 1], zc, zs);
      REQUIRE(z[i] == (lane & 1 ? zs : zc));
      // The one-element form the GPU kernel draws with gives the same value as the CPU's whole blocks.
      REQUIRE(z[i] == philox::normal_at<double>(idx, philox::make_key(seed, stream)));
      // The documented formula through the C library, where 2 pi u2 is rounded to double first.
      const double u1 = std::ldexp(static_cast<double>((r[p] >> 8) + 1u), -24);
      const double u2 = std::ldexp(static_cast<double>(r[p + 1] >> 8), -24);
      const double rad = std::sqrt(-2.0 * std::log(u1)), theta = 6.283185307179586476925286766559 * u2;
      const double libm = lane & 1 ? rad * std::sin(theta) : rad * std::cos(theta);
      worst = std::max(worst, std::abs(z[i] - libm) / std::max(rad, 1.0));
    }
  }
  // Both within about an ulp of the true value; the rounding of theta alone is up to 2 pi 2^-53 ~ 7e-16.
  CHECK(worst < 2e-15);
}

TEST_CASE("log_u24: ln u1 within 0.75 ulp over all 2^24 arguments, 1 ulp from std::log", "[kernels]") {
  // Measured: 0.740 ulp against logl; 7 % of the values differ from glibc's log, by 1 ulp.
  double worst = 0, worst_libm = 0;
  int64_t differ = 0;
  for (uint32_t m = 1; m <= (1u << 24); ++m) {
    const uint32_t wa = ((m - 1u) << 8) | (m & 0xFFu);  // the low 8 bits of the word are ignored
    const double got = philox::log_u24(wa);
    if (m == (1u << 24)) {
      CHECK(got == 0.0);  // u1 = 1
      continue;
    }
    const long double ref = std::log(static_cast<long double>(m) / 16777216.0L);
    worst = std::max(worst, static_cast<double>(std::fabs(got - ref)) / ulp_of(ref));
    const double libm = std::log(std::ldexp(static_cast<double>(m), -24));
    if (libm != got) {
      ++differ;
      worst_libm = std::max(worst_libm, std::abs(libm - got) / ulp_of(ref));
    }
  }
  INFO("largest error " << worst << " ulp; " << differ << " of 2^24 differ from std::log by up to " << worst_libm
                        << " ulp");
  CHECK(worst <= 0.75);
  CHECK(worst_libm <= 1.0);
  CHECK(differ < (int64_t(1) << 24) / 8);
}

TEST_CASE("sincos_turn24: sin and cos of 2 pi k 2^-24 within 0.8 ulp over all 2^24 angles", "[kernels]") {
  // Measured: 0.779 ulp for both against long double; against std::sin/std::cos of 2 pi u2 rounded to
  // double, within 6.9e-16 absolute (that rounding of the angle, not the functions, makes the difference).
  double worst_s = 0, worst_c = 0, worst_libm = 0;
  int64_t bad = 0;
  for (uint32_t k = 0; k < (1u << 24); ++k) {
    double s, c;
    philox::sincos_turn24((k << 8) | (k & 0xFFu), s, c);  // the low 8 bits of the word are ignored
    long double rs, rc;
    sincos_reference(k, rs, rc);
    // Exactly 0 at multiples of pi/2, and a positive zero (0 - v, not -v); never a NaN or an infinity.
    bad += (rs == 0) != (s == 0) || (rc == 0) != (c == 0) || std::signbit(s) != (s < 0) || std::signbit(c) != (c < 0) ||
           !std::isfinite(s) || !std::isfinite(c);
    if (rs != 0) worst_s = std::max(worst_s, static_cast<double>(std::fabs(s - rs)) / ulp_of(rs));
    if (rc != 0) worst_c = std::max(worst_c, static_cast<double>(std::fabs(c - rc)) / ulp_of(rc));
    if (k % 16 == 0) {
      const double theta = 6.283185307179586476925286766559 * std::ldexp(static_cast<double>(k), -24);
      worst_libm = std::max({worst_libm, std::abs(s - std::sin(theta)), std::abs(c - std::cos(theta))});
    }
  }
  INFO("sin " << worst_s << " ulp, cos " << worst_c << " ulp, against the C library " << worst_libm);
  CHECK(bad == 0);
  CHECK(worst_s <= 0.8);
  CHECK(worst_c <= 0.8);
  CHECK(worst_libm < 7.5e-16);
}

TEST_CASE("random_uniform: values in 0 <= u < 1 with plausible moments over 1e5 draws", "[kernels]") {
  const int64_t n = 100000, offset = 0;
  std::vector<float> uf(n);
  std::vector<double> ud(n);
  random_uniform(uf.data(), n, 1, 0, &offset);
  random_uniform(ud.data(), n, 1, 0, &offset);
  double sum = 0, sum2 = 0;
  for (int64_t i = 0; i < n; ++i) {
    REQUIRE(ud[i] >= 0.0);
    REQUIRE(ud[i] < 1.0);
    REQUIRE(uf[i] >= 0.0f);
    REQUIRE(uf[i] < 1.0f);
    REQUIRE(static_cast<double>(uf[i]) == ud[i]);  // 24 bits are exact in float
    sum += ud[i];
    sum2 += ud[i] * ud[i];
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  // Standard errors: mean 0.29/sqrt(n) ~ 1e-3, variance ~ 3e-4; bounds are ~5 sigma.
  CHECK(std::abs(mean - 0.5) < 5e-3);
  CHECK(std::abs(var - 1.0 / 12.0) < 2e-3);
}

TEST_CASE("random_normal: plausible mean, variance and tails over 1e5 draws", "[kernels]") {
  const int64_t n = 100000, offset = 12345;
  std::vector<double> z(n);
  random_normal(z.data(), n, 2024, 1, &offset);
  double sum = 0, sum2 = 0, sum4 = 0;
  int64_t beyond2 = 0;
  for (double v : z) {
    REQUIRE(std::isfinite(v));
    sum += v;
    sum2 += v * v;
    sum4 += v * v * v * v;
    beyond2 += std::abs(v) > 2.0;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean, kurt = sum4 / n;
  CHECK(std::abs(mean) < 0.02);                           // se 3.2e-3
  CHECK(std::abs(var - 1.0) < 0.03);                      // se 4.5e-3
  CHECK(std::abs(kurt - 3.0) < 0.2);                      // se ~0.025
  CHECK(std::abs(double(beyond2) / n - 0.0455) < 0.005);  // P(|z| > 2) = 4.55%
}

TEST_CASE("random_normal: float32 draw is the float64 draw rounded to float", "[kernels]") {
  const int64_t n = 20000, offset = 77;
  std::vector<float> zf(n);
  std::vector<double> zd(n);
  random_normal(zf.data(), n, 99, 4, &offset);
  random_normal(zd.data(), n, 99, 4, &offset);
  for (int64_t i = 0; i < n; ++i) REQUIRE(zf[i] == static_cast<float>(zd[i]));
}

TEST_CASE("random: element i does not depend on n, offset shifts the stream, keys differ", "[kernels]") {
  const int64_t zero = 0, shift = 37;
  std::vector<double> big(10000), small(100), shifted(100), other_stream(100), other_seed(100);
  random_normal(big.data(), 10000, 5, 2, &zero);
  random_normal(small.data(), 100, 5, 2, &zero);
  random_normal(shifted.data(), 100, 5, 2, &shift);
  random_normal(other_stream.data(), 100, 5, 3, &zero);
  random_normal(other_seed.data(), 100, 6, 2, &zero);
  int same_stream = 0, same_seed = 0;
  for (int i = 0; i < 100; ++i) {
    REQUIRE(small[i] == big[i]);
    REQUIRE(shifted[i] == big[i + shift]);
    same_stream += other_stream[i] == small[i];
    same_seed += other_seed[i] == small[i];
  }
  CHECK(same_stream == 0);
  CHECK(same_seed == 0);

  std::vector<float> ub(5000), us(10), ush(10);
  random_uniform(ub.data(), 5000, 5, 2, &zero);
  random_uniform(us.data(), 10, 5, 2, &zero);
  random_uniform(ush.data(), 10, 5, 2, &shift);
  for (int i = 0; i < 10; ++i) {
    REQUIRE(us[i] == ub[i]);
    REQUIRE(ush[i] == ub[i + shift]);
  }
}

TEST_CASE("random: bit-identical for 1, 2 and 3 threads and every SIMD width, equal to normal_at", "[kernels]") {
  const int64_t n = 50001, offset = 3;
  std::vector<float> ref_u(n), ref_z(n);
  std::vector<double> ref_zd(n);
  const SimdWidth saved = cpu::simd_width();
  cpu::set_simd_width(SimdWidth::SSE2);
  with_threads(1, [&] {
    random_uniform(ref_u.data(), n, 11, 1, &offset);
    random_normal(ref_z.data(), n, 11, 1, &offset);
    random_normal(ref_zd.data(), n, 11, 1, &offset);
  });
  // The scalar one-element form (the GPU kernel's) gives the vector loops' bits.
  const philox::Key2 key = philox::make_key(11, 1);
  for (int64_t i = 0; i < n; ++i) {
    REQUIRE(ref_zd[i] == philox::normal_at<double>(static_cast<uint64_t>(offset + i), key));
    REQUIRE(ref_z[i] == philox::normal_at<float>(static_cast<uint64_t>(offset + i), key));
  }
  for (int wi = 0; wi < cpu::kSimdWidths; ++wi) {
    const auto w = static_cast<SimdWidth>(wi);
    if (!cpu::simd_supported(w)) {
      WARN("SIMD width " << cpu::simd_name(w) << " not supported by this CPU or build: not checked");
      continue;
    }
    cpu::set_simd_width(w);
    for (int t : {1, 2, 3}) {
      std::vector<float> u(n), z(n);
      std::vector<double> zd(n);
      with_threads(t, [&] {
        random_uniform(u.data(), n, 11, 1, &offset);
        random_normal(z.data(), n, 11, 1, &offset);
        random_normal(zd.data(), n, 11, 1, &offset);
      });
      INFO(cpu::simd_name(w) << ", " << t << " threads");
      CHECK(same_bits(u, ref_u));
      CHECK(same_bits(z, ref_z));
      CHECK(same_bits(zd, ref_zd));
    }
  }
  cpu::set_simd_width(saved);
}
