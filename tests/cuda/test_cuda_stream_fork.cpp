// The steps' stages, and the critic's two terms per stage, on up to four streams (engine/stream_fork.h) on
// one card: forked and in-order training give the same losses every iteration and the same weights, bit
// for bit, eager and replayed as a CUDA graph (whose capture then holds the branches side by side); and a
// fork's side branches see what the main branch made before the fork, and the main branch after the join
// what every side made.
// Tag [cuda]: skipped without a GPU (SKELBLEND_REQUIRE_GPU=1 fails).
#include <cmath>
#include <vector>

#include "engine/ops.h"
#include "engine/stream_fork.h"
#include "support/cuda.h"
#include "support/data.h"
#include "support/stage_streams.h"

using namespace sb;

TEST_CASE("cuda stream fork: each branch reads what came before it, the join sees all four", "[cuda]") {
  SB_REQUIRE_CUDA();
  std::vector<double> v(1 << 16);
  for (size_t i = 0; i < v.size(); ++i) v[i] = 0.25 + 1e-3 * static_cast<double>(i % 977);
  Tensor x = from_vector(v, {static_cast<int64_t>(v.size())}).to(Device::CUDA);
  // Branch k: 20 times y = y * m_k + c_k, from x (made before the fork).
  const float m[4] = {1.0001f, 0.9999f, 1.0002f, 0.9998f}, c[4] = {0.5f, -0.25f, 0.125f, -0.0625f};
  Tensor y[4];
  {
    StreamFork fork(Device::CUDA);
    for (int k = 0; k < 4; ++k) {
      if (k > 0) fork.side(k);
      y[k] = x;
      for (int r = 0; r < 20; ++r) y[k] = ops::add(ops::mul(y[k], m[k]), c[k]);
    }
  }
  Tensor sum = ops::add(ops::add(y[0], y[1]), ops::add(y[2], y[3]));  // after the join
  const std::vector<double> got = sum.to_vector();
  size_t off = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    float f[4];
    for (int k = 0; k < 4; ++k) {
      f[k] = static_cast<float>(v[i]);
      for (int r = 0; r < 20; ++r) f[k] = f[k] * m[k] + c[k];
    }
    const double want = static_cast<double>((f[0] + f[1]) + (f[2] + f[3]));
    if (!std::isfinite(got[i]) || std::abs(got[i] - want) > 1e-6 * std::abs(want)) ++off;
  }
  CHECK(off == 0);
}

TEST_CASE("cuda stage streams: forked steps train the in-order bits, eager and as graphs", "[cuda][slow]") {
  SB_REQUIRE_CUDA();
  SB_REQUIRE_DATA(dir);
  // Two stages (four critic branches) and one (two: its Wasserstein term and its penalty).
  for (const model::Options& o : {test::two_stage_options(), test::one_stage_options()})
    for (const bool graphs : {false, true}) {
      INFO("stages " << o.str("stages") << ", cuda graphs " << graphs);
      model::Trainer forked(test::xia_pair(dir, o, 60, 52), o, Device::CUDA),
          ordered(test::xia_pair(dir, o, 60, 52), o, Device::CUDA);
      forked.set_cuda_graphs(graphs);
      ordered.set_cuda_graphs(graphs);
      test::check_forked_equals_ordered(forked, ordered, 3);
    }
}

TEST_CASE("cuda early generator prefix: beside the critic's fakes, the in-order bits, eager and as graphs",
          "[cuda][slow]") {
  SB_REQUIRE_CUDA();
  SB_REQUIRE_DATA(dir);
  const model::Options o = test::frozen_prefix_options();
  for (const bool graphs : {false, true}) {
    INFO("cuda graphs " << graphs);
    model::Trainer forked(test::xia_pair(dir, o, 60, 52), o, Device::CUDA),
        ordered(test::xia_pair(dir, o, 60, 52), o, Device::CUDA);
    test::start_second_group(forked);
    test::start_second_group(ordered);
    REQUIRE(forked.early_generator_prefix());
    ordered.set_early_generator_prefix(false);  // the generator's frozen stages in its own step
    forked.set_cuda_graphs(graphs);
    ordered.set_cuda_graphs(graphs);
    test::check_forked_equals_ordered(forked, ordered, 3);
  }
}
