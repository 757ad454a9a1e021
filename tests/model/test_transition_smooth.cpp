// Transition smoothing (model/infer/transition_smooth.h): a switch sharper than the target is smoothed until
// its window's peak jerk reaches the target or the pose change reaches the margin; frames away from the
// switch and windows already smooth enough stay bit for bit; bad options are named.
#include <catch2/catch.hpp>

#include <cmath>

#include "base/check.h"
#include "io/fk.h"
#include "io/rotations.h"
#include "model/eval/kinematic_metrics.h"
#include "model/infer/transition_smooth.h"

using namespace sb;
using namespace sb::model;

namespace {

// Hips -> Spine -> Arm -> Hand: the arm swings smoothly, then at frame 50 changes its angular velocity at
// once (a kink: one frame of infinite jerk, as a generator's sharp switch), while the root walks on.
struct Swing {
  io::Skeleton sk;
  io::Motion m;
};

Swing make_swing(int T = 100) {
  Swing s;
  s.sk.family = "custom";
  s.sk.names = {"Hips", "Spine", "Arm", "Hand"};
  s.sk.parents = {-1, 0, 1, 2};
  s.sk.offsets = {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 0.5, 0), Eigen::Vector3d(0.2, 0, 0),
                  Eigen::Vector3d(0.6, 0, 0)};
  s.sk.orders.assign(4, io::EulerOrder{});
  s.sk.source_index = {0, 1, 2, 3};
  s.m.frames = T;
  s.m.rotations.assign(static_cast<size_t>(T) * 4, Eigen::Matrix3d::Identity());
  s.m.root_positions.resize(T);
  for (int t = 0; t < T; ++t) {
    s.m.root_positions[t] = Eigen::Vector3d(0, 1, 0.01 * t);
    const double angle = t < 50 ? 0.02 * t : 1.0 - 0.03 * (t - 50);
    s.m.rot(t, 2, 4) = io::axis_rotation(2, angle);
  }
  return s;
}

}  // namespace

TEST_CASE("transition smooth: a sharp switch is smoothed towards the target, the rest kept", "[model]") {
  const Swing s = make_swing();
  const int T = s.m.frames;
  const io::FkResult before = io::forward_kinematics(s.sk, s.m);
  const FrameWindow w = switch_window(51, T - 3);
  const double jerk = peak_jerk(before, w);
  REQUIRE(jerk > 0.01);
  TransitionSmoothOptions opt;
  opt.target_jerk = 0.2 * jerk;
  opt.pose_margin = 0.05;
  const TransitionSmoothResult r = smooth_transitions(s.sk, s.m, {51}, opt);
  REQUIRE(r.windows.size() == 1);
  const TransitionSmoothWindow& tw = r.windows[0];
  INFO("peak jerk " << tw.jerk_before << " -> " << tw.jerk_after << ", pose change " << tw.pose_change);
  CHECK(tw.smoothed);
  CHECK(tw.jerk_before == jerk);
  CHECK(tw.jerk_after <= opt.target_jerk);
  CHECK(tw.pose_change <= opt.pose_margin);
  const io::FkResult after = io::forward_kinematics(s.sk, r.motion);
  CHECK(peak_jerk(after, w) == tw.jerk_after);
  // Frames beyond the smoothed span (the window and its pad) are the input's, bit for bit; rotations stay
  // rotations.
  for (int t = 0; t < T; ++t) {
    const bool inside = t >= w.begin - opt.pad && t <= w.end + 2 + opt.pad;
    if (!inside) {
      CHECK(r.motion.root_positions[t] == s.m.root_positions[t]);
      for (int j = 0; j < 4; ++j) CHECK(r.motion.rot(t, j, 4) == s.m.rot(t, j, 4));
    }
    for (int j = 0; j < 4; ++j) {
      const Eigen::Matrix3d& R = r.motion.rot(t, j, 4);
      CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-9);
    }
  }
  // The pose margin bounds the change: with a tight one the jerk falls less, and with none nothing moves.
  TransitionSmoothOptions tight = opt;
  tight.pose_margin = 0.1 * tw.pose_change;
  const TransitionSmoothResult rt = smooth_transitions(s.sk, s.m, {51}, tight);
  CHECK(rt.windows[0].pose_change <= tight.pose_margin);
  CHECK(rt.windows[0].jerk_after > tw.jerk_after);
  TransitionSmoothOptions none = opt;
  none.pose_margin = 0;
  const TransitionSmoothResult rn = smooth_transitions(s.sk, s.m, {51}, none);
  CHECK_FALSE(rn.windows[0].smoothed);
  CHECK(rn.motion.rotations == s.m.rotations);
}

