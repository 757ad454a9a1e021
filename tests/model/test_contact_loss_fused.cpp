// The fused contact loss as an op (engine/ops.h fused_contact_loss, through model::contact_loss_batch):
// float64 finite-difference gradchecks (both forms, both 6D layouts, ragged lengths 1, 2 and odd), the
// second order through its composite fallback, fused against the per-motion composite on a 17-joint
// humanoid with four contacts and motions of their own offsets (float64 1e-12, float32 1e-5), the op's
// argument checks, and a training iteration's losses with the fused and the composite contact loss.
#include <cmath>
#include <random>

#include "model/net/kinematics.h"
#include "model/train/trainer.h"
#include "support/data.h"
#include "support/gradcheck.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::model;

namespace {

// Root 0; legs 1-4 and 5-8 (hip, knee, ankle, toe); spine 9-12; arms 13-14 and 15-16.
const std::vector<int> kParents = {-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 10, 13, 10, 15};
const std::vector<int> kContacts = {3, 4, 7, 8};

// n motions of one tree, each with its own offsets (metres), in `dtype`.
ContactBatch humanoid(int n, DType dtype, const std::vector<int>& parents = kParents,
                      const std::vector<int>& contacts = kContacts) {
  const int J = static_cast<int>(parents.size());
  std::vector<KinematicSkeleton> sk;
  std::vector<double> bx, bz;
  for (int k = 0; k < n; ++k) {
    std::mt19937 gen(70 + k);
    std::uniform_real_distribution<double> u(-0.15, 0.15);
    std::vector<double> o(static_cast<size_t>(J * 3), 0.0);
    for (int j = 1; j < J; ++j)
      for (int d = 0; d < 3; ++d) o[static_cast<size_t>(j * 3 + d)] = ((d == 1 ? -0.3 : 0.0) + u(gen)) * (1 + 0.1 * k);
    KinematicSkeleton s;
    s.parents = parents;
    s.contacts = contacts;
    s.offsets = from_vector(o, {J, 3}, dtype);
    sk.push_back(s);
    bx.push_back(0.3 * k - 1.1);
    bz.push_back(2.0 - 0.7 * k);
  }
  return contact_batch(sk, bx, bz);
}

int64_t channels_of(const ContactBatch& b) {
  return 6 * (b.skeletons[0].joints() + static_cast<int64_t>(b.skeletons[0].contacts.size()) + 1);
}

double rel(const std::vector<double>& a, const std::vector<double>& b) {
  double num = 0, den = 0;
  for (size_t i = 0; i < a.size(); ++i) num += (a[i] - b[i]) * (a[i] - b[i]), den += b[i] * b[i];
  return std::sqrt(num / den);
}

// Value and gradient of the batch loss, fused or composite.
std::pair<double, std::vector<double>> value_and_grad(const Tensor& f, const Segs& segs, const ContactBatch& b,
                                                      bool paper, bool rows, bool fused) {
  Tensor x = f.detach().clone();
  x.set_requires_grad(true);
  Tensor loss = contact_loss_batch(x, segs, b, 0.5, paper, rows, fused);
  Tensor g = grad({loss}, {x})[0];
  return {loss.item(), g.to_vector()};
}

}  // namespace

TEST_CASE("fused contact loss: float64 gradchecks of the op, both forms and layouts, ragged", "[model][gradcheck]") {
  // A 3-joint chain with one contact, every element checked; the humanoid along random directions.
  const ContactBatch chain = humanoid(3, DType::F64, {-1, 0, 1}, {2});
  const Segs s3 = make_segments({1, 2, 5});
  const ContactBatch body = humanoid(3, DType::F64);
  for (bool paper : {false, true})
    for (bool rows : {true, false}) {
      INFO((paper ? "paper" : "every_stage") << (rows ? ", rows" : ", columns"));
      test::check_gradients([&](auto& v) { return contact_loss_batch(v[0], s3, chain, 0.5, paper, rows); },
                            {test::random_tensor({channels_of(chain) * 8}, 11)}, {1e-6, 1e-5, 1e-8, 0});
      test::check_gradients([&](auto& v) { return contact_loss_batch(v[0], s3, body, 0.5, paper, rows); },
                            {test::random_tensor({channels_of(body) * 8}, 12)}, {1e-6, 1e-5, 1e-8, 6});
    }
}

