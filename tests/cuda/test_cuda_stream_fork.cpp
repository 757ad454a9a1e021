// The critic step's two stages on two streams (engine/stream_fork.h) on one card: forked and in-order
// training give the same losses every iteration and the same weights, bit for bit, eager and replayed as
// a CUDA graph (whose capture then holds the two branches side by side); and a fork's side branch sees
// what the main branch made before the fork, and the main branch after the join what the side made.
// Tag [cuda]: skipped without a GPU (SKELBLEND_REQUIRE_GPU=1 fails).
#include <cmath>
#include <vector>

#include "engine/ops.h"
#include "engine/stream_fork.h"
#include "support/cuda.h"
#include "support/data.h"
#include "support/stage_streams.h"

using namespace sb;

TEST_CASE("cuda stream fork: each branch reads what came before it, the join sees both", "[cuda]") {
  SB_REQUIRE_CUDA();
  std::vector<double> v(1 << 16);
  for (size_t i = 0; i < v.size(); ++i) v[i] = 0.25 + 1e-3 * static_cast<double>(i % 977);
  Tensor x = from_vector(v, {static_cast<int64_t>(v.size())}).to(Device::CUDA);
  Tensor a, b;
  {
    StreamFork fork(Device::CUDA);
    a = x;
    for (int k = 0; k < 20; ++k) a = ops::add(ops::mul(a, 1.0001), 0.5);  // main branch
    fork.side();
    b = x;
    for (int k = 0; k < 20; ++k) b = ops::add(ops::mul(b, 0.9999), -0.25);  // side branch
  }
  Tensor c = ops::add(a, b);  // after the join
  std::vector<double> ra(v.size()), got = c.to_vector();
  for (size_t i = 0; i < v.size(); ++i) {
    float fa = static_cast<float>(v[i]), fb = fa;
    for (int k = 0; k < 20; ++k) {
      fa = fa * 1.0001f + 0.5f;
      fb = fb * 0.9999f - 0.25f;
    }
    ra[i] = static_cast<double>(fa + fb);
  }
  size_t off = 0;
  for (size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(got[i]) || std::abs(got[i] - ra[i]) > 1e-6 * std::abs(ra[i])) ++off;
  CHECK(off == 0);
}

TEST_CASE("cuda stage streams: forked steps train the in-order bits, eager and as graphs", "[cuda][slow]") {
  SB_REQUIRE_CUDA();
  SB_REQUIRE_DATA(dir);
  const model::Options o = test::two_stage_options();
  for (const bool graphs : {false, true}) {
    INFO("cuda graphs " << graphs);
    model::Trainer forked(test::xia_pair(dir, o, 60, 52), o, Device::CUDA),
        ordered(test::xia_pair(dir, o, 60, 52), o, Device::CUDA);
    forked.set_cuda_graphs(graphs);
    ordered.set_cuda_graphs(graphs);
    test::check_forked_equals_ordered(forked, ordered, 3);
  }
}
