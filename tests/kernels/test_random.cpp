// Kernel-level tests of the Philox random numbers (kernels/random.h, SPEC §5): the Random123 known-answer
// vectors, the documented uniform/normal transforms, size and thread independence, offsets.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <vector>

#include "kernels/philox_core.h"
#include "kernels/random.h"

#include "support/kernel_test.h"

using namespace sb::kern;

namespace {
using sb::test::random_vec;
using sb::test::same_bits;
using sb::test::Seg;
using sb::test::with_threads;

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

TEST_CASE("random_normal: follows the documented Box-Muller in double", "[kernels]") {
  const uint64_t seed = 42, stream = 3;
  const std::array<uint32_t, 2> key{42u, 3u};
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
      const double u1 = std::ldexp(static_cast<double>((r[p] >> 8) + 1u), -24);
      const double u2 = std::ldexp(static_cast<double>(r[p + 1] >> 8), -24);
      const double rad = std::sqrt(-2.0 * std::log(u1)), theta = 6.283185307179586476925286766559 * u2;
      REQUIRE(z[i] == (lane & 1 ? rad * std::sin(theta) : rad * std::cos(theta)));
      // The one-element form the GPU kernel draws with gives the same value as the CPU's whole blocks.
      REQUIRE(z[i] == philox::normal_at<double>(idx, philox::make_key(seed, stream)));
    }
  }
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

TEST_CASE("random: bit-identical for 1, 2 and 3 threads", "[kernels]") {
  const int64_t n = 50001, offset = 3;
  std::vector<float> ref_u(n), ref_z(n);
  std::vector<double> ref_zd(n);
  with_threads(1, [&] {
    random_uniform(ref_u.data(), n, 11, 1, &offset);
    random_normal(ref_z.data(), n, 11, 1, &offset);
    random_normal(ref_zd.data(), n, 11, 1, &offset);
  });
  for (int t : {2, 3}) {
    std::vector<float> u(n), z(n);
    std::vector<double> zd(n);
    with_threads(t, [&] {
      random_uniform(u.data(), n, 11, 1, &offset);
      random_normal(z.data(), n, 11, 1, &offset);
      random_normal(zd.data(), n, 11, 1, &offset);
    });
    CHECK(same_bits(u, ref_u));
    CHECK(same_bits(z, ref_z));
    CHECK(same_bits(zd, ref_zd));
  }
}
