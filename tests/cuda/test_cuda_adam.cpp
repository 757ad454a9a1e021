// CUDA parity tests of the Adam update (kernels/cuda/adam.cu) against the CPU kernel (kernels/adam.h):
// 3 steps of increment_step + adam_update on the GPU against *step += 1 + kern::adam_update on the CPU,
// float64 1e-12, float32 1e-5 (norm-wise relative; only pow differs). The same GPU update twice gives
// identical bits. Tag [cuda]; skipped without a GPU (SB_REQUIRE_CUDA).
#include <catch2/catch.hpp>

#include <cstdint>
#include <type_traits>
#include <vector>

#include "kernels/adam.h"

#include "support/parity.h"

using namespace sb::kern;
using namespace sb::test::parity;

namespace {

template <class T>
void adam_parity(int64_t n, unsigned seed) {
  INFO(type_name<T>() << " adam n " << n);
  AdamHyper h;
  h.lr = 1e-3;
  h.beta1 = 0.9;
  h.beta2 = 0.999;
  h.eps = 1e-8;
  // Non-zero moments (v >= 0) so every term of the update takes part from the first step.
  std::vector<T> p = random_vec<T>(n, seed), m = random_vec<T>(n, seed + 1, -0.1, 0.1),
                 v = random_vec<T>(n, seed + 2, 0.0, 0.01);
  DeviceBuffer<T> dp(p), dm(m), dv(v);
  DeviceBuffer<int64_t> dstep(std::vector<int64_t>{0});
  int64_t step = 0;
  const double tol = std::is_same<T, double>::value ? 1e-12 : 1e-5;
  for (int s = 1; s <= 3; ++s) {
    INFO("step " << s);
    const auto g = random_vec<T>(n, seed + 10 + s, -2.0, 2.0);
    const DeviceBuffer<T> dg(g);
    step += 1;
    adam_update<T>(n, p.data(), g.data(), m.data(), v.data(), &step, h);
    gpu::increment_step(dstep.get());
    gpu::adam_update<T>(n, dp.get(), dg.get(), dm.get(), dv.get(), dstep.get(), h);
    REQUIRE(dstep.download() == std::vector<int64_t>{step});
    SB_REQUIRE_PARITY(dm.download(), m, tol);
    SB_REQUIRE_PARITY(dv.download(), v, tol);
    SB_REQUIRE_PARITY(dp.download(), p, tol);
  }
}

}  // namespace

TEST_CASE("cuda adam_update: three steps with increment_step match the CPU, float and double", "[cuda]") {
  SB_REQUIRE_CUDA();
  for (int64_t n : {int64_t(1), int64_t(4099), int64_t(1000003)}) {
    adam_parity<double>(n, 600);
    adam_parity<float>(n, 700);
  }
}

TEST_CASE("cuda adam_update: the same update twice gives identical bits", "[cuda]") {
  SB_REQUIRE_CUDA();
  const int64_t n = 70001;
  const auto p = random_vec<float>(n, 1), g = random_vec<float>(n, 2), m = random_vec<float>(n, 3, -0.1, 0.1),
             v = random_vec<float>(n, 4, 0.0, 0.01);
  std::vector<std::vector<float>> results;
  for (int rep = 0; rep < 2; ++rep) {
    DeviceBuffer<float> dp(p), dm(m), dv(v);
    const DeviceBuffer<float> dg(g);
    const DeviceBuffer<int64_t> dstep(std::vector<int64_t>{5});
    gpu::adam_update<float>(n, dp.get(), dg.get(), dm.get(), dv.get(), dstep.get(), AdamHyper{});
    results.push_back(dp.download());
  }
  REQUIRE(same_bits(results[0], results[1]));
}

TEST_CASE("cuda increment_step: adds one on the device", "[cuda]") {
  SB_REQUIRE_CUDA();
  DeviceBuffer<int64_t> step(std::vector<int64_t>{41});
  gpu::increment_step(step.get());
  REQUIRE(step.download() == std::vector<int64_t>{42});
  gpu::increment_step(step.get());
  REQUIRE(step.download() == std::vector<int64_t>{43});
}
