// The robust foot fix (model/infer/foot_fix.h, `foot_fix = robust`, the default): which frames it pins (label
// AND a slow foot, hysteresis, short runs, re-planting a drifting foot), the eased displacement (exact on
// fixed frames, third differences minimal, zero far away), the leg chains of the families' leg shapes,
// the root glide (a stance drift cancelled, smoothly, and nothing else), and the whole fix on a synthetic
// walk: slides removed, root (without the glide) and upper body untouched to the bit, no
// added jerk at a contact the generator mislabels on a swinging foot, and a final check that leaves a run
// raw when it fails. On a real clip ([slow]): a sliding foot is pinned without a pop.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "base/check.h"
#include "io/clip.h"
#include "io/contacts.h"
#include "io/fk.h"
#include "io/rotations.h"
#include "model/eval/kinematic_metrics.h"
#include "model/infer/foot_fix.h"
#include "tests/support/data.h"

using namespace sb;
using namespace sb::model;

namespace {

// A straight line of frames at `speed` m/frame along x, as a T x 3 track.
Eigen::MatrixXd line_track(const std::vector<double>& speed) {
  Eigen::MatrixXd p = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(speed.size()), 3);
  for (size_t t = 1; t < speed.size(); ++t) p(t, 0) = p(t - 1, 0) + speed[t];
  return p;
}

// Hips -> UpLeg -> Leg -> Foot -> Toe on both sides, plus a spine (so the hips branch): bandai21's leg
// shape, Foot and Toe the contacts. The root walks +z at 12 mm/frame; each foot alternates a stance
// (the leg swept back so the foot stays nearly still, but with a residual slide) and a swing.
struct Walker {
  io::Skeleton sk;
  io::Motion m;
  Eigen::MatrixXd labels;
};

Walker make_walker(int T = 120) {
  Walker w;
  w.sk.family = "custom";
  w.sk.names = {"Hips",  "UpLeg_L", "Leg_L",  "Foot_L", "Toes_L", "UpLeg_R",
                "Leg_R", "Foot_R",  "Toes_R", "Spine",  "Head"};
  w.sk.parents = {-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9};
  const Eigen::Vector3d down(0, -0.45, 0), toe(0, -0.05, 0.12);
  w.sk.offsets = {Eigen::Vector3d(0, 0.95, 0),
                  Eigen::Vector3d(0.1, 0, 0),
                  down,
                  down,
                  toe,
                  Eigen::Vector3d(-0.1, 0, 0),
                  down,
                  down,
                  toe,
                  Eigen::Vector3d(0, 0.2, 0),
                  Eigen::Vector3d(0, 0.5, 0)};
  w.sk.orders.assign(11, io::EulerOrder{});
  w.sk.source_index = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  w.sk.contacts = {3, 4, 7, 8};
  const int J = 11;
  w.m.frames = T;
  w.m.rotations.assign(static_cast<size_t>(T) * J, Eigen::Matrix3d::Identity());
  w.m.root_positions.resize(T);
  w.labels = Eigen::MatrixXd::Zero(4, T);
  const double period = 40;  // frames per stride
  for (int t = 0; t < T; ++t) {
    w.m.root_positions[t] = Eigen::Vector3d(0, 0.92, 0.012 * t);
    for (int side = 0; side < 2; ++side) {
      const double ph = std::fmod(t / period + 0.5 * side, 1.0);  // 0..0.6 stance, 0.6..1 swing
      // Hip angle: stance sweeps from +a to -a (the foot moves back under the walking body at ~11 mm of
      // its 12 mm/frame: a 1 mm/frame slide); swing brings it forward with a knee bend.
      const double a = 0.147;
      double hip, knee = 0.6;  // a bent stance leg: the pins stay within reach
      if (ph < 0.6) {
        hip = a - 2 * a * ph / 0.6;
      } else {
        const double u = (ph - 0.6) / 0.4;
        hip = -a + 2 * a * (0.5 - 0.5 * std::cos(M_PI * u));
        knee += 0.8 * std::sin(M_PI * u);
      }
      const int up = side ? 5 : 1;
      w.m.rot(t, up, J) = io::axis_rotation(0, -hip);
      w.m.rot(t, up + 1, J) = io::axis_rotation(0, knee);
      const bool stance = ph > 0.04 && ph < 0.56;
      w.labels(2 * side, t) = w.labels(2 * side + 1, t) = stance ? 0.9 : 0.1;
    }
  }
  return w;
}

