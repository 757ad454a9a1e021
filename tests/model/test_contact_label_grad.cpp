// Option contact_label_grad (model/train/trainer.cpp): off, the generator's contact loss reaches its output
// only through the feet's motion, never through the contact channel (without_label_gradient,
// model/train/training_set.h). Checked on the contact loss of a 3-joint chain in float64 (the same value bit
// for bit, the gradient the default one times the mask: zero on the label row, unchanged elsewhere) and on
// a training (the first iteration's losses up to the generator step equal the default's, the weights after
// differ).
#include <catch2/catch.hpp>

#include <vector>

#include "engine/autograd.h"
#include "model/net/kinematics.h"
#include "model/train/training_set.h"
#include "support/data.h"
#include "support/gradcheck.h"
#include "support/kernel_test.h"
#include "support/trainer_fixtures.h"

using namespace sb;
using namespace sb::model;

TEST_CASE("without_label_gradient: the contact loss's value, no gradient into the label row", "[model]") {
  // 3 joints in a chain, one contact on the last joint: E = 5 entities, C = 30, the label on row 18.
  KinematicSkeleton ks;
  ks.parents = {-1, 0, 1};
  ks.contacts = {2};
  ks.offsets = from_vector({0, 0, 0, 0, -0.4, 0, 0.1, -0.4, 0.05}, {3, 3}, DType::F64);
  const int64_t C = 30, L = 7, label = 18;
  Tensor f = test::random_tensor({C, L}, 5).set_requires_grad(true);
  std::vector<double> k(static_cast<size_t>(C * L), 1.0);
  for (int64_t t = 0; t < L; ++t) k[static_cast<size_t>(label * L + t)] = 0.0;
  const Tensor keep = from_vector(k, {C, L}, DType::F64);
  for (bool paper : {false, true}) {
    INFO("paper form " << paper);
    const Tensor y0 = contact_loss(f, ks, 0.2, -0.1, paper),
                 y1 = contact_loss(without_label_gradient(f, keep), ks, 0.2, -0.1, paper);
    CHECK(test::same_bits(y0.to_vector(), y1.to_vector()));
    const std::vector<double> g0 = grad({y0}, {f})[0].to_vector(), g1 = grad({y1}, {f})[0].to_vector();
    REQUIRE(g0.size() == k.size());
    double label_grad = 0;
    for (size_t i = 0; i < k.size(); ++i) {
      CHECK(std::isfinite(g1[i]));
      CHECK(g1[i] == g0[i] * k[i]);
      if (k[i] == 0) label_grad += std::abs(g0[i]);
    }
    CHECK(label_grad > 0);  // by default the loss does push the label
  }
  CHECK_THROWS_WITH(without_label_gradient(f, zeros({C, L - 1}, DType::F64)), Catch::StartsWith("[features]"));
}

TEST_CASE("contact_label_grad off: the same first losses, another training", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options on = Options::preset("quick");
  on.set("iterations", "2");
  on.set("stages", "2");
  on.set("critic_steps", "1");
  on.set("lambda_con", "50");
  Options off = on;
  off.set("contact_label_grad", "false");
  Trainer a(test::xia_pair(dir, on, 60, 52), on), b(test::xia_pair(dir, off, 60, 52), off);
  const StepLosses la = a.iterate(), lb = b.iterate();
  // The same values up to the generator step (only its gradients differ); the reconstruction step after it
  // sees other weights.
  CHECK(la.critic == lb.critic);
  CHECK(la.gp == lb.gp);
  CHECK(la.adversarial == lb.adversarial);
  CHECK(la.contact == lb.contact);
  CHECK(la.contact > 0);
  CHECK(la.reconstruction != lb.reconstruction);
  CHECK(test::trainer_weights(a) != test::trainer_weights(b));
}
