// The SPEC §10 metrics (model/eval/patch_metrics.h, model/eval/kinematic_metrics.h) on hand-built sequences with known
// answers: coverage of a motion against itself, of a shifted sub-clip (both directions, threshold edge),
// the diagonal-trick DP against a brute-force recursion on toy cost matrices, thread-count independence,
// L2 velocity/acceleration and peak jerk on analytic trajectories, window clipping at both ends, foot
// skating on a synthetic sliding foot, and the per-family L2 joints on real clips.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "io/clip.h"
#include "io/fk.h"
#include "model/eval/kinematic_metrics.h"
#include "model/eval/patch_metrics.h"
#include "tests/support/data.h"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace sb;
using namespace sb::model;

namespace {

// d x L features: channel 0 = slope * t (so frames `s` apart cost slope * s), the rest smooth noise.
Eigen::MatrixXd ramp_features(int d, int L, double slope, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 0.05);
  Eigen::MatrixXd f(d, L);
  for (int t = 0; t < L; ++t) {
    f(0, t) = slope * t;
    for (int c = 1; c < d; ++c) f(c, t) = std::sin(0.1 * t + c) + n(rng);
  }
  return f;
}

// G by the SPEC's recursion, literally: O(La^2 Lb).
double dp_brute(const RowMatrix& c, int64_t min_seg) {
  const int64_t La = c.rows(), Lb = c.cols();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> G(La + 1, inf);
  G[0] = 0;
  for (int64_t i = min_seg; i <= La; ++i)
    for (int64_t l = 0; l <= i - min_seg; ++l) {
      if (G[l] == inf) continue;
      for (int64_t k = 0; k + (i - l) <= Lb; ++k) {
        double s = 0;
        for (int64_t t = 0; t < i - l; ++t) s += c(l + t, k + t);
        G[i] = std::min(G[i], G[l] + s);
      }
    }
  return G[La];
}

io::Skeleton chain_skeleton(int joints) {
  io::Skeleton sk;
  sk.family = "custom";
  for (int j = 0; j < joints; ++j) {
    sk.names.push_back(j == 0 ? "Hips" : "J" + std::to_string(j));
    sk.parents.push_back(j - 1);
    sk.offsets.push_back(j == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0, -0.5, 0));
    sk.orders.push_back(io::EulerOrder{});
    sk.source_index.push_back(j);
  }
  return sk;
}

io::Motion still_motion(int joints, int T) {
  io::Motion m;
  m.frames = T;
  m.rotations.assign(static_cast<size_t>(T) * joints, Eigen::Matrix3d::Identity());
  m.root_positions.assign(T, Eigen::Vector3d::Zero());
  return m;
}

}  // namespace

TEST_CASE("metrics: coverage and diversity of a motion against itself", "[metrics]") {
  const Eigen::MatrixXd a = ramp_features(12, 90, 1.0, 1);
  const WindowCosts wc = window_costs(a, a);
  const auto g2g = best_window_costs(wc, kCoverageWindow, /*from_b=*/true);
  const auto gen = best_window_costs(wc, kCoverageWindow, false);
  REQUIRE(g2g.size() == 60);  // i = 0 .. L - 31
  CHECK(count_below(g2g, kCoverageThreshold).percent() == 100.0);
  CHECK(count_below(gen, kCoverageThreshold).percent() == 100.0);
  const auto local = best_window_costs(wc, kLocalWindow, false);
  REQUIRE(local.size() == 75);
  for (double v : local) CHECK(v < 1e-6);
  CHECK(global_diversity_total(wc) / 90 < 1e-6);
}

