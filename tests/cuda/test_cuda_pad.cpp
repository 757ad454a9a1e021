// CUDA parity tests of reflect padding and its adjoint (kernels/cuda/pad.cu), pads 0 to 3 at the
// minimum segment lengths, against the CPU kernel on random inputs with NaN-poisoned outputs. The
// forward is a copy and must be exact (0); the adjoint is held to 1e-12 / 1e-5 (relative, norm-wise).
// Tag [cuda]; skipped without a GPU (SB_REQUIRE_CUDA).
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "base/check.h"
#include "kernels/pad.h"

#include "support/parity.h"

using namespace sb::kern;
using namespace sb::test::parity;

namespace {

template <class T>
void pad_parity(const std::vector<int64_t>& len, int64_t pad, int64_t C, unsigned seed) {
  INFO(type_name<T>() << " reflect pad " << pad << " segments " << len.size() << " C " << C);
  const DeviceSegments s(len);
  const int64_t count = static_cast<int64_t>(len.size());
  const int64_t ni = C * total_of(len), np = C * (total_of(len) + 2 * pad * count);
  const auto x = random_vec<T>(ni, seed), gy = random_vec<T>(np, seed + 1);
  const DeviceBuffer<T> dx(x), dgy(gy);
  std::vector<T> y(np), gx(ni);
  reflect_pad_forward<T>(C, s.host_view(), pad, x.data(), y.data());
  reflect_pad_adjoint<T>(C, s.host_view(), pad, gy.data(), gx.data());
  Out<T> dy(np), dgx(ni);
  gpu::reflect_pad_forward<T>(C, s.view(), pad, dx.get(), dy.get());
  gpu::reflect_pad_adjoint<T>(C, s.view(), pad, dgy.get(), dgx.get());
  SB_REQUIRE_PARITY(dy.host(), y, 0.0);
  // The adjoint adds up to three padded frames in the CPU's order: expected exact too, held to the sum bound.
  SB_REQUIRE_PARITY(dgx.host(), gx, tol<T>());
}

}  // namespace

TEST_CASE("cuda reflect_pad: forward exact and adjoint CPU parity, pads 0 to 3 and minimum lengths", "[cuda]") {
  SB_REQUIRE_CUDA();
  unsigned seed = 400;
  for (int64_t pad = 0; pad <= 3; ++pad) {
    // Ragged with segments at the minimum length pad + 1 (a frame mirrored from both sides), and a single one.
    const std::vector<int64_t> ragged{pad + 1, 17, 64, pad + 2}, single{pad + 1};
    pad_parity<double>(ragged, pad, 5, seed++);
    pad_parity<float>(ragged, pad, 5, seed++);
    pad_parity<double>(single, pad, 3, seed++);
    pad_parity<float>({300}, pad, 2, seed++);
  }
}

TEST_CASE("cuda reflect_pad: host-side checks name the op", "[cuda]") {
  SB_REQUIRE_CUDA();
  const DeviceSegments s({3, 2});
  DeviceBuffer<double> x(2 * 5), y(2 * 13);
  CHECK_THROWS_WITH(gpu::reflect_pad_forward<double>(2, s.view(), 2, x.get(), y.get()),
                    Catch::Contains("[reflect_pad]") && Catch::Contains("pad + 1"));
}