double max_jerk_of(const io::FkResult& fk, const std::vector<int>& joints) {
  return peak_jerk(fk, {0, fk.frames}, joints);
}

}  // namespace

TEST_CASE("foot_fix robust: pinnable frames need the label and a slow foot", "[model]") {
  const double thr = 0.018;
  FootFixOptions opt;  // the mechanism at stated settings (the defaults are gate 3, enter 1, drift 8)
  opt.gate = 1;
  opt.enter = 0.5;
  opt.min_run = 3;
  opt.max_drift = 2;
  // Labelled 2..12; the foot is slow (2 mm) on 4..10, fast (30 mm) on 2..3 and 11..12.
  std::vector<double> sp(16, 0.03);
  for (int t = 4; t <= 10; ++t) sp[t] = 0.002;
  std::vector<bool> lab(16, false);
  for (int t = 2; t <= 12; ++t) lab[t] = true;
  int dropped = -1;
  std::vector<bool> pin = pinnable_frames(lab, line_track(sp), thr, opt, &dropped);
  CHECK(dropped == 0);
  for (int t = 0; t < 16; ++t) {
    INFO("frame " << t);
    CHECK(pin[t] == (t >= 4 && t <= 10));
  }
  // Hysteresis: frames between the entry speed (9 mm) and the gate (18 mm) continue a run but never
  // start or end one.
  sp.assign(16, 0.03);
  for (int t = 4; t <= 10; ++t) sp[t] = 0.012;
  sp[6] = 0.004;
  sp[7] = 0.004;
  sp[8] = 0.004;
  pin = pinnable_frames(lab, line_track(sp), thr, opt, &dropped);
  for (int t = 0; t < 16; ++t) CHECK(pin[t] == (t >= 6 && t <= 8));
  // A slow stretch of 2 frames is shorter than min_run: dropped, and counted.
  sp.assign(16, 0.03);
  sp[5] = sp[6] = 0.001;
  pin = pinnable_frames(lab, line_track(sp), thr, opt, &dropped);
  CHECK(std::count(pin.begin(), pin.end(), true) == 0);
  CHECK(dropped == 1);
  // Unlabelled frames are never pinned, however still the foot.
  pin = pinnable_frames(std::vector<bool>(16, false), line_track(std::vector<double>(16, 0.0)), thr, opt, &dropped);
  CHECK(std::count(pin.begin(), pin.end(), true) == 0);
  CHECK(dropped == 0);
}

TEST_CASE("foot_fix robust: a drifting foot is re-planted, with a glide between pins", "[model]") {
  const double thr = 0.018;
  FootFixOptions opt;
  opt.max_drift = 2;
  // 100 labelled frames drifting 5 mm/frame: 36 mm of drift budget lasts 8 frames per pin.
  const std::vector<double> sp(100, 0.005);
  const std::vector<bool> lab(100, true);
  const std::vector<bool> pin = pinnable_frames(lab, line_track(sp), thr, opt);
  const auto runs = contact_runs(pin);
  REQUIRE(runs.size() >= 3);
  const Eigen::MatrixXd p = line_track(sp);
  const int gap = ease_frames(opt.max_drift * thr, thr, opt);
  CHECK(gap >= 10);  // a rest-to-rest glide of 36 mm within 1.8 mm/frame^3 of jerk needs about 11 frames
  for (size_t r = 0; r < runs.size(); ++r) {
    CHECK((p.row(runs[r].second) - p.row(runs[r].first)).norm() <= opt.max_drift * thr + 1e-12);
    if (r > 0) CHECK(runs[r].first - runs[r - 1].second - 1 == gap);
  }
}

