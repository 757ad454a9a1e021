// Parity of the CUDA gradient-penalty seed (kernels/cuda/gradient_penalty.cu) with its CPU reference
// (kernels/cpu/gradient_penalty.cpp): penalty and seed for C = 11 and 261 channels on ragged, long and
// single-frame segments, a zero-norm frame (seed exactly 0 there), and the penalty alone (no seed, no
// coef) giving the same bits. Inputs are random and non-zero; GPU outputs start poisoned (NaN).
// Tolerances (relative error, SB_REQUIRE_PARITY): 1e-12 float64, 1e-5 float32. Tag [cuda]: skipped
// without a GPU, a failure under SKELBLEND_REQUIRE_GPU=1.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/gradient_penalty.h"

#include "support/cuda.h"
#include "support/kernel_test.h"

namespace kern = sb::kern;
using sb::test::DeviceBuffer;
using sb::test::DeviceSegments;
using sb::test::same_bits;
using sb::test::total_of;

namespace {

template <class T>
double tol() {
  return sb::test::parity_tol<T>();
}

// Random values in [lo, hi), none closer to 0 than 1e-3.
template <class T>
std::vector<T> nonzero(size_t n, unsigned seed, double lo = -1.0, double hi = 1.0) {
  std::vector<T> v = sb::test::random_vec<T>(n, seed, lo, hi);
  for (T& x : v)
    if (std::abs(static_cast<double>(x)) < 1e-3) x = T(0.5);
  return v;
}

template <class T>
void check_penalty(int64_t C, const std::vector<int64_t>& lens) {
  const int64_t total = total_of(lens);
  const size_t n = static_cast<size_t>(C * total);
  auto g = nonzero<T>(n, 13);
  for (int64_t c = 0; c < C; ++c) g[static_cast<size_t>(c * lens[0])] = T(0);  // frame 0 of segment 0: norm 0
  const auto coef = nonzero<T>(lens.size(), 14, 0.5, 2.0);
  DeviceSegments ds(lens);
  std::vector<T> ref_pen(lens.size(), T(-1)), ref_seed(n, T(-1));
  kern::gradient_penalty_seed<T>(C, ds.host_view(), g.data(), coef.data(), ref_pen.data(), ref_seed.data());
  DeviceBuffer<T> dg(g), dcoef(coef), dpen(lens.size()), dseed(n);
  dpen.poison();
  dseed.poison();
  kern::gpu::gradient_penalty_seed<T>(C, ds.view(), dg.get(), dcoef.get(), dpen.get(), dseed.get());
  const std::vector<T> pen = dpen.download(), seed = dseed.download();
  SB_REQUIRE_PARITY(pen, ref_pen, tol<T>());
  SB_REQUIRE_PARITY(seed, ref_seed, tol<T>());
  for (int64_t c = 0; c < C; ++c) CHECK(seed[static_cast<size_t>(c * lens[0])] == T(0));
  // Penalty only (no seed, no coef): the same bits.
  dpen.poison();
  kern::gpu::gradient_penalty_seed<T>(C, ds.view(), dg.get(), static_cast<const T*>(nullptr), dpen.get(),
                                      static_cast<T*>(nullptr));
  CHECK(same_bits(dpen.download(), pen));
}

}  // namespace

TEMPLATE_TEST_CASE("cuda gradient_penalty_seed: penalty and seed match the CPU kernel", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  const std::vector<std::vector<int64_t>> lengths = {{3, 17, 64}, {700}, {1, 130, 5}};
  for (int64_t C : {int64_t(11), int64_t(261)})
    for (const auto& lens : lengths) {
      INFO("C " << C << ", " << lens.size() << " segments, first length " << lens[0]);
      check_penalty<TestType>(C, lens);
    }
}
