// The training step with its fused kernels (engine/fusion.h: the penalty's scaled weight gradients, the
// critic's interpolates in one segment_mix) against the same step on the composite paths: the same losses
// and the same weights, bit for bit, after two iterations, for alpha per motion and per step.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "engine/fusion.h"
#include "model/train/trainer.h"
#include "support/data.h"
#include "support/matchers.h"
#include "support/trainer_fixtures.h"

using namespace sb;
using namespace sb::model;
using sb::test::same_bits;

TEST_CASE("fused step: fused and composite paths train the same bits", "[model][critic]") {
  SB_REQUIRE_DATA(dir);
  for (const char* alpha : {"per_element", "per_step"}) {
    INFO("gp_alpha " << alpha);
    Options o = Options::preset("quick");
    o.set("stages", "2");
    o.set("group_size", "2");
    o.set("critic_steps", "2");
    o.set("gp_alpha", alpha);
    Trainer fused(test::xia_pair(dir, o, 40, 36), o), composite(test::xia_pair(dir, o, 40, 36), o);
    for (int it = 0; it < 2; ++it) {
      INFO("iteration " << it);
      StepLosses lf, lc;
      {
        ops::FusedOverride on(true);
        lf = fused.iterate();
      }
      {
        ops::FusedOverride off(false);
        lc = composite.iterate();
      }
      CHECK(test::same_losses(lf, lc));
    }
    const auto tf = fused.gan().named_tensors(), tc = composite.gan().named_tensors();
    REQUIRE(tf.size() == tc.size());
    for (size_t k = 0; k < tf.size(); ++k) {
      INFO(tf[k].name);
      CHECK(same_bits(tf[k].tensor, tc[k].tensor));
    }
  }
}