TEST_CASE("foot_fix robust: ease frames grow with the distance, within the window limits", "[model]") {
  FootFixOptions opt;
  const double thr = 0.018;
  CHECK(ease_frames(0.0, thr, opt) == opt.min_window);
  CHECK(ease_frames(0.001, thr, opt) == opt.min_window);
  const int a = ease_frames(0.02, thr, opt), b = ease_frames(0.08, thr, opt);
  CHECK(a > opt.min_window);
  CHECK(b > a);
  CHECK(ease_frames(10.0, thr, opt) == opt.max_window);
  // The rule: n^3 >= 60 d / jerk target and n >= 1.875 d / speed target.
  const double n = std::cbrt(60 * 0.02 / (opt.ease_jerk * thr));
  CHECK(a == static_cast<int>(std::ceil(std::max(n, 1.875 * 0.02 / (opt.ease_speed * thr)))));
}

TEST_CASE("foot_fix robust: smooth_fill keeps fixed frames and minimises third differences", "[model]") {
  const int T = 30;
  std::vector<double> v(T, 0.0);
  std::vector<bool> fixed(T, true);
  for (int t = 8; t < 20; ++t) fixed[t] = false;  // free frames 8..19 between a ramp and a plateau
  for (int t = 0; t < 8; ++t) v[t] = 0.001 * t;
  for (int t = 20; t < T; ++t) v[t] = 0.05;
  const std::vector<double> x = smooth_fill(v, fixed);
  for (int t = 0; t < T; ++t)
    if (fixed[t]) CHECK(x[t] == v[t]);
  auto cost = [&](const std::vector<double>& y) {
    double c = 0;
    for (int t = 0; t + 3 < T; ++t) c += std::pow(y[t + 3] - 3 * y[t + 2] + 3 * y[t + 1] - y[t], 2);
    return c;
  };
  // Optimal: any perturbation of a free frame raises the cost.
  const double c0 = cost(x);
  for (int t = 8; t < 20; ++t)
    for (double e : {1e-4, -1e-4}) {
      std::vector<double> y = x;
      y[t] += e;
      CHECK(cost(y) > c0);
    }
  // Monotone between the ramp and the plateau, no overshoot.
  for (int t = 8; t < 20; ++t) {
    CHECK(x[t] >= x[t - 1] - 1e-12);
    CHECK(x[t] <= 0.05 + 1e-12);
  }
  // All fixed: the values themselves; none fixed: zeros (nothing to follow).
  CHECK(smooth_fill(v, std::vector<bool>(T, true)) == v);
  const std::vector<double> z = smooth_fill(v, std::vector<bool>(T, false));
  for (double e : z) CHECK(std::abs(e) < 1e-9);
  CHECK_THROWS_AS(smooth_fill(v, std::vector<bool>(T - 1, true)), sb::Error);
}

