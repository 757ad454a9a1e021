// The stages before a group's first, as the steps run them ahead of time (model/train/trainer.cpp). The
// reconstruction's (frozen_reconstruction_input): z* through them is the same in every iteration of the
// group, so it is computed once; checked against Trainer::reconstruct() (the whole chain, computed afresh)
// before the iteration that first fills the cache, before one that reads it, and after begin_group() with a
// frozen weight changed (the cache must follow it). The generator step's (early_generator_prefix): run beside
// the critic's fakes with its noise drawn where the step would draw it; a training with it and one without
// are the same bits, for both noise forms and penalty weights.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "support/data.h"
#include "support/kernel_test.h"
#include "support/stage_streams.h"
#include "support/trainer_fixtures.h"

using namespace sb;
using namespace sb::model;

namespace {

// The L1 term of the group's last stage as the trainer defines it: per motion the mean absolute error over
// channels and frames, averaged over the motions.
double l1_oracle(Trainer& tr) {
  const std::vector<Tensor> rec = tr.reconstruct();
  const TrainingPyramid& p = tr.pyramid();
  const int s = p.S - 1;
  double want = 0;
  for (int k = 0; k < p.K; ++k) {
    const std::vector<double> f = rec[static_cast<size_t>(k)].to_vector(), real = p.real[s][k].to_vector();
    double sum = 0;
    for (size_t i = 0; i < f.size(); ++i) sum += std::abs(f[i] - real[i]);
    want += sum / static_cast<double>(f.size()) / static_cast<double>(p.K);
  }
  return want;
}

double tapped_l1(Trainer& tr) {
  std::vector<double> terms;
  tr.set_tap([&](const char* n, const Tensor& v) {
    if (std::string(n) == "reconstruction") terms.push_back(v.item());
  });
  tr.iterate();
  tr.set_tap(nullptr);
  REQUIRE(terms.size() == 1);  // the group's one stage
  return terms[0];
}

}  // namespace

TEST_CASE("reconstruction prefix: computed once per group, the same as the whole chain", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = Options::preset("quick");
  o.set("iterations", "4");
  o.set("stages", "3");
  o.set("group_size", "2");
  o.set("critic_steps", "1");
  // No generator-step update (a zero loss, and without momentum Adam then moves nothing), so the
  // reconstruction step's forward pass sees the weights Trainer::reconstruct() sees before the iteration.
  o.set("lambda_adv", "0");
  o.set("lambda_con", "0");
  o.set("beta1", "0");
  Trainer tr(test::xia_pair(dir, o, 60, 52), o);
  REQUIRE(tr.groups().size() == 2);
  REQUIRE(tr.groups()[1] == std::vector<int>{2});
  tr.state().group = 1;  // stage 3 trained after the frozen 1 and 2
  tr.begin_group();

  for (int it = 0; it < 2; ++it) {  // the first fills the cache, the second reads it
    INFO("iteration " << it);
    const double want = l1_oracle(tr);
    const double got = tapped_l1(tr);
    CHECK(std::isfinite(got));
    CHECK(got == Approx(want).epsilon(1e-5));
  }

  // A frozen stage's weight changed (as a loaded checkpoint would): begin_group() drops the cache.
  const double before = l1_oracle(tr);
  for (auto& n : tr.gan().named_tensors())
    if (n.name.rfind("s1.", 0) == 0) {
      NoGradGuard ng;
      n.tensor.copy_(ops::mul(n.tensor, 1.5));
    }
  tr.begin_group();
  const double want = l1_oracle(tr);
  REQUIRE(std::abs(want - before) > 1e-4 * before);  // the change reaches the last stage
  CHECK(tapped_l1(tr) == Approx(want).epsilon(1e-5));
}

TEST_CASE("early generator prefix: the same training as the generator step's own chain", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  for (const char* noise : {"per_channel", "broadcast"})
    for (const char* alpha : {"per_element", "per_step"}) {
      INFO("noise " << noise << ", gp_alpha " << alpha);
      Options o = test::frozen_prefix_options();
      o.set("noise", noise);
      o.set("gp_alpha", alpha);
      Trainer early(test::xia_pair(dir, o, 60, 52), o), late(test::xia_pair(dir, o, 60, 52), o);
      test::start_second_group(early);
      test::start_second_group(late);
      REQUIRE(early.early_generator_prefix());
      late.set_early_generator_prefix(false);
      REQUIRE_FALSE(late.early_generator_prefix());
      for (int it = 0; it < 3; ++it) CHECK(test::same_losses(early.iterate(), late.iterate()));
      CHECK(test::same_bits(test::trainer_weights(early), test::trainer_weights(late)));
    }
  // Not where the critic steps draw on the host (ganimator's pool) or in group 0 (nothing is frozen).
  Options g = test::frozen_prefix_options();
  g.set("critic", "ganimator");
  Trainer pool(test::xia_pair(dir, g, 60, 52), g);
  test::start_second_group(pool);
  CHECK_FALSE(pool.early_generator_prefix());
  const Options o = test::frozen_prefix_options();
  Trainer first(test::xia_pair(dir, o, 60, 52), o);
  CHECK_FALSE(first.early_generator_prefix());
}
