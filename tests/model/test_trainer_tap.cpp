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
  // Two stages trained together: each critic step draws both stages' noise, then per stage the penalty's
  // alpha and the penalty; the generator step draws noise and adds adversarial + contact per stage; the
  // reconstruction step draws nothing.
  std::vector<std::string> expected;
  for (int c = 0; c < 2; ++c)
    for (const char* n : {"noise", "noise", "alpha", "gp", "alpha", "gp", "critic_loss"}) expected.push_back(n);
  for (const char* n : {"noise", "noise", "adversarial", "contact", "adversarial", "contact", "generator_loss",
                        "reconstruction", "reconstruction"})
    expected.push_back(n);
  REQUIRE(names == expected);
  const auto& p = tr.pyramid();
  CHECK(values[0].numel() == p.C * (p.lengths[0][0] + p.lengths[0][1]));  // stage 1 noise over both motions
  CHECK(values[1].numel() == p.C * (p.lengths[1][0] + p.lengths[1][1]));
  CHECK(values[2].numel() == 2);  // per-element alpha: one per motion
  // The iteration reports the last critic step's loss and penalties, the generator's and reconstruction's.
  CHECK(values[13].item() == l.critic);
  CHECK(values[10].item() + values[12].item() == l.gp);
  CHECK(values[16].item() + values[18].item() == l.adversarial);
  CHECK(values[17].item() + values[19].item() == l.contact);
  CHECK(values[21].item() + values[22].item() == l.reconstruction);
  // The two critic steps drew different noise (the counter moved on).
  CHECK(values[0].to_vector() != values[7].to_vector());

  // Without a tap: the same losses, bit for bit.
  Trainer plain(xia_pair(dir, o), o);
  const StepLosses q = plain.iterate();
  CHECK(q.critic == l.critic);
  CHECK(q.gp == l.gp);
  CHECK(q.adversarial == l.adversarial);
  CHECK(q.contact == l.contact);
  CHECK(q.reconstruction == l.reconstruction);
}
