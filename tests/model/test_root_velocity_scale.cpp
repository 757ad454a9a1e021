// The option root_velocity_scale (model/train/training_set.h): the network's space multiplies the root's
// velocity rows dx, dz by the factor and nothing else; the physical features come back exactly for powers
// of two and to rounding otherwise; the per-element factor tensor of a ragged batch puts the factor on
// those two rows of every motion's block; and the training pyramid's real levels carry it.
#include <catch2/catch.hpp>

#include "model/train/training_set.h"
#include "support/data.h"
#include "support/trainer_fixtures.h"

using namespace sb;

TEST_CASE("root_velocity_scale: only the root's dx and dz rows change, and they come back") {
  const int E = 4, C = 6 * E, T = 7;
  Eigen::MatrixXd f(C, T);
  for (int c = 0; c < C; ++c)
    for (int t = 0; t < T; ++t) f(c, t) = 0.01 * (c + 1) - 0.003 * t;
  const Eigen::MatrixXd n = model::network_features(f, 8.0);
  for (int c = 0; c < C; ++c) {
    const double k = c == C - 6 || c == C - 4 ? 8.0 : 1.0;
    for (int t = 0; t < T; ++t) CHECK(n(c, t) == k * f(c, t));
  }
  CHECK(model::physical_features(n, 8.0) == f);  // a power of two: exact
  const Eigen::MatrixXd back = model::physical_features(model::network_features(f, 25.0), 25.0);
  CHECK((back - f).cwiseAbs().maxCoeff() < 1e-15);
  CHECK(model::network_features(f, 1.0) == f);
  CHECK_THROWS_WITH(model::network_features(Eigen::MatrixXd::Zero(5, 3), 2.0), Catch::Contains("[features]"));
}

TEST_CASE("root_velocity_scale: the factor tensor of a ragged batch marks two rows of every motion") {
  const int64_t C = 12;
  Segs sg = make_segments({3, 5});
  Tensor like = zeros({C * 8});
  std::vector<double> v = model::root_velocity_factors(like, sg, C, 0.5).to_vector();
  REQUIRE(v.size() == static_cast<size_t>(C * 8));
  size_t at = 0;
  for (int64_t L : {3, 5})
    for (int64_t c = 0; c < C; ++c)
      for (int64_t t = 0; t < L; ++t, ++at) CHECK(v[at] == (c == C - 6 || c == C - 4 ? 0.5 : 1.0));
}

TEST_CASE("root_velocity_scale: the training pyramid's real levels carry the factor on the root rows") {
  SB_REQUIRE_DATA(dir);
  model::Options o = model::Options::preset("quick");
  o.set("stages", "3");
  const auto motions = test::xia_pair(dir, o, 60, 52);
  model::Settings one(o);
  o.set("root_velocity_scale", "4");
  model::Settings four(o);
  const model::TrainingPyramid a = model::build_pyramid(motions, one), b = model::build_pyramid(motions, four);
  REQUIRE(a.S == b.S);
  const int64_t C = a.C;
  for (int s = 0; s < a.S; ++s)
    for (int k = 0; k < a.K; ++k) {
      const std::vector<double> ra = a.real[s][k].to_vector(), rb = b.real[s][k].to_vector();
      const int64_t L = a.lengths[s][k];
      int64_t bad = 0;
      for (int64_t c = 0; c < C; ++c)
        for (int64_t t = 0; t < L; ++t) {
          const double x = ra[c * L + t], y = rb[c * L + t];
          // float32 levels resampled in double: a factor of 4 is exact through both.
          if (c == C - 6 || c == C - 4 ? y != 4 * x : y != x) ++bad;
        }
      CHECK(bad == 0);
    }
}
