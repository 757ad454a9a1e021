// CUDA parity tests of the per-channel segment sums and their broadcast (kernels/cuda/segment_reduce.cu),
// per segment and in total, empty segments included, against the CPU kernel on random inputs with
// NaN-poisoned outputs. Sums: float64 1e-12, float32 1e-5 (relative, norm-wise) and identical bits on a
// repeat; the broadcast is a copy and must be exact. Tag [cuda]; skipped without a GPU (SB_REQUIRE_CUDA).
#include <catch2/catch.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "base/check.h"
#include "kernels/segment_reduce.h"

#include "support/parity.h"

using namespace sb::kern;
using namespace sb::test::parity;

namespace {

template <class T>
void segment_sum_parity(const std::vector<int64_t>& len, int64_t C, unsigned seed) {
  const DeviceSegments s(len);
  const int64_t count = static_cast<int64_t>(len.size()), n = C * total_of(len);
  const auto x = random_vec<T>(n, seed);
  const DeviceBuffer<T> dx(x);
  for (bool per_segment : {true, false}) {
    INFO(type_name<T>() << " segments " << count << " C " << C << (per_segment ? " per segment" : " total"));
    const int64_t ny = per_segment ? count * C : C;
    std::vector<T> y(ny);
    segment_channel_sum<T>(C, s.host_view(), per_segment, x.data(), y.data());
    std::vector<T> first;
    for (int rep = 0; rep < 2; ++rep) {
      Out<T> dy(ny);
      gpu::segment_channel_sum<T>(C, s.view(), per_segment, dx.get(), dy.get());
      const auto r = dy.host();
      SB_REQUIRE_PARITY(r, y, tol<T>());
      if (rep == 0)
        first = r;
      else
        REQUIRE(same_bits(r, first));
    }
    const auto v = random_vec<T>(ny, seed + 7);
    const DeviceBuffer<T> dv(v);
    std::vector<T> xb(n);
    segment_channel_broadcast<T>(C, s.host_view(), per_segment, v.data(), xb.data());
    Out<T> dxb(n);
    gpu::segment_channel_broadcast<T>(C, s.view(), per_segment, dv.get(), dxb.get());
    SB_REQUIRE_PARITY(dxb.host(), xb, 0.0);
  }
}

}  // namespace

TEST_CASE("cuda segment_channel_sum and broadcast: CPU parity per segment and in total", "[cuda]") {
  SB_REQUIRE_CUDA();
  unsigned seed = 500;
  for (const auto& len : std::vector<std::vector<int64_t>>{{3, 17, 64, 1}, {40}, {300, 5, 513}, {4, 0, 6, 0}}) {
    segment_sum_parity<double>(len, 6, seed++);
    segment_sum_parity<float>(len, 6, seed++);
  }
}