TEST_CASE("metrics: a shifted sub-clip covers only the GT windows it contains", "[metrics]") {
  // GT = frames 0..99, generated = GT frames 20..99. Frames s apart differ by slope * s in channel 0.
  for (double slope : {10.0, 1.5}) {
    const Eigen::MatrixXd gt = ramp_features(8, 100, slope, 2);
    const Eigen::MatrixXd gen = gt.middleCols(20, 80);
    const WindowCosts wc = window_costs(gen, gt);  // A = generated, B = GT
    const WindowCount gen2gt = count_below(best_window_costs(wc, kCoverageWindow, false), kCoverageThreshold);
    const WindowCount gt2gen = count_below(best_window_costs(wc, kCoverageWindow, true), kCoverageThreshold);
    CHECK(gen2gt.windows == 50);
    CHECK(gen2gt.hits == 50);
    CHECK(gt2gen.windows == 70);
    // GT windows starting at 20..69 are in the generated clip; window 19 is 1 frame off (cost ~slope per
    // frame: covered for slope 1.5 < 2, not for 10), window 18 is 2 frames off (3 and 20: never covered).
    CHECK(gt2gen.hits == (slope < 2.0 ? 51 : 50));
  }
}

TEST_CASE("metrics: the diagonal DP equals the brute-force recursion", "[metrics]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 3);
  for (auto [La, Lb, seg] :
       std::vector<std::tuple<int, int, int>>{{9, 7, 3}, {12, 5, 2}, {6, 10, 3}, {7, 4, 3}, {5, 9, 6}}) {
    RowMatrix c(La, Lb);
    for (int i = 0; i < La; ++i)
      for (int k = 0; k < Lb; ++k) c(i, k) = u(rng);
    const double brute = dp_brute(c, seg), fast = global_diversity_total(window_costs(c), seg);
    INFO(La << "x" << Lb << " segments >= " << seg);
    if (std::isinf(brute)) {
      CHECK(std::isinf(fast));
    } else {
      CHECK(fast == Approx(brute).epsilon(1e-12));
    }
  }
  // A cost matrix with one cheap diagonal run: the optimum copies it.
  RowMatrix c = RowMatrix::Constant(8, 8, 1.0);
  for (int t = 0; t < 8; ++t) c(t, t) = 0.0;
  CHECK(global_diversity_total(window_costs(c), 3) == 0.0);
}

TEST_CASE("metrics: kernels give the same bits for any thread count", "[metrics]") {
#ifdef _OPENMP
  const Eigen::MatrixXd a = ramp_features(30, 140, 0.05, 3), b = ramp_features(30, 90, 0.05, 4);
  const int before = omp_get_max_threads();
  omp_set_num_threads(1);
  const WindowCosts w1 = window_costs(a, b);
  const double d1 = global_diversity_total(w1);
  const auto c1 = best_window_costs(w1, kCoverageWindow, true);
  omp_set_num_threads(3);
  const WindowCosts w3 = window_costs(a, b);
  const double d3 = global_diversity_total(w3);
  const auto c3 = best_window_costs(w3, kCoverageWindow, true);
  omp_set_num_threads(before);
  CHECK(w1.P == w3.P);
  CHECK(d1 == d3);
  CHECK(c1 == c3);
  CHECK(std::isfinite(d1));
#else
  WARN("built without OpenMP");
#endif
}

