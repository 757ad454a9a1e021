// CUDA parity tests of the Philox draws (kernels/cuda/random.cu) against the CPU kernels
// (kernels/random.h). Uniform draws must equal the CPU's bit for bit (tolerance 0);
// normal draws run the same double Box-Muller with the device's log/cos, so float64 is held to 1e-15
// (norm-wise relative; each element within 4e-15 relative) and float32 to equality or one ulp per element.
// The counter offset lives in device memory and is read there (changing it on the device changes the draw)
// and add_to_counter advances it there.
// The same GPU call twice gives identical bits. Tag [cuda]; skipped without a GPU (SB_REQUIRE_CUDA).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "base/check.h"
#include "kernels/random.h"

#include "support/parity.h"

using namespace sb::kern;
using namespace sb::test::parity;

namespace {

constexpr uint64_t kSeed = 0x0123456789abcdefull, kStream = 7;

template <class T>
std::vector<T> gpu_uniform(int64_t n, uint64_t seed, uint64_t stream, const DeviceBuffer<int64_t>& offset) {
  DeviceBuffer<T> out(static_cast<size_t>(n));
  out.poison();
  gpu::random_uniform<T>(out.get(), n, seed, stream, offset.get());
  return out.download();
}
template <class T>
std::vector<T> gpu_normal(int64_t n, uint64_t seed, uint64_t stream, const DeviceBuffer<int64_t>& offset) {
  DeviceBuffer<T> out(static_cast<size_t>(n));
  out.poison();
  gpu::random_normal<T>(out.get(), n, seed, stream, offset.get());
  return out.download();
}

template <class T>
void uniform_parity(int64_t n, int64_t offset) {
  INFO(type_name<T>() << " uniform n " << n << " offset " << offset);
  std::vector<T> cpu(static_cast<size_t>(n));
  random_uniform<T>(cpu.data(), n, kSeed, kStream, &offset);
  const DeviceBuffer<int64_t> doff(std::vector<int64_t>{offset});
  const auto a = gpu_uniform<T>(n, kSeed, kStream, doff);
  SB_REQUIRE_PARITY(a, cpu, 0.0);
  REQUIRE(same_bits(a, cpu));
  REQUIRE(same_bits(gpu_uniform<T>(n, kSeed, kStream, doff), a));  // determinism
}

// Within one ulp: equal, or the next float either way.
bool within_one_ulp(float got, float want) {
  return got == want || got == std::nextafter(want, std::numeric_limits<float>::infinity()) ||
         got == std::nextafter(want, -std::numeric_limits<float>::infinity());
}

template <class T>
void normal_parity(int64_t n, int64_t offset) {
  INFO(type_name<T>() << " normal n " << n << " offset " << offset);
  std::vector<T> cpu(static_cast<size_t>(n));
  random_normal<T>(cpu.data(), n, kSeed, kStream, &offset);
  const DeviceBuffer<int64_t> doff(std::vector<int64_t>{offset});
  const auto a = gpu_normal<T>(n, kSeed, kStream, doff);
  REQUIRE(same_bits(gpu_normal<T>(n, kSeed, kStream, doff), a));  // determinism
  if constexpr (std::is_same<T, double>::value) {
    SB_REQUIRE_PARITY(a, cpu, 1e-15);
    int64_t far = 0, first_far = -1;
    for (int64_t i = 0; i < n; ++i)
      if (!(std::abs(a[i] - cpu[i]) <= 4e-15 * std::abs(cpu[i]))) {
        if (first_far < 0) first_far = i;
        ++far;
      }
    INFO("elements beyond 4e-15 relative: " << far << " (first " << first_far << ")");
    REQUIRE(far == 0);
  } else {
    int64_t exact = 0, far = 0, first_far = -1;
    for (int64_t i = 0; i < n; ++i) {
      if (a[i] == cpu[i]) ++exact;
      if (!within_one_ulp(a[i], cpu[i])) {
        if (first_far < 0) first_far = i;
        ++far;
      }
    }
    INFO("equal " << exact << " of " << n << "; beyond one ulp " << far << " (first " << first_far << ")");
    REQUIRE(far == 0);
    SB_REQUIRE_PARITY(a, cpu, 1e-6);
  }
}

}  // namespace

TEST_CASE("cuda random_uniform: equals the CPU bit for bit, float and double, offsets and sizes", "[cuda]") {
  SB_REQUIRE_CUDA();
  for (int64_t offset : {int64_t(12345), int64_t(0), (int64_t(1) << 33) - 7}) {  // the last crosses 2^32
    for (int64_t n : {int64_t(1), int64_t(1000003)}) {
      uniform_parity<double>(n, offset);
      uniform_parity<float>(n, offset);
    }
  }
}

TEST_CASE("cuda random_normal: double to 1e-15, float equal or within one ulp", "[cuda]") {
  SB_REQUIRE_CUDA();
  for (int64_t offset : {int64_t(12345), (int64_t(1) << 33) - 7}) {
    for (int64_t n : {int64_t(1), int64_t(1000003)}) {
      normal_parity<double>(n, offset);
      normal_parity<float>(n, offset);
    }
  }
}

TEST_CASE("cuda random: the counter offset is read from device memory at launch", "[cuda]") {
  SB_REQUIRE_CUDA();
  const int64_t n = 4099;
  DeviceBuffer<int64_t> doff(std::vector<int64_t>{12345});
  const auto a = gpu_uniform<double>(n, kSeed, kStream, doff);
  // The same host arguments with a new offset on the device: the draw moves on, as the CPU's with that offset.
  doff.upload({12345 + n});
  const auto b = gpu_uniform<double>(n, kSeed, kStream, doff);
  std::vector<double> want(n);
  const int64_t moved = 12345 + n;
  random_uniform<double>(want.data(), n, kSeed, kStream, &moved);
  REQUIRE(same_bits(b, want));
  REQUIRE_FALSE(same_bits(a, b));
  // Key: seed and stream both take part.
  REQUIRE_FALSE(same_bits(gpu_uniform<double>(n, kSeed, kStream + 1, doff), b));
  REQUIRE_FALSE(same_bits(gpu_uniform<double>(n, kSeed + 1, kStream, doff), b));
}

TEST_CASE("cuda random: n = 0 is a no-op and a negative n names the op", "[cuda]") {
  SB_REQUIRE_CUDA();
  const DeviceBuffer<int64_t> doff(std::vector<int64_t>{0});
  gpu::random_uniform<float>(nullptr, 0, kSeed, kStream, doff.get());
  gpu::random_normal<double>(nullptr, 0, kSeed, kStream, doff.get());
  DeviceBuffer<float> out(4);
  CHECK_THROWS_WITH(gpu::random_uniform<float>(out.get(), -1, kSeed, kStream, doff.get()),
                    Catch::Contains("[random_uniform]"));
  CHECK_THROWS_WITH(gpu::random_normal<float>(out.get(), 4, kSeed, kStream, nullptr),
                    Catch::Contains("[random_normal]"));
}

TEST_CASE("cuda add_to_counter: adds n to the device counter once per call", "[cuda]") {
  SB_REQUIRE_CUDA();
  DeviceBuffer<int64_t> off(std::vector<int64_t>{5});
  gpu::add_to_counter(off.get(), 7);
  CHECK(off.download() == std::vector<int64_t>{12});
  gpu::add_to_counter(off.get(), 1000003);
  gpu::add_to_counter(off.get(), 0);
  CHECK(off.download() == std::vector<int64_t>{1000015});
}
