// CUDA parity tests of linear resampling and its adjoint (kernels/cuda/resample.cu), up- and
// down-sampling, ragged and single segments, against the CPU kernel on random inputs with NaN-poisoned
// outputs. Tolerances (relative, norm-wise): float64 1e-12, float32 1e-5; the same GPU call twice must
// give identical bits. Tag [cuda]; skipped without a GPU (SB_REQUIRE_CUDA).
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "base/check.h"
#include "kernels/resample.h"

#include "support/parity.h"

using namespace sb::kern;
using namespace sb::test::parity;

namespace {

template <class T>
void resample_parity(const std::vector<int64_t>& in_len, const std::vector<int64_t>& out_len, int64_t C,
                     unsigned seed) {
  INFO(type_name<T>() << " resample segments " << in_len.size() << " C " << C);
  const DeviceSegments in(in_len), out(out_len);
  const int64_t ni = C * total_of(in_len), no = C * total_of(out_len);
  const auto x = random_vec<T>(ni, seed), gy = random_vec<T>(no, seed + 1);
  const DeviceBuffer<T> dx(x), dgy(gy);
  std::vector<T> y(no), gx(ni);
  resample_linear_forward<T>(C, in.host_view(), out.host_view(), x.data(), y.data());
  resample_linear_adjoint<T>(C, in.host_view(), out.host_view(), gy.data(), gx.data());
  std::vector<T> first_y, first_gx;
  for (int rep = 0; rep < 2; ++rep) {
    Out<T> dy(no), dgx(ni);
    gpu::resample_linear_forward<T>(C, in.view(), out.view(), dx.get(), dy.get());
    gpu::resample_linear_adjoint<T>(C, in.view(), out.view(), dgy.get(), dgx.get());
    const auto ry = dy.host(), rgx = dgx.host();
    SB_REQUIRE_PARITY(ry, y, tol<T>());
    SB_REQUIRE_PARITY(rgx, gx, tol<T>());
    if (rep == 0) {
      first_y = ry;
      first_gx = rgx;
    } else {
      REQUIRE(same_bits(ry, first_y));
      REQUIRE(same_bits(rgx, first_gx));
    }
  }
}

}  // namespace

TEST_CASE("cuda resample_linear: forward and adjoint CPU parity, up- and down-sampling, ragged and single", "[cuda]") {
  SB_REQUIRE_CUDA();
  const std::vector<int64_t> in{3, 17, 64, 1};
  unsigned seed = 300;
  for (const auto& out : std::vector<std::vector<int64_t>>{
           {6, 34, 128, 5},  // up
           {2, 8, 31, 1},    // down
           {7, 9, 64, 1},    // mixed, including an identity segment
       }) {
    resample_parity<double>(in, out, 5, seed++);
    resample_parity<float>(in, out, 5, seed++);
  }
  resample_parity<double>({40}, {97}, 3, seed++);
  resample_parity<float>({40}, {97}, 3, seed++);
  resample_parity<double>({513}, {40}, 2, seed++);
  resample_parity<float>({513}, {40}, 2, seed++);
  resample_parity<double>({1, 2}, {5, 1}, 2, seed++);  // single-frame input and output
}

TEST_CASE("cuda resample_linear: host-side checks name the op", "[cuda]") {
  SB_REQUIRE_CUDA();
  const DeviceSegments s({3, 2}), t({3});
  DeviceBuffer<double> x(2 * 5), y(2 * 13);
  CHECK_THROWS_WITH(gpu::resample_linear_forward<double>(2, s.view(), t.view(), x.get(), y.get()),
                    Catch::Contains("[resample_linear]"));
}