TEST_CASE("metrics: the batch path (fused costs, reused buffers) gives the bits of one pair alone", "[metrics]") {
  // Sizes cross the 64-row cost blocks and differ per pair, so the reused prefix buffer is resized and its
  // border rewritten; the from-B window scan (row-wise) is checked against the direct definition.
  const Eigen::MatrixXd gt = ramp_features(24, 97, 0.05, 5);
  const Eigen::MatrixXd g1 = ramp_features(24, 150, 0.07, 6), g2 = ramp_features(24, 61, 0.03, 7),
                        g3 = ramp_features(24, 150, 0.05, 8);
  const std::vector<const Eigen::MatrixXd*> gens = {&g1, &g2, &g3, &g1}, gts = {&gt, &gt, &gt, &gt};
  const std::vector<PatchScores> batch = patch_scores_batch(gens, gts);
  REQUIRE(batch.size() == 4);
  for (size_t i = 0; i < gens.size(); ++i) {
    const PatchScores one = patch_scores(*gens[i], gt);
    CHECK(batch[i].gt2gen.hits == one.gt2gen.hits);
    CHECK(batch[i].gt2gen.windows == one.gt2gen.windows);
    CHECK(batch[i].gen2gt.hits == one.gen2gt.hits);
    CHECK(batch[i].local_sum == one.local_sum);
    CHECK(batch[i].local_windows == one.local_windows);
    CHECK(batch[i].dp_total == one.dp_total);
    CHECK(std::isfinite(one.local_sum));
  }
  const WindowCosts wc = window_costs(g1, gt);
  const auto fast = best_window_costs(wc, kCoverageWindow, true);
  REQUIRE(fast.size() == static_cast<size_t>(wc.cols() - kCoverageWindow));
  for (int64_t i = 0; i < wc.cols() - kCoverageWindow; ++i) {
    double b = std::numeric_limits<double>::infinity();
    for (int64_t k = 0; k <= wc.rows() - kCoverageWindow; ++k) b = std::min(b, wc.gc_rev(i, i + kCoverageWindow, k));
    CHECK(fast[static_cast<size_t>(i)] == b * (1.0 / static_cast<double>(kCoverageWindow)));
  }
}

TEST_CASE("metrics: L2 velocity, acceleration and peak jerk on analytic trajectories", "[metrics]") {
  // Root at x = a t^2: s_t = a (2t - 1) for t >= 1 and s_0 = 0, so the velocity curve is a at t = 0 and 2a
  // after; the acceleration curve is a at t = 0 and 0 after. The third difference of t^2 is 0.
  const double a = 0.01;
  const int T = 60;
  const io::Skeleton sk = chain_skeleton(2);
  io::Motion m = still_motion(2, T);
  for (int t = 0; t < T; ++t) m.root_positions[t] = Eigen::Vector3d(a * t * t, 1.0, 0);
  const io::FkResult fk = io::forward_kinematics(sk, m);
  const SpeedCurves c = speed_curves(fk, {0, 1});
  REQUIRE(c.velocity.cols() == T - 1);
  REQUIRE(c.acceleration.cols() == T - 2);
  CHECK(c.velocity(0, 0) == Approx(a));
  CHECK(c.velocity(1, 5) == Approx(2 * a));
  CHECK(c.acceleration(0, 0) == Approx(a));
  CHECK(c.acceleration(1, 7) == Approx(0).margin(1e-12));
  CHECK(window_mean(c.velocity, switch_window(30.0, T - 1)) == Approx(2 * a));
  CHECK(peak_jerk(fk, switch_window(30.0, T - 3)) == Approx(0).margin(1e-12));
  // x = a t^3: third difference 6a at every frame.
  for (int t = 0; t < T; ++t) m.root_positions[t] = Eigen::Vector3d(a * t * t * t, 1.0, 0);
  const io::FkResult fk3 = io::forward_kinematics(sk, m);
  CHECK(peak_jerk(fk3, switch_window(30.0, T - 3)) == Approx(6 * a));
  CHECK(quantile(jerk_values(fk3, {0, T}), 0.99) == Approx(6 * a));
}

TEST_CASE("metrics: transition windows are clipped at both ends", "[metrics]") {
  FrameWindow w = switch_window(3.0, 100);  // c = 2
  CHECK(w.begin == 0);
  CHECK(w.end == 17);
  w = switch_window(98.6, 100);  // c = 97
  CHECK(w.begin == 82);
  CHECK(w.end == 100);
  w = switch_window(50.0, 99);  // c = 49
  CHECK(w.begin == 34);
  CHECK(w.end == 64);
  // The general rule equals the code's centre window for even T with b = T/2.
  for (int T : {40, 100, 361 - 1}) {
    const FrameWindow s = switch_window(T / 2.0, T - 1), c = centre_window(T, T - 1);
    CHECK(s.begin == c.begin);
    CHECK(s.end == c.end);
  }
  w = centre_window(10, 9);
  CHECK(w.begin == 0);
  CHECK(w.end == 9);
  CHECK(std::isnan(window_mean(Eigen::MatrixXd::Ones(2, 5), FrameWindow{6, 9})));
}

