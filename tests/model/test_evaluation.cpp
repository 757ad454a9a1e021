// One evaluation (model/eval/evaluation_report.h) on a hand-built skeleton: the parts and switches of a map (a ramp's
// frames belong to no part), an output equal to its source scores 100 % coverage and zero diversity with
// its own foot skating and pace (half its path, half the pace), batches of any split give the same report, and bad
// outputs are refused; the skating of a motion against the labels its features carry (feature_skating).
#include <catch2/catch.hpp>

#include <cmath>

#include "io/contacts.h"
#include "io/features.h"
#include "model/eval/evaluation_report.h"

using namespace sb;
using namespace sb::model;

namespace {
// Root -> leg -> foot (a contact); the root walks along x with a bobbing, turning leg.
EvalSource walker(const std::string& name, int T, double phase) {
  EvalSource s;
  s.name = name;
  io::Skeleton& sk = s.skeleton;
  sk.family = "custom";
  sk.names = {"Hips", "Leg", "Foot"};
  sk.parents = {-1, 0, 1};
  sk.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, -0.5, 0), Eigen::Vector3d(0, -0.45, 0.1)};
  sk.orders.assign(3, io::EulerOrder{});
  sk.source_index = {0, 1, 2};
  sk.contacts = {2};
  io::Motion& m = s.motion;
  m.frames = T;
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < 3; ++j)
      m.rotations.push_back(io::axis_rotation(0, j == 0 ? 0.0 : 0.5 * std::sin(0.2 * t + phase)));
    m.root_positions.push_back(Eigen::Vector3d(0.005 * t, 1.0, 0));
  }
  s.features = io::encode_features(sk, m, io::contact_labels(sk, m));
  return s;
}
}  // namespace

TEST_CASE("evaluation: parts and switches of a map", "[metrics]") {
  MapContext ctx;
  ctx.motions = 2;
  EvalPlan plan;
  plan_from_map(plan, parse_map("0:40,ramp:10,1:50,1:5,0:30", ctx));
  REQUIRE(plan.parts.size() == 3);
  CHECK((plan.parts[0].source == 0 && plan.parts[0].start == 0 && plan.parts[0].frames == 40));
  CHECK((plan.parts[1].source == 1 && plan.parts[1].start == 50 && plan.parts[1].frames == 55));
  CHECK((plan.parts[2].source == 0 && plan.parts[2].start == 105 && plan.parts[2].frames == 30));
  REQUIRE(plan.switches.size() == 2);
  CHECK(plan.switches[0].at == 45.0);
  CHECK(plan.switches[1].at == 105.0);
}

TEST_CASE("evaluation: an output equal to its source, in any batch split", "[metrics]") {
  const std::vector<EvalSource> src{walker("a", 80, 0.0), walker("b", 80, 1.0)};
  EvalPlan plan;
  plan.skeleton = src[0].skeleton;
  plan.frames = 80;
  plan.parts = {{0, 0, 80}};
  const EvalOutput same{src[0].features, src[0].motion};
  Evaluator one(plan, src), split(plan, src);
  one.add({same, same, same});
  split.add({same});
  split.add({same, same});
  const EvalHeader hd;
  const io::json::Value r1 = report_json(one.finish(), hd), r2 = report_json(split.finish(), hd);
  CHECK(io::json::dump(r1) == io::json::dump(r2));
  CHECK(r1.at("coverage_gt2gen").as_number() == 100.0);
  CHECK(r1.at("coverage_gen2gt").as_number() == 100.0);
  CHECK(r1.at("global_diversity").as_number() < 1e-6);
  const io::json::Value& fs = r1.at("foot_skating");
  CHECK(fs.at("ratio").as_number() == Approx(1.0));
  CHECK(r1.at("l2_velocity").at("switches")[0].at("window")[0].as_int() == 24);  // the centre window of 80 frames
  // It travels as its clip does: 0.005 m a frame, 0.15 m/s at 30 fps.
  CHECK(r1.at("pace").as_number() == Approx(1.0));
  CHECK(r1.at("parts")[0].at("root_speed").as_number() == Approx(0.15));
  CHECK(r1.at("parts")[0].at("source_root_speed").as_number() == Approx(0.15));
  {
    // The same poses standing still for the first half: half the path.
    EvalOutput slow = same;
    for (int t = 0; t < 80; ++t) slow.motion.root_positions[static_cast<size_t>(t)].x() = 0.005 * std::max(0, t - 40);
    Evaluator e(plan, src);
    e.add({slow});
    CHECK(report_json(e.finish(), hd).at("pace").as_number() == Approx(39.0 / 79.0));
  }
  // Scored against the other clip instead, the same output covers less and costs more.
  plan.parts = {{1, 0, 80}};
  Evaluator other(plan, src);
  other.add({same});
  const io::json::Value r3 = report_json(other.finish(), hd);
  CHECK(r3.at("global_diversity").as_number() > 0.01);
  EvalOutput bad = same;
  bad.features(0, 3) = std::nan("");
  CHECK_THROWS_WITH(one.add({bad}), Catch::Contains("NaN"));
  bad = same;
  bad.features.conservativeResize(Eigen::NoChange, 70);
  CHECK_THROWS_WITH(one.add({bad}), Catch::Contains("output has 70 frames"));
}

TEST_CASE("evaluation: feature_skating is the mean horizontal contact speed over the labelled frames", "[metrics]") {
  EvalSource s = walker("w", 60, 0.3);
  const io::Skeleton& sk = s.skeleton;
  const io::FkResult fk = io::forward_kinematics(sk, s.motion);
  const int J = sk.num_joints(), foot = sk.contacts[0];
  auto speed = [&](int t) {
    const Eigen::Vector3d d = fk.pos(t, foot) - fk.pos(t - 1, foot);
    return std::hypot(d.x(), d.z()) / s.motion.frame_time;
  };
  // Every frame labelled: the mean over frames 1..T-1.
  Eigen::MatrixXd f = s.features;
  f.row(6 * J).setOnes();
  double mean = 0;
  for (int t = 1; t < 60; ++t) mean += speed(t) / 59.0;
  CHECK(std::abs(feature_skating(sk, s.motion, f) - mean) < 1e-12);
  // Only frames 10..19 labelled (0.5 itself is not a contact).
  f.row(6 * J).setZero();
  f.row(6 * J).segment(10, 10).setOnes();
  f(6 * J, 20) = 0.5;
  mean = 0;
  for (int t = 10; t < 20; ++t) mean += speed(t) / 10.0;
  CHECK(std::abs(feature_skating(sk, s.motion, f) - mean) < 1e-12);
  // No labelled frame: NaN; features of another skeleton: refused.
  f.row(6 * J).setZero();
  CHECK(std::isnan(feature_skating(sk, s.motion, f)));
  CHECK_THROWS_WITH(feature_skating(sk, s.motion, f.topRows(6)), Catch::Contains("[eval] features have 6 channels"));
}

TEST_CASE("evaluation: mean_root_step is the mean horizontal root step over a range", "[metrics]") {
  io::Motion m;
  m.frames = 5;
  for (int t = 0; t < 5; ++t) m.root_positions.push_back(Eigen::Vector3d(0.03 * t, 1.0 + 0.1 * t, -0.04 * t));
  CHECK(mean_root_step(m, 0, 5) == Approx(0.05));  // the height does not count
  CHECK(mean_root_step(m, 2, 4) == Approx(0.05));
  CHECK(mean_root_step(m, 3, 4) == 0.0);  // one frame: no step
  CHECK_THROWS_WITH(mean_root_step(m, 0, 6), Catch::StartsWith("[eval]"));
}