TEST_CASE("transition smooth: a window already below the target is left alone and bad options are named", "[model]") {
  const Swing s = make_swing();
  TransitionSmoothOptions opt;
  opt.target_jerk = 1e3;
  const TransitionSmoothResult r = smooth_transitions(s.sk, s.m, {51, 80}, opt);
  REQUIRE(r.windows.size() == 2);
  for (const auto& w : r.windows) CHECK_FALSE(w.smoothed);
  CHECK(r.motion.rotations == s.m.rotations);
  CHECK(r.motion.root_positions == s.m.root_positions);
  CHECK(smooth_transitions(s.sk, s.m, {}, opt).windows.empty());
  TransitionSmoothOptions bad;
  bad.target_jerk = -1;
  CHECK_THROWS_WITH(smooth_transitions(s.sk, s.m, {51}, bad), Catch::Contains("[transition_smooth]"));
  bad = TransitionSmoothOptions{};
  bad.pad = -1;
  CHECK_THROWS_AS(smooth_transitions(s.sk, s.m, {51}, bad), sb::Error);
}

namespace {

// A body with hubs: Hips (spine and two legs) -> Spine -> Chest (neck and two arms); the right arm kinks at
// frame 50 (as make_swing's), and every other joint jitters a little all along (as a generator's do), so
// smoothing the whole body spends the pose margin on joints that were not the switch's problem.
Swing make_body(int T = 100) {
  Swing s;
  s.sk.family = "custom";
  s.sk.names = {"Hips", "Spine", "LLeg", "RLeg", "Chest", "Neck", "LArm", "RArm", "RFore", "RHand"};
  s.sk.parents = {-1, 0, 0, 0, 1, 4, 4, 4, 7, 8};
  s.sk.offsets = {Eigen::Vector3d(0, 1, 0),       Eigen::Vector3d(0, 0.3, 0),  Eigen::Vector3d(0.1, -0.9, 0),
                  Eigen::Vector3d(-0.1, -0.9, 0), Eigen::Vector3d(0, 0.3, 0),  Eigen::Vector3d(0, 0.2, 0),
                  Eigen::Vector3d(0.2, 0, 0),     Eigen::Vector3d(-0.2, 0, 0), Eigen::Vector3d(-0.3, 0, 0),
                  Eigen::Vector3d(-0.3, 0, 0)};
  const int J = 10;
  s.sk.orders.assign(J, io::EulerOrder{});
  s.sk.source_index = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  s.m.frames = T;
  s.m.rotations.assign(static_cast<size_t>(T) * J, Eigen::Matrix3d::Identity());
  s.m.root_positions.resize(T);
  for (int t = 0; t < T; ++t) {
    s.m.root_positions[t] = Eigen::Vector3d(0, 1, 0.01 * t);
    for (int j : {1, 2, 3, 5, 6}) s.m.rot(t, j, J) = io::axis_rotation(0, 0.004 * std::sin(1.3 * t + j));
    const double angle = t < 50 ? 0.02 * t : 1.0 - 0.03 * (t - 50);
    s.m.rot(t, 7, J) = io::axis_rotation(2, angle);
  }
  return s;
}

}  // namespace

TEST_CASE("transition smooth: short of the target, the worst joint's limb is smoothed on its own", "[model]") {
  const Swing s = make_body();
  const int J = 10;
  const FrameWindow w = switch_window(51, s.m.frames - 3);
  const double jerk = peak_jerk(io::forward_kinematics(s.sk, s.m), w);
  TransitionSmoothOptions opt;
  opt.target_jerk = 0.05 * jerk;
  opt.limb_rounds = 0;
  opt.pose_margin = 1.0;
  const double needed = smooth_transitions(s.sk, s.m, {51}, opt).windows[0].pose_change;
  opt.pose_margin = 0.5 * needed;  // the whole-body pass alone stops short
  const TransitionSmoothResult body = smooth_transitions(s.sk, s.m, {51}, opt);
  REQUIRE(body.windows[0].smoothed);
  REQUIRE(body.windows[0].jerk_after > opt.target_jerk);
  CHECK(body.windows[0].limbs == 0);
  TransitionSmoothOptions with = opt;
  with.limb_rounds = 4;
  const TransitionSmoothResult limb = smooth_transitions(s.sk, s.m, {51}, with);
  const TransitionSmoothWindow& lw = limb.windows[0];
  INFO("peak jerk " << lw.jerk_before << ": whole body " << body.windows[0].jerk_after << ", then limbs "
                    << lw.jerk_after << " (" << lw.limbs << "), pose change " << lw.pose_change);
  CHECK(lw.limbs >= 1);
  CHECK(lw.jerk_after < body.windows[0].jerk_after);
  CHECK(lw.pose_change <= with.pose_margin);
  CHECK(peak_jerk(io::forward_kinematics(s.sk, limb.motion), w) == lw.jerk_after);
  // The first limb is the right arm's (RArm, RFore: what places the hand); a joint off every limb taken, the
  // root and the hub's own rotation, keeps the whole-body pass's rotation.
  for (int t = 0; t < s.m.frames; ++t) {
    CHECK(limb.motion.root_positions[t] == body.motion.root_positions[t]);
    for (int j : {0, 4}) CHECK(limb.motion.rot(t, j, J) == body.motion.rot(t, j, J));
  }
}