TEST_CASE("metrics: foot skating of a synthetic sliding foot", "[metrics]") {
  // Root -> foot 0.5 m below. The root slides 1 cm/frame along x and bobs in y (vertical speed never
  // counts); the foot is labelled in contact on frames 10..19 only, and sprints elsewhere.
  const int T = 40;
  io::Skeleton sk = chain_skeleton(2);
  sk.contacts = {1};
  io::Motion m = still_motion(2, T);
  double x = 0;
  for (int t = 0; t < T; ++t) {
    x += (t >= 10 && t < 20) ? 0.01 : 0.2;
    m.root_positions[t] = Eigen::Vector3d(x, 1.0 + 0.05 * std::sin(t), 0);
  }
  Eigen::MatrixXd labels = Eigen::MatrixXd::Zero(1, T);
  labels.block(0, 10, 1, 10).setConstant(1.0);
  labels(0, 0) = 1.0;  // frame 0 has no previous frame: never counted
  const auto s = foot_skating(sk, io::forward_kinematics(sk, m), labels, 1.0 / 30.0);
  REQUIRE(s.size() == 1);
  CHECK(s[0].frames == 10);
  // Frame 10's step from frame 9 is already 1 cm (x advances by 0.01 from t = 10 on).
  CHECK(s[0].mean() == Approx(0.3));
  // Moving frames: a labelled frame whose 3D step (the bob included) exceeds the contact threshold, as the
  // sources' labelling would see it; here every labelled step is 1 cm along x, so the bob decides.
  int moving = 0;
  for (int t = 10; t < 20; ++t)
    moving += std::hypot(0.01, 0.05 * (std::sin(t) - std::sin(t - 1))) > sk.contact_threshold;
  REQUIRE(moving > 0);
  REQUIRE(moving < 10);
  CHECK(s[0].moving_speed_sum == Approx(0.3 * moving));
  CHECK(s[0].moving_share() == Approx(moving / 10.0));
  CHECK(s[0].seen == T - 1);
  CHECK(s[0].labelled_share() == Approx(10.0 / (T - 1)));
  SkateSum sum = s[0];
  sum += s[0];
  CHECK(sum.frames == 20);
  CHECK(sum.moving_speed_sum == Approx(2 * s[0].moving_speed_sum));
  CHECK(sum.moving_share() == Approx(s[0].moving_share()));
  CHECK(std::isnan(SkateSum{}.moving_share()));
  CHECK_THROWS_WITH(foot_skating(sk, io::forward_kinematics(sk, m), Eigen::MatrixXd::Zero(2, T), 1.0 / 30.0),
                    Catch::Contains("[eval] contact labels are 2x40"));
}

TEST_CASE("metrics: L2 joints per family on real clips", "[metrics][slow]") {
  SB_REQUIRE_DATA(dir);
  auto names = [](const io::Skeleton& sk, const std::vector<int>& js) {
    std::vector<std::string> n;
    for (int j : js) n.push_back(sk.names[j]);
    return n;
  };
  const io::Clip xia = io::load_clip(dir + "/ganimator/Xia/normal.bvh");
  CHECK(names(xia.skeleton, l2_joints(xia.skeleton, L2Joints::blend_code)) ==
        std::vector<std::string>{"Hips", "LeftHand", "RightHand", "LeftToeBase", "RightToeBase"});
  const io::Clip bandai = io::load_clip(dir + "/bandai-namco-1/dataset-1_run_happy_001.bvh");
  const auto bj = names(bandai.skeleton, l2_joints(bandai.skeleton, L2Joints::anatomical));
  REQUIRE(bj.size() == 5);
  CHECK(bj[3] == "Toes_L");
  CHECK(bj[4] == "Toes_R");
}
