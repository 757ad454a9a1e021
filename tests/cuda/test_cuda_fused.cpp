// The fused paths of the training step on the GPU (engine/fusion.h) against the composite paths, on one
// card: the same losses every iteration and the same weights, bit for bit (each fused kernel keeps its
// composite's order), eager and replayed as a CUDA graph; and the captured iteration holds fewer kernels
// with them (at least the penalty backward's fill and product per critic layer, stage and critic step).
// Tag [cuda]: skipped without a GPU (SKELBLEND_REQUIRE_GPU=1 fails).
#include <string>
#include <vector>

#include "engine/cuda_graph.h"
#include "engine/fusion.h"
#include "model/train/trainer.h"
#include "support/cuda.h"
#include "support/data.h"
#include "support/kernel_test.h"
#include "support/trainer_fixtures.h"

using namespace sb;

namespace {

model::Options fused_options() {
  model::Options o = model::Options::preset("quick");
  o.set("iterations", "3");
  o.set("stages", "2");
  o.set("group_size", "2");
  o.set("critic_steps", "2");
  return o;
}

}  // namespace

TEST_CASE("cuda fused: fused and composite paths train the same bits, eager and as graphs", "[cuda][slow]") {
  SB_REQUIRE_CUDA();
  SB_REQUIRE_DATA(dir);
  const model::Options o = fused_options();
  for (const bool graphs : {false, true}) {
    INFO("cuda graphs " << graphs);
    model::Trainer fused(test::xia_pair(dir, o, 60, 52), o, Device::CUDA),
        composite(test::xia_pair(dir, o, 60, 52), o, Device::CUDA);
    fused.set_cuda_graphs(graphs);
    composite.set_cuda_graphs(graphs);
    size_t kf = 0, kc = 0;
    for (int it = 0; it < 3; ++it) {
      INFO("iteration " << it);
      model::StepLosses lf, lc;
      {
        ops::FusedOverride on(true);
        lf = fused.iterate();
      }
      {
        ops::FusedOverride off(false);
        lc = composite.iterate();
      }
      CHECK(test::same_losses(lf, lc));
      if (graphs && it >= 1) {
        REQUIRE(fused.iteration_graph() != nullptr);
        REQUIRE(composite.iteration_graph() != nullptr);
        kf = fused.iteration_graph()->counts().kernels;
        kc = composite.iteration_graph()->counts().kernels;
      }
    }
    CHECK(test::same_bits(test::trainer_weights(fused), test::trainer_weights(composite)));
    if (graphs) {
      // 2 stages x 2 critic steps x 4 critic layers x (a fill and a product) at least.
      INFO("kernels per iteration: fused " << kf << ", composite " << kc);
      CHECK(kf + 32 <= kc);
    }
  }
}
