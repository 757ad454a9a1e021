// The trainer's tap (Trainer::set_tap), which bench/bench_iteration.cpp exports for the PyTorch peer:
// it sees every draw and loss of an iteration in the order the steps make them, its losses are the ones
// the iteration reports, and observing changes nothing (same losses, same bits, as a run without a tap).
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "model/train/trainer.h"
#include "support/data.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::model;

namespace {

Options tap_options() {
  Options o = Options::preset("quick");
  o.set("iterations", "1");
  o.set("stages", "2");
  o.set("critic_steps", "2");
  return o;
}

std::vector<MotionData> xia_pair(const std::string& dir, const Options& o) {
  return load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh@0:60"),
                                sb::cli::parse_clip_arg(dir + "/ganimator/Xia/proud.bvh@0:52")},
                               o, false);
}

}  // namespace

TEST_CASE("trainer tap: every draw and loss of an iteration, in order, and the reported losses", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  const Options o = tap_options();
  Trainer tr(xia_pair(dir, o), o);
  REQUIRE(tr.groups().size() == 1);
  REQUIRE(tr.groups()[0].size() == 2);
  std::vector<std::string> names;
  std::vector<Tensor> values;
  tr.set_tap([&](const char* n, const Tensor& v) {
    names.emplace_back(n);
    values.push_back(v.clone());
  });
  const StepLosses l = tr.iterate();
  // Two stages trained together: the two critic steps' fakes come from one chain (batched fakes: each
  // stage's noise drawn once for both steps), then each step draws per stage the penalty's alpha and
  // computes the penalty; the generator step draws noise and adds adversarial + contact per stage; the
  // reconstruction step draws nothing.
  REQUIRE(tr.batched_fakes());
  std::vector<std::string> expected = {"noise", "noise"};
  for (int c = 0; c < 2; ++c)
    for (const char* n : {"alpha", "gp", "alpha", "gp", "critic_loss"}) expected.push_back(n);
  for (const char* n : {"noise", "noise", "adversarial", "contact", "adversarial", "contact", "generator_loss",
                        "reconstruction", "reconstruction"})
    expected.push_back(n);
  REQUIRE(names == expected);
  const auto& p = tr.pyramid();
  // Stage 1's and 2's noise over both motions, once per critic step.
  CHECK(values[0].numel() == 2 * p.C * (p.lengths[0][0] + p.lengths[0][1]));
  CHECK(values[1].numel() == 2 * p.C * (p.lengths[1][0] + p.lengths[1][1]));
  CHECK(values[2].numel() == 2);  // per-element alpha: one per motion
  // The iteration reports the last critic step's loss and penalties, the generator's and reconstruction's.
  CHECK(values[11].item() == l.critic);
  CHECK(values[8].item() + values[10].item() == l.gp);
  CHECK(values[14].item() + values[16].item() == l.adversarial);
  CHECK(values[15].item() + values[17].item() == l.contact);
  CHECK(values[19].item() + values[20].item() == l.reconstruction);
  // The two critic steps drew different noise: the halves of stage 1's draw differ.
  {
    const auto v = values[0].to_vector();
    const size_t h = v.size() / 2;
    CHECK(std::vector<double>(v.begin(), v.begin() + h) != std::vector<double>(v.begin() + h, v.end()));
  }

  // Without a tap: the same losses, bit for bit.
  Trainer plain(xia_pair(dir, o), o);
  const StepLosses q = plain.iterate();
  CHECK(q.critic == l.critic);
  CHECK(q.gp == l.gp);
  CHECK(q.adversarial == l.adversarial);
  CHECK(q.contact == l.contact);
  CHECK(q.reconstruction == l.reconstruction);
}
