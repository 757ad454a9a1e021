// The critic steps' fakes drawn in one chain (model/train/trainer.h critic_fakes): each step's slice of
// the batched chain equals the chain over the batch alone run with that step's slice of the same noise,
// bit for bit (the generator treats segments independently: ragged convs, per-segment resampling, no
// batch norm), and training stays deterministic with it.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "model/train/trainer.h"
#include "support/data.h"
#include "support/gradcheck.h"
#include "support/matchers.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::model;
using sb::test::same_bits;

TEST_CASE("batched fakes: each critic step's slice equals a chain over the batch with its noise", "[model][critic]") {
  SB_REQUIRE_DATA(dir);
  Options o = Options::preset("quick");
  o.set("stages", "3");
  o.set("group_size", "2");
  o.set("critic_steps", "3");
  const auto motions = load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh@0:60"),
                                              sb::cli::parse_clip_arg(dir + "/ganimator/Xia/proud.bvh@0:52")},
                                             o, false);
  Trainer tr(motions, o);
  REQUIRE(tr.batched_fakes());
  tr.state().group = 1;  // stages 3 (trained) after the frozen 1 and 2
  tr.begin_group();
  std::vector<Tensor> noise;  // per stage, every step's segments
  tr.set_tap([&](const char* name, const Tensor& v) {
    if (std::string(name) == "noise") noise.push_back(v.clone());
  });
  const auto fakes = tr.critic_fakes(0);
  tr.set_tap(nullptr);
  const Batch& b = tr.batches()[0];
  const std::vector<int> grp = tr.groups()[1];
  const int last = grp.back();
  REQUIRE(fakes.size() == 3);
  REQUIRE(static_cast<int>(noise.size()) == last + 1);
  const int64_t C = noise[0].numel() / (3 * b.frames(0));
  for (size_t i = 0; i < fakes.size(); ++i) {
    INFO("critic step " << i);
    REQUIRE(fakes[i].size() == grp.size());
    NoGradGuard ng;
    Tensor x = zeros({C * b.frames(0)}, DType::F32);
    size_t j = 0;
    for (int s = 0; s <= last; ++s) {
      const int64_t n = C * b.frames(s);
      Tensor z =
          ops::slice(noise[static_cast<size_t>(s)], 0, static_cast<int64_t>(i) * n, static_cast<int64_t>(i + 1) * n);
      Tensor out = tr.gan().stage_forward(s, x, z, b.map[s], b.segs[s], /*training=*/s >= grp.front());
      if (s >= grp.front()) CHECK(same_bits(fakes[i][j++], out));
      if (s < last) x = ops::resample_linear(out, b.segs[s], b.segs[s + 1]);
    }
    // The steps drew different noise.
    if (i > 0) CHECK_FALSE(same_bits(fakes[i][0], fakes[0][0]));
  }
}

TEST_CASE("batched fakes: off for one critic step and for batch norm, and the same seed trains the same",
          "[model][critic]") {
  SB_REQUIRE_DATA(dir);
  auto load = [&](const Options& o) {
    return load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh@0:40"),
                                  sb::cli::parse_clip_arg(dir + "/ganimator/Xia/proud.bvh@0:36")},
                                 o, false);
  };
  Options o = Options::preset("quick");
  o.set("stages", "2");
  o.set("group_size", "2");
  {
    Options one = o;
    one.set("critic_steps", "1");
    CHECK_FALSE(Trainer(load(one), one).batched_fakes());
    Options bn = o;
    bn.set("cond_norm", "batch");
    CHECK_FALSE(Trainer(load(bn), bn).batched_fakes());
  }
  Trainer a(load(o), o), c(load(o), o);
  REQUIRE(a.batched_fakes());
  for (int it = 0; it < 2; ++it) {
    const StepLosses la = a.iterate(), lc = c.iterate();
    CHECK(la.critic == lc.critic);
    CHECK(la.reconstruction == lc.reconstruction);
  }
  for (size_t k = 0; k < a.gan().named_tensors().size(); ++k)
    CHECK(same_bits(a.gan().named_tensors()[k].tensor, c.gan().named_tensors()[k].tensor));
}
