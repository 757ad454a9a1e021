// The critic's one pass over [real; fake] (model/train/trainer.h critic_difference) against its two-pass
// reference: on a tiny critic in float64 (1e-12) and float32 (1e-5), the Wasserstein term and the
// gradients of every critic parameter; through the trainer, a whole critic step's loss and parameter
// gradients for the paper batching and for the ganimator critic (fake pool), relative norm 1e-5.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "model/net/gan.h"
#include "model/net/topology.h"
#include "model/train/trainer.h"
#include "support/data.h"
#include "support/gradcheck.h"
#include "support/matchers.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::model;

namespace {

// ||a - b|| / ||b|| over all elements; where b is exactly zero (the last layer's bias: its gradient is
// sum(w) - sum(w)), ||a - b|| / `scale` instead.
double rel_norm(const Tensor& a, const Tensor& b, double scale) {
  const auto x = a.to_vector(), y = b.to_vector();
  REQUIRE(x.size() == y.size());
  double d = 0, n = 0;
  bool finite = true;
  for (size_t i = 0; i < x.size(); ++i) {
    finite = finite && std::isfinite(x[i]) && std::isfinite(y[i]);
    d += (x[i] - y[i]) * (x[i] - y[i]);
    n += y[i] * y[i];
  }
  REQUIRE(finite);
  return std::sqrt(d) / (n > 0 ? std::sqrt(n) : scale);
}

// The loss and the critic's parameter gradients of `loss` (backward, then read and cleared).
std::vector<Tensor> gradients(const Tensor& loss, const std::vector<Tensor>& params) {
  loss.backward();
  std::vector<Tensor> g;
  for (const auto& p : params) {
    REQUIRE(p.grad().defined());
    g.push_back(p.grad().clone());
    p.zero_grad();
  }
  return g;
}

std::vector<MotionData> xia_pair(const std::string& dir, const Options& o) {
  return load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh@0:60"),
                                sb::cli::parse_clip_arg(dir + "/ganimator/Xia/proud.bvh@0:52")},
                               o, false);
}

}  // namespace

TEMPLATE_TEST_CASE("critic pair: one pass over real and fake equals two passes, value and gradients", "[model][critic]",
                   float, double) {
  const bool f64 = sizeof(TestType) == 8;
  const double tol = f64 ? 1e-12 : 1e-5;
  // A 3-joint chain with one contact: E = 5 entities, C = 30; ragged segments, one of them short.
  GanConfig cfg;
  cfg.entities = 5;
  cfg.channels = 30;
  cfg.map_channels = 30;
  cfg.stages = 1;
  cfg.neighbours = neighbour_lists({-1, 0, 1}, {2});
  cfg.conditioned = {false};
  cfg.dtype = f64 ? DType::F64 : DType::F32;
  Gan gan(cfg, 11);
  const ConvStack& D = gan.stage(0).D;
  Segs segs = make_segments({9, 3, 6});
  const int64_t F = segs->total, C = 30;
  Tensor real = test::random_tensor({C * F}, 1, -1.0, 1.0).to(cfg.dtype);
  Tensor fake = test::random_tensor({C * F}, 2, -1.0, 1.0).to(cfg.dtype);
  Tensor w = test::random_tensor({F}, 3, 0.05, 0.2).to(cfg.dtype);
  const Segs pair = critic_pair_segments(segs);
  REQUIRE(pair->count() == 6);
  REQUIRE(pair->total == 2 * F);
  CHECK(pair->start[3] == F);  // the fake half starts after every real frame
  const Tensor pw = critic_pair_weights(w);
  const std::vector<Tensor> params = D.parameters();

  Tensor two = critic_difference(D, real, fake, segs, w);
  Tensor one = critic_difference(D, real, fake, segs, w, pair, pw);
  REQUIRE(one.numel() == 1);
  INFO("two passes " << two.item() << ", one pass " << one.item());
  CHECK(std::abs(one.item() - two.item()) <= tol * std::abs(two.item()));
  const auto g2 = gradients(two, params), g1 = gradients(one, params);
  for (size_t i = 0; i < params.size(); ++i) {
    INFO("parameter " << i << " " << params[i].describe());
    CHECK(rel_norm(g1[i], g2[i], 1.0) <= tol);  // the frame weights sum to about 2
  }
  // The head bias's factor, built once per batch, is exactly 0 and gives the same bits as the one the
  // pass computes itself, gradients included.
  const Tensor pz = critic_pair_zero(pw);
  CHECK(pz.item() == 0.0);
  Tensor cached = critic_difference(D, real, fake, segs, w, pair, pw, pz);
  CHECK(cached.item() == one.item());
  const auto gc = gradients(cached, params);
  for (size_t i = 0; i < params.size(); ++i) CHECK(test::same_bits(gc[i], g1[i]));
  // The pass is a function of both halves: swapping them negates the term.
  Tensor swapped = critic_difference(D, fake, real, segs, w, pair, pw);
  CHECK(std::abs(swapped.item() + one.item()) <= tol * std::abs(one.item()));
  // A table that does not pair these frames is refused.
  CHECK_THROWS_WITH(critic_difference(D, real, fake, segs, w, segs, w), Catch::Contains("[train]"));
}

