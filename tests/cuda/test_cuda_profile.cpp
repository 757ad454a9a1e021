// The kernel profile (kernels/cuda/profile.h) on a GPU: every launch of known kernels is counted once
// under the phase, family and op it ran in, with a finite non-negative time, and nothing is recorded when
// the profile is off. Tag [cuda]; it skips without a GPU (SB_REQUIRE_CUDA). The phase scopes and the
// CPU-only build's "[profile] has no CUDA build" are tests/kernels/test_no_cuda.cpp.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "kernels/cuda/profile.h"
#include "kernels/cuda_backend.h"
#include "kernels/elementwise.h"
#include "kernels/reduce.h"

#include "support/cuda.h"

using namespace sb::kern;
using sb::test::DeviceBuffer;
namespace prof = sb::cuda::profile;

TEST_CASE("cuda profile: each launch is counted once under its phase, family and op", "[cuda]") {
  SB_REQUIRE_CUDA();
  const int64_t n = 1 << 16;
  std::vector<float> host(static_cast<size_t>(n), 0.5f);
  DeviceBuffer<float> x(host), y(static_cast<size_t>(n)), r(4), work(static_cast<size_t>(row_sum_work(4, n / 4)));
  gpu::unary<float>(UnaryOp::Exp, n, x.get(), y.get(), 0.0);  // before start(): not recorded
  prof::start();
  {
    prof::ProfilePhase p("test.unary");
    for (int i = 0; i < 3; ++i) gpu::unary<float>(UnaryOp::Exp, n, x.get(), y.get(), 0.0);
  }
  {
    prof::ProfilePhase p("test.rows");
    gpu::sum_rows<float>(4, n / 4, y.get(), r.get(), work.get());
  }
  prof::stop();
  gpu::unary<float>(UnaryOp::Exp, n, x.get(), y.get(), 0.0);  // after stop(): not recorded
  const std::vector<prof::Row> rows = prof::collect();
  REQUIRE(rows.size() == 2);
  CHECK(rows[0].phase == "test.unary");
  CHECK(rows[0].family == "elementwise");
  CHECK(rows[0].op == "unary");
  CHECK(rows[0].kernels == 3);
  CHECK(rows[1].phase == "test.rows");
  CHECK(rows[1].family == "reduce");
  CHECK(rows[1].kernels == 2);  // rows of 16 chunks: the chunks' partials, then their sum in chunk order
  for (const prof::Row& row : rows) CHECK((std::isfinite(row.ms) && row.ms >= 0));
  // A second start() clears the first record.
  prof::start();
  prof::stop();
  CHECK(prof::collect().empty());
}