TEST_CASE("fused contact loss: the second order differentiates the composite", "[model][gradgrad]") {
  const ContactBatch chain = humanoid(2, DType::F64, {-1, 0, 1}, {2});
  const Segs s = make_segments({3, 4});
  for (bool paper : {false, true})
    test::check_second_order([&](auto& v) { return contact_loss_batch(v[0], s, chain, 1.0, paper, true); },
                             {test::random_tensor({channels_of(chain) * 7}, 21)}, {1e-6, 1e-5, 1e-8, 3});
}

TEST_CASE("fused contact loss: fused equals the per-motion composite (float64 1e-12, float32 1e-5)", "[model]") {
  const Segs segs = make_segments({1, 2, 7, 33});
  for (DType dt : {DType::F64, DType::F32}) {
    const ContactBatch b = humanoid(4, dt);
    const Tensor f = test::random_tensor({channels_of(b) * segs->total}, 31).to(dt);
    const double tol = dt == DType::F64 ? 1e-12 : 1e-5;
    for (bool paper : {false, true})
      for (bool rows : {true, false}) {
        INFO((dt == DType::F64 ? "float64 " : "float32 ")
             << (paper ? "paper" : "every_stage") << (rows ? ", rows" : ", columns"));
        const auto [vf, gf] = value_and_grad(f, segs, b, paper, rows, true);
        const auto [vc, gc] = value_and_grad(f, segs, b, paper, rows, false);
        CHECK(vc != 0.0);
        CHECK(std::abs(vf - vc) <= tol * std::abs(vc));
        CHECK(rel(gf, gc) < 10 * tol);
      }
  }
}

TEST_CASE("fused contact loss: argument checks name the problem", "[model]") {
  const ContactBatch b = humanoid(2, DType::F64);
  const int64_t C = channels_of(b);
  CHECK_THROWS_WITH(contact_loss_batch(test::random_tensor({C * 5}, 1), make_segments({2, 2, 1}), b, 1.0),
                    Catch::Contains("expected 3 motions"));
  CHECK_THROWS_WITH(contact_loss_batch(test::random_tensor({(C + 6) * 5}, 1), make_segments({2, 3}), b, 1.0),
                    Catch::Contains("[contact_loss] expected") && Catch::Contains("channels"));
  CHECK_THROWS_WITH(contact_loss_batch(test::random_tensor({C * 5}, 1).to(DType::F32), make_segments({2, 3}), b, 1.0),
                    Catch::Contains("[contact_loss] expected matching dtypes"));
  ContactBatch other = humanoid(1, DType::F64, {-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 10, 13, 10, 15}, {4, 8});
  std::vector<KinematicSkeleton> mixed = {b.skeletons[0], other.skeletons[0]};
  CHECK_THROWS_WITH(contact_batch(mixed, {0, 0}, {0, 0}), Catch::Contains("other contacts"));
  // A contact deeper than the kernel's chains.
  std::vector<int> deep(30);
  for (int j = 0; j < 30; ++j) deep[j] = j - 1;
  const ContactBatch d = humanoid(1, DType::F64, deep, {29});
  CHECK_THROWS_WITH(contact_loss_batch(test::random_tensor({channels_of(d) * 3}, 1), make_segments({3}), d, 1.0),
                    Catch::Contains("30 joints deep"));
}

TEST_CASE("trainer: an iteration's losses with the fused contact loss match the composite's", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = Options::preset("quick");
  o.set("iterations", "2");
  auto motions = [&] {
    return load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh"),
                                  sb::cli::parse_clip_arg(dir + "/ganimator/Xia/proud.bvh")},
                                 o, false);
  };
  Trainer fused(motions(), o), composite(motions(), o);
  composite.set_fused_contact_loss(false);
  for (int it = 0; it < 2; ++it) {
    const StepLosses a = fused.iterate(), b = composite.iterate();
    INFO("iteration " << it << ": contact " << a.contact << " vs " << b.contact << ", reconstruction "
                      << a.reconstruction << " vs " << b.reconstruction);
    REQUIRE(b.contact > 0);
    CHECK(std::abs(a.contact - b.contact) <= 1e-5 * b.contact);
    CHECK(std::abs(a.adversarial - b.adversarial) <= 1e-4 * std::abs(b.adversarial) + 1e-6);
    CHECK(std::abs(a.critic - b.critic) <= 1e-4 * std::abs(b.critic) + 1e-6);
    CHECK(std::abs(a.reconstruction - b.reconstruction) <= 1e-4 * b.reconstruction);
  }
}