TEST_CASE("foot_fix robust: leg chains of the families' leg shapes", "[model]") {
  const Walker w = make_walker(8);
  const std::vector<LegChain> legs = leg_chains(w.sk);
  REQUIRE(legs.size() == 2);
  // Foot and toe of a side are one leg: hip, knee, ankle turn; the top is the hip (UpLeg).
  CHECK(legs[0].contacts == std::vector<int>({0, 1}));
  CHECK(legs[0].joints == std::vector<int>({1, 2, 3}));
  CHECK(legs[0].top == 1);
  CHECK(legs[1].contacts == std::vector<int>({2, 3}));
  CHECK(legs[1].joints == std::vector<int>({5, 6, 7}));
  // cmu31's shape: a pelvis joint (LHipJoint) above the hip: toe base -> foot, leg, up leg (3 joints),
  // the pelvis joint stays.
  io::Skeleton c;
  c.names = {"Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "Spine"};
  c.parents = {-1, 0, 1, 2, 3, 4, 0};
  c.offsets.assign(7, Eigen::Vector3d(0, -0.3, 0));
  c.contacts = {5};
  const auto lc = leg_chains(c);
  REQUIRE(lc.size() == 1);
  CHECK(lc[0].joints == std::vector<int>({2, 3, 4}));
  // mixamo24's: toe base and toe end are both contacts; their chains overlap, one leg of four joints.
  io::Skeleton m;
  m.names = {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LeftToe_End", "Spine"};
  m.parents = {-1, 0, 1, 2, 3, 4, 0};
  m.offsets.assign(7, Eigen::Vector3d(0, -0.3, 0));
  m.contacts = {5, 4};
  const auto lm = leg_chains(m);
  REQUIRE(lm.size() == 1);
  CHECK(lm[0].contacts == std::vector<int>({0, 1}));
  CHECK(lm[0].joints == std::vector<int>({1, 2, 3, 4}));
  // A contact right below a branching root has nothing to turn: no chain.
  io::Skeleton s;
  s.names = {"Root", "FootA", "FootB"};
  s.parents = {-1, 0, 0};
  s.offsets.assign(3, Eigen::Vector3d(0, -0.5, 0));
  s.contacts = {1, 2};
  CHECK(leg_chains(s).empty());
}

TEST_CASE("foot_fix robust: a sliding walk is pinned, root and upper body untouched", "[model]") {
  const Walker w = make_walker();
  const int T = w.m.frames, J = w.sk.num_joints();
  // The walker's stance legs sweep at a fixed knee bend, so a still foot needs up to 1.4 % more reach at
  // the ends of a stance than the raw leg has: with the default reach limit (98 % of the straight leg)
  // part of that is clamped and the slide only drops; with the full leg allowed it is removed.
  const FootFixResult clamped = fix_foot_contacts(w.sk, w.m, w.labels);
  CHECK(clamped.report.residual_max > 1e-3);
  for (const auto& rc : clamped.report.contacts) CHECK(rc.slide_after * 2 <= rc.slide_before);
  FootFixOptions full;
  full.reach = 1.0;
  full.root_glide = false;  // the walker's root is right: its 1 mm/frame slide is the legs' (the glide: below)
  // Pins in 3D: ankle and toe then hold a rigid foot. With the default horizontal pins, a foot that pitches
  // (the heel lifting) cannot keep both its ends' horizontal positions at their raw heights, so less of the
  // toes' slide goes (checked below, at the default settings).
  full.pin_vertical = true;
  const FootFixResult res = fix_foot_contacts(w.sk, w.m, w.labels, full);
  CHECK(res.report.method == "robust");
  REQUIRE(res.report.contacts.size() == 4);
  const io::FkResult before = io::forward_kinematics(w.sk, w.m), after = io::forward_kinematics(w.sk, res.motion);
  for (const auto& rc : res.report.contacts) {
    INFO(rc.name << ": " << rc.runs << " runs, " << rc.pinned_frames << " of " << rc.contact_frames
                 << " labelled frames pinned, slide " << rc.slide_before << " -> " << rc.slide_after << ", "
                 << rc.reverted_runs << " reverted");
    CHECK(rc.runs >= 2);
    CHECK(rc.pinned_frames >= rc.contact_frames / 2);
    CHECK(rc.slide_before > 0.005);
    CHECK(rc.slide_after * 4 <= rc.slide_before);
  }
  CHECK(res.report.changed_frames > 0);
  // Ankle and toe are pinned to their own runs' means; where one is pinned and the other eases (the heel
  // lifting first), their targets can disagree with the foot's length: by millimetres when a pin may
  // drift 2 x threshold (36 mm), by up to a centimetre at the default 8 x threshold, whose longer pins
  // remove more of the slide.
  CHECK(res.report.residual_max < 1.2e-2);
  FootFixOptions short_pins = full;
  short_pins.max_drift = 2;
  CHECK(fix_foot_contacts(w.sk, w.m, w.labels, short_pins).report.residual_max < 5e-3);
  // Without the glide, the root, the spine and the head are the raw motion's, bit for bit; so are joints of
  // frames the fix did not touch.
  CHECK(res.motion.root_positions == w.m.root_positions);
  for (int t = 0; t < T; ++t)
    for (int j : {0, 9, 10}) CHECK(res.motion.rot(t, j, J) == w.m.rot(t, j, J));
  // No pop: the legs' peak jerk stays within the check's allowance of the raw legs'.
  const std::vector<int> legs = {1, 2, 3, 4, 5, 6, 7, 8};
  const double jr = max_jerk_of(before, legs), jf = max_jerk_of(after, legs);
  INFO("leg peak jerk raw " << jr << ", fixed " << jf << " m/frame^3");
  CHECK(jf <= jr * 1.1 + 0.001);
  // Rotations stay rotations.
  for (const auto& R : res.motion.rotations) CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-9);
  // The default horizontal pins: a third of the slide or less is left.
  FootFixOptions flat = full;
  flat.pin_vertical = false;
  for (const auto& rc : fix_foot_contacts(w.sk, w.m, w.labels, flat).report.contacts) {
    INFO(rc.name << ": horizontal slide " << rc.slide_before << " -> " << rc.slide_after);
    CHECK(rc.slide_after * 3 <= rc.slide_before);
  }
}

TEST_CASE("foot_fix robust: a contact mislabelled on a swinging foot adds no jerk there", "[model]") {
  Walker w = make_walker();
  const int T = w.m.frames;
  // The generator says "contact" for the whole clip on the left foot, swing phases included.
  for (int t = 0; t < T; ++t) w.labels(0, t) = w.labels(1, t) = 0.95;
  const FootFixResult res = fix_foot_contacts(w.sk, w.m, w.labels);
  const io::FkResult before = io::forward_kinematics(w.sk, w.m), after = io::forward_kinematics(w.sk, res.motion);
  const auto& rc = res.report.contacts[0];
  CHECK(rc.contact_frames == T);
  CHECK(rc.pinned_frames < T * 3 / 4);  // the swinging frames are too fast to pin
  // Over each swing (foot faster than the contact threshold), the fixed left leg's jerk is no more than
  // the raw one's plus the stated margin: no pop where the label is wrong.
  for (int t = 1; t + 3 < T; ++t) {
    if ((before.pos(t, 3) - before.pos(t - 1, 3)).norm() < w.sk.contact_threshold) continue;
    for (int j : {1, 2, 3, 4}) {
      auto jerk = [&](const io::FkResult& f) {
        return (f.pos(t + 3, j) - 3 * f.pos(t + 2, j) + 3 * f.pos(t + 1, j) - f.pos(t, j)).norm();
      };
      INFO("frame " << t << " joint " << j);
      CHECK(jerk(after) <= std::max(jerk(before) * 1.1 + 0.001, max_jerk_of(before, {1, 2, 3, 4})));
    }
  }
  // GANimator's method pins every labelled frame: the same labels make it move the swinging foot.
  FootFixOptions gan;
  gan.method = FootFixMethod::ganimator;
  gan.iterations = 50;
  const FootFixResult g = fix_foot_contacts(w.sk, w.m, w.labels, gan);
  CHECK(g.report.contacts[0].pinned_frames == T);
}

TEST_CASE("foot_fix robust: the final check leaves a failing run raw", "[model]") {
  const Walker w = make_walker();
  FootFixOptions strict;
  strict.pose_margin = 0;  // any pose change fails: every run is left raw
  const FootFixResult res = fix_foot_contacts(w.sk, w.m, w.labels, strict);
  int reverted = 0;
  for (const auto& rc : res.report.contacts) {
    CHECK(rc.runs == 0);
    reverted += rc.reverted_runs;
  }
  CHECK(reverted > 0);
  CHECK(res.report.changed_frames == 0);
  CHECK(res.motion.rotations == w.m.rotations);
  // Nothing labelled: the motion comes back as it is.
  const FootFixResult none = fix_foot_contacts(w.sk, w.m, Eigen::MatrixXd::Zero(4, w.m.frames));
  CHECK(none.motion.rotations == w.m.rotations);
  CHECK(none.report.changed_frames == 0);
  // Bad options are named.
  FootFixOptions bad;
  bad.reach = 1.5;
  CHECK_THROWS_WITH(fix_foot_contacts(w.sk, w.m, w.labels, bad), Catch::Contains("[foot_fix]"));
  bad = FootFixOptions{};
  bad.min_window = 0;
  CHECK_THROWS_AS(fix_foot_contacts(w.sk, w.m, w.labels, bad), sb::Error);
}

TEST_CASE("foot_fix robust: a real clip with a synthetic slide is pinned without a pop", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  const io::Clip clip = io::load_clip(dir + "/ganimator/Xia/normal.bvh");
  const io::Skeleton& sk = clip.skeleton;
  const Eigen::MatrixXd labels = io::contact_labels(sk, clip.motion);
  io::Motion m = clip.motion;
  for (int t = 0; t < m.frames; ++t) m.root_positions[t].x() += 0.003 * t;  // every stance slides 3 mm/frame
  const FootFixResult res = fix_foot_contacts(sk, m, labels);
  double before = 0, after = 0;
  for (const auto& rc : res.report.contacts) {
    INFO(rc.name << ": " << rc.runs << " runs, slide " << rc.slide_before << " -> " << rc.slide_after);
    before += rc.slide_before;
    after += rc.slide_after;
  }
  CHECK(after < 0.5 * before);
  const io::FkResult a = io::forward_kinematics(sk, m), b = io::forward_kinematics(sk, res.motion);
  const double ja = peak_jerk(a, {0, m.frames}), jb = peak_jerk(b, {0, m.frames});
  INFO("whole-body peak jerk raw " << ja << ", fixed " << jb);
  CHECK(jb <= ja * 1.1 + 0.001);
}

namespace {

// The walker with its root 6 mm/frame faster than its legs carry it: every stance foot drifts forward.
Walker make_drifting_walker() {
  Walker w = make_walker();
  for (int t = 0; t < w.m.frames; ++t) w.m.root_positions[t].z() += 0.006 * t;
  return w;
}

// Mean horizontal speed of the contacts over their labelled frames (eval's skating measure).
double labelled_speed(const io::Skeleton& sk, const io::FkResult& fk, const Eigen::MatrixXd& labels) {
  double sum = 0;
  int n = 0;
  for (const SkateSum& s : foot_skating(sk, fk, labels, 1.0)) {
    sum += s.speed_sum;
    n += s.frames;
  }
  return sum / n;
}

}  // namespace

TEST_CASE("foot_fix robust: the root glide cancels a stance drift, smoothly and horizontally", "[model]") {
  const Walker w = make_drifting_walker();
  const int T = w.m.frames;
  const io::FkResult fk = io::forward_kinematics(w.sk, w.m);
  const FootFixOptions opt;
  const RootGlide g = root_glide(w.sk, fk, w.labels, opt);
  REQUIRE(static_cast<int>(g.offset.size()) == T);
  CHECK(g.offset[0] == Eigen::Vector3d::Zero());
  double third = 0;
  for (int t = 0; t < T; ++t) {
    CHECK(g.offset[t].y() == 0);  // the height is never touched
    if (t >= 3)
      third = std::max(third, (g.offset[t] - 3 * g.offset[t - 1] + 3 * g.offset[t - 2] - g.offset[t - 3]).norm());
  }
  // Some foot is planted on every frame of the walk, so the root is slowed by the drift (6 mm/frame plus the
  // legs' own 1 mm/frame) nearly everywhere, by no more than the gate allows.
  CHECK(g.offset[T - 1].z() < -0.005 * (T - 20));
  CHECK(g.speed_change_max < opt.gate * w.sk.contact_threshold);
  INFO("largest third difference of the offsets " << third << " m/frame^3");
  CHECK(third < 1e-3);
  // The glided motion's labelled feet move at a small fraction of their drift.
  io::Motion glided = w.m;
  for (int t = 0; t < T; ++t) glided.root_positions[t] += g.offset[t];
  const double before = labelled_speed(w.sk, fk, w.labels),
               after = labelled_speed(w.sk, io::forward_kinematics(w.sk, glided), w.labels);
  INFO("labelled foot speed " << before << " -> " << after << " m/frame");
  CHECK(after * 4 < before);
  // Nothing labelled: no glide. A foot labelled while faster than the gate is not followed.
  const RootGlide none = root_glide(w.sk, fk, Eigen::MatrixXd::Zero(4, T), opt);
  for (const auto& o : none.offset) CHECK(o == Eigen::Vector3d::Zero());
  FootFixOptions slow_gate;
  slow_gate.gate = 1e-6;
  const RootGlide gated = root_glide(w.sk, fk, w.labels, slow_gate);
  CHECK(gated.shift_max == 0);
  FootFixOptions bad;
  bad.glide_sigma = 0;
  CHECK_THROWS_WITH(root_glide(w.sk, fk, w.labels, bad), Catch::Contains("[foot_fix]"));
}

TEST_CASE("foot_fix robust: with the glide a drifting walk is pinned, poses and heights kept", "[model]") {
  const Walker w = make_drifting_walker();
  const int T = w.m.frames, J = w.sk.num_joints();
  FootFixOptions keep;
  keep.root_glide = false;
  const FootFixResult glided = fix_foot_contacts(w.sk, w.m, w.labels),
                      kept = fix_foot_contacts(w.sk, w.m, w.labels, keep);
  CHECK(glided.report.root_glide);
  CHECK_FALSE(kept.report.root_glide);
  CHECK(kept.motion.root_positions == w.m.root_positions);
  const io::FkResult raw = io::forward_kinematics(w.sk, w.m), a = io::forward_kinematics(w.sk, glided.motion),
                     b = io::forward_kinematics(w.sk, kept.motion);
  const double s_raw = labelled_speed(w.sk, raw, w.labels), s_glide = labelled_speed(w.sk, a, w.labels),
               s_keep = labelled_speed(w.sk, b, w.labels);
  INFO("labelled foot speed raw " << s_raw << ", fixed with glide " << s_glide << ", without " << s_keep);
  CHECK(s_glide * 2 < s_keep);
  CHECK(s_glide * 8 < s_raw);
  // The root only moves horizontally, by the reported shift; spine and head keep their rotations.
  double shift = 0;
  for (int t = 0; t < T; ++t) {
    CHECK(glided.motion.root_positions[t].y() == w.m.root_positions[t].y());
    shift = std::max(shift, (glided.motion.root_positions[t] - w.m.root_positions[t]).norm());
    for (int j : {0, 9, 10}) CHECK(glided.motion.rot(t, j, J) == w.m.rot(t, j, J));
  }
  CHECK(shift == Approx(glided.report.root_shift_max).epsilon(1e-12));
  CHECK(shift > 0.1);
  // Pins hold the foot's horizontal position only: where no IK ran, a contact's height is the raw one.
  // And no pop: the whole body's peak jerk stays within the check's margin of the raw one.
  const double jr = max_jerk_of(raw, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10}),
               jf = max_jerk_of(a, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
  INFO("whole-body peak jerk raw " << jr << ", fixed " << jf);
  CHECK(jf <= jr * 1.1 + 0.001);
}