TEST_CASE("critic pair: a trainer's critic step, one pass against two, loss and gradients", "[model][slow][critic]") {
  SB_REQUIRE_DATA(dir);
  for (const char* preset : {"quick", "ganimator"}) {
    Options o = Options::preset(preset);
    o.set("iterations", "1");
    o.set("stages", "2");
    o.set("group_size", "2");
    if (std::string(preset) == "ganimator") o.set("pool_size", "1");  // the second step draws from the pool
    Trainer one(xia_pair(dir, o), o), two(xia_pair(dir, o), o);
    two.set_critic_two_pass(true);
    const std::vector<int> stages = one.groups()[0];
    REQUIRE(stages.size() == 2);
    std::vector<Tensor> params, params2;
    for (int s : stages) {
      for (const auto& p : one.gan().stage(s).critic_parameters()) params.push_back(p);
      for (const auto& p : two.gan().stage(s).critic_parameters()) params2.push_back(p);
    }
    for (int step = 0; step < 2; ++step)
      for (size_t bi = 0; bi < one.batches().size(); ++bi) {
        INFO(preset << " step " << step << " batch " << bi);
        Tensor l1 = one.critic_step_loss(bi), l2 = two.critic_step_loss(bi);
        CHECK(std::abs(l1.item() - l2.item()) <= 1e-5 * std::abs(l2.item()));
        const auto g1 = gradients(l1, params), g2 = gradients(l2, params2);
        for (size_t i = 0; i < params.size(); ++i) {
          INFO("critic parameter " << i << " " << params[i].describe());
          CHECK(rel_norm(g1[i], g2[i], 1.0) <= 1e-5);  // the frame weights sum to 1 per stage
        }
      }
    // Both drew the same noise and alphas (and pool coins): the counters agree.
    CHECK(one.rng_offset().to_vector() == two.rng_offset().to_vector());
  }
}

TEST_CASE("critic pair: the heads' biases get an exactly zero gradient, as with two passes", "[model][critic]") {
  // The Wasserstein term does not depend on the head's bias (the fake and real weights have equal sums);
  // a rounding residue there would move the bias by lr every Adam step.
  SB_REQUIRE_DATA(dir);
  Options o = Options::preset("quick");
  o.set("stages", "2");
  o.set("group_size", "2");
  for (bool two : {false, true}) {
    INFO("two passes " << two);
    Trainer tr(xia_pair(dir, o), o);
    tr.set_critic_two_pass(two);
    const auto grps = tr.groups();
    for (int s : grps[0]) {
      const auto& D = tr.gan().stage(s).D;
      REQUIRE(D.layers.back().b.numel() == 1);
    }
    std::vector<Tensor> heads;
    for (int s : grps[0]) heads.push_back(tr.gan().stage(s).D.layers.back().b);
    tr.critic_step_loss(0).backward();
    for (const auto& b : heads) {
      REQUIRE(b.grad().defined());
      CHECK(b.grad().to_vector()[0] == 0.0);
    }
  }
}
