// The reconstruction step's extra terms (model/train/trainer.cpp). The contact term (option lambda_con_rec):
// the contact loss of the z* reconstruction with each frame weighted by the clip's own contact label,
// checked against the contact loss computed here from Trainer::reconstruct() with the clip's label rows put
// in (the term must not read the generator's contact channel), the label-row mask of a ragged batch, and
// that the term is off (and changes nothing) at its default weight 0. The root rows' L1 weight (option
// rec_root_weight), checked against the L1 term computed here.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "model/net/kinematics.h"
#include "model/train/training_set.h"
#include "support/data.h"
#include "support/trainer_fixtures.h"

using namespace sb;
using namespace sb::model;

TEST_CASE("contact_label_rows: channel 0 of each contact entity in every motion's block") {
  const int J = 3, nc = 2;
  const int64_t C = 6 * (J + nc + 1);
  Segs sg = make_segments({4, 2});
  Tensor like = zeros({C * 6});
  const std::vector<double> v = contact_label_rows(like, sg, C, J, nc).to_vector();
  REQUIRE(v.size() == static_cast<size_t>(C * 6));
  size_t at = 0;
  for (int64_t L : {4, 2})
    for (int64_t c = 0; c < C; ++c)
      for (int64_t t = 0; t < L; ++t, ++at) CHECK(v[at] == (c == 6 * J || c == 6 * (J + 1) ? 1.0 : 0.0));
  CHECK_THROWS_WITH(contact_label_rows(like, sg, C, J, 3), Catch::StartsWith("[features]"));
}

namespace {

Options rec_contact_options(const char* weight) {
  Options o = Options::preset("quick");
  o.set("iterations", "1");
  o.set("stages", "2");
  o.set("critic_steps", "1");
  // No generator-step update (zero loss: Adam moves nothing), so the reconstruction step's forward pass
  // sees the weights Trainer::reconstruct() sees before the iteration.
  o.set("lambda_adv", "0");
  o.set("lambda_con", "0");
  o.set("lambda_con_rec", weight);
  return o;
}

}  // namespace

TEST_CASE("reconstruction contact term: the contact loss of z*'s output under the clip's labels", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  const Options o = rec_contact_options("7");
  const auto motions = test::xia_pair(dir, o, 60, 52);
  Trainer tr(motions, o);
  REQUIRE(tr.groups().size() == 1);
  REQUIRE(tr.groups()[0].size() == 2);
  const std::vector<Tensor> rec = tr.reconstruct();  // the last stage's outputs, before any step
  std::vector<std::string> names;
  std::vector<double> values;
  tr.set_tap([&](const char* n, const Tensor& v) {
    names.emplace_back(n);
    values.push_back(v.numel() == 1 ? v.item() : 0.0);
  });
  tr.iterate();
  std::vector<double> terms;
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == "reconstruction_contact") {
      REQUIRE(i > 0);
      CHECK(names[i - 1] == "reconstruction");  // each stage: its L1 term, then its contact term
      terms.push_back(values[i]);
    }
  REQUIRE(terms.size() == 2);  // both stages of the group

  // The oracle for the last stage: each motion's reconstruction with the clip's label rows, the composite
  // contact loss, the batch mean.
  const TrainingPyramid& p = tr.pyramid();
  const int s = p.S - 1;
  double want = 0;
  for (int k = 0; k < p.K; ++k) {
    KinematicSkeleton sk = kinematic_skeleton(motions[static_cast<size_t>(k)].clip.skeleton);
    const int J = sk.joints(), nc = static_cast<int>(sk.contacts.size());
    REQUIRE(nc > 0);
    std::vector<double> f = rec[static_cast<size_t>(k)].to_vector();
    const std::vector<double> real = p.real[s][k].to_vector();
    const int64_t L = p.lengths[s][k];
    REQUIRE(f.size() == static_cast<size_t>(p.C * L));
    for (int c = 0; c < nc; ++c)
      for (int64_t t = 0; t < L; ++t)
        f[static_cast<size_t>(6 * (J + c) * L + t)] = real[static_cast<size_t>(6 * (J + c) * L + t)];
    const Tensor F = from_vector(f, {p.C, L});
    const auto& m = motions[static_cast<size_t>(k)];
    want += contact_loss(F, sk, m.begin.x(), m.begin.y()).item() / static_cast<double>(p.K);
  }
  INFO("term " << terms[1] << ", oracle " << want);
  CHECK(std::isfinite(terms[1]));
  CHECK(want > 0);
  CHECK(terms[1] == Approx(want).epsilon(1e-4));

  // The generator's own label channel plays no part: the clip's labels differ from the reconstruction's,
  // so the loss under the reconstruction's labels is another number.
  double own = 0;
  for (int k = 0; k < p.K; ++k) {
    KinematicSkeleton sk = kinematic_skeleton(motions[static_cast<size_t>(k)].clip.skeleton);
    const auto& m = motions[static_cast<size_t>(k)];
    own += contact_loss(rec[static_cast<size_t>(k)], sk, m.begin.x(), m.begin.y()).item() / static_cast<double>(p.K);
  }
  CHECK(std::abs(own - want) > 1e-3 * want);
}

TEST_CASE("reconstruction contact term: off at weight 0, and it changes the training when on", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options off = rec_contact_options("0"), on = rec_contact_options("50");
  off.set("iterations", "2");
  on.set("iterations", "2");
  Trainer a(test::xia_pair(dir, off, 60, 52), off), b(test::xia_pair(dir, on, 60, 52), on);
  bool tapped = false;
  a.set_tap([&](const char* n, const Tensor&) { tapped = tapped || std::string(n) == "reconstruction_contact"; });
  const StepLosses la = a.iterate(), lb = b.iterate();
  CHECK_FALSE(tapped);
  // The first iteration's losses are computed before the term's first update: the same.
  CHECK(test::same_losses(la, lb));
  CHECK(test::trainer_weights(a) != test::trainer_weights(b));
}

TEST_CASE("reconstruction: rec_root_weight weighs the root's velocity rows of the L1 term", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = rec_contact_options("0");
  o.set("rec_root_weight", "4");
  const auto motions = test::xia_pair(dir, o, 60, 52);
  Trainer tr(motions, o);
  const std::vector<Tensor> rec = tr.reconstruct();
  std::vector<double> terms;
  tr.set_tap([&](const char* n, const Tensor& v) {
    if (std::string(n) == "reconstruction") terms.push_back(v.item());
  });
  tr.iterate();
  REQUIRE(terms.size() == 2);
  // The oracle: per motion the mean absolute error over channels and frames, the rows dx (C - 6) and
  // dz (C - 4) counted 4 times, averaged over the motions.
  const TrainingPyramid& p = tr.pyramid();
  const int s = p.S - 1;
  double want = 0;
  for (int k = 0; k < p.K; ++k) {
    const std::vector<double> f = rec[static_cast<size_t>(k)].to_vector(), real = p.real[s][k].to_vector();
    const int64_t L = p.lengths[s][k], C = p.C;
    double sum = 0;
    for (int64_t c = 0; c < C; ++c)
      for (int64_t t = 0; t < L; ++t)
        sum += (c == C - 6 || c == C - 4 ? 4.0 : 1.0) *
               std::abs(f[static_cast<size_t>(c * L + t)] - real[static_cast<size_t>(c * L + t)]);
    want += sum / static_cast<double>(C * L) / static_cast<double>(p.K);
  }
  CHECK(terms[1] == Approx(want).epsilon(1e-4));
}
