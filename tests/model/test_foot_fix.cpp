// GANimator's foot-contact fix (model/infer/foot_fix.h, SPEC §9, `foot_fix = ganimator`): the step-2 blend weights
// on a hand-made contact pattern (left-only, right-only, both, none) written out from the SPEC's formulas; the
// engine-op FK against io's FK; the IK's hand-written gradient against autograd through the engine ops; a synthetic
// leg whose foot slides during labelled contact (the slide must drop >= 10x, frames far from contacts must barely
// move); a real clip with a synthetic slide ([slow]).
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <vector>

#include "base/check.h"
#include "engine/autograd.h"
#include "engine/ops.h"
#include "io/clip.h"
#include "io/contacts.h"
#include "io/fk.h"
#include "io/rotations.h"
#include "model/infer/foot_fix.h"
#include "tests/support/data.h"

using namespace sb;
using namespace sb::model;

namespace {

double alpha(double u) { return 2 * u * u * u - 3 * u * u + 1; }

std::vector<bool> mask_from(const std::vector<int>& on, int T) {
  std::vector<bool> m(T, false);
  for (int t : on) m[t] = true;
  return m;
}

// A leg: root -> hip -> knee -> ankle -> toe, the ankle and the toe being the contacts (as bandai21's
// Foot/Toes). The root walks along +x at 5 mm/frame all the time, the leg keeps one pose during the two
// labelled contact runs (so the foot slides 8 cm along each) and swings between them.
struct Leg {
  io::Skeleton sk;
  io::Motion m;
  Eigen::MatrixXd contacts;
  std::vector<bool> in_contact;
};

Leg make_leg() {
  Leg g;
  g.sk.family = "custom";
  g.sk.names = {"Hips", "UpLeg", "Leg", "Foot", "Toe"};
  g.sk.parents = {-1, 0, 1, 2, 3};
  g.sk.offsets = {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0, -0.45, 0),
                  Eigen::Vector3d(0, -0.45, 0), Eigen::Vector3d(0, -0.05, 0.1)};
  g.sk.orders.assign(5, io::EulerOrder{});
  g.sk.source_index = {0, 1, 2, 3, 4};
  g.sk.contacts = {3, 4};
  const int T = 60, J = 5;
  g.m.frames = T;
  g.m.rotations.resize(T * J);
  g.m.root_positions.resize(T);
  g.in_contact = std::vector<bool>(T, false);
  for (int t = 10; t <= 25; ++t) g.in_contact[t] = true;
  for (int t = 40; t <= 55; ++t) g.in_contact[t] = true;
  for (int t = 0; t < T; ++t) {
    g.m.root_positions[t] = Eigen::Vector3d(-0.15 + 0.005 * t, 0.95, 0.02);
    // Swing phase: a smooth bump in the hip and knee angles that vanishes on the contact runs.
    double swing = 0;
    if (t > 25 && t < 40) swing = std::sin(M_PI * (t - 25) / 15.0);
    if (t < 10) swing = std::sin(M_PI * (10 - t) / 20.0);
    if (t > 55) swing = std::sin(M_PI * (t - 55) / 20.0);
    g.m.rot(t, 0, J) = io::axis_rotation(1, 0.05 * std::sin(0.1 * t));
    g.m.rot(t, 1, J) = io::axis_rotation(0, -0.5 * swing) * io::axis_rotation(2, 0.03);
    g.m.rot(t, 2, J) = io::axis_rotation(0, 0.7 * swing + 0.05);
    g.m.rot(t, 3, J) = io::axis_rotation(0, -0.2 * swing);
    g.m.rot(t, 4, J) = Eigen::Matrix3d::Identity();
  }
  g.contacts = Eigen::MatrixXd::Zero(2, T);
  // Soft labels as the generator emits them: > 0.5 is contact.
  for (int t = 0; t < T; ++t) g.contacts(0, t) = g.contacts(1, t) = g.in_contact[t] ? 0.9 : 0.1;
  return g;
}

// GANimator's method (the robust one, the default, is tests/model/test_foot_fix_robust.cpp).
FootFixOptions ganimator() {
  FootFixOptions o;
  o.method = FootFixMethod::ganimator;
  return o;
}

double max_orthonormality_error(const io::Motion& m) {
  double e = 0;
  for (const auto& R : m.rotations) {
    e = std::max(e, (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff());
    e = std::max(e, std::abs(R.determinant() - 1));
  }
  return e;
}

bool all_finite(const io::Motion& m) {
  for (const auto& R : m.rotations)
    if (!R.allFinite()) return false;
  for (const auto& p : m.root_positions)
    if (!p.allFinite()) return false;
  return true;
}

}  // namespace

TEST_CASE("foot_fix: alpha and contact runs", "[model]") {
  CHECK(blend_alpha(0) == 1.0);
  CHECK(blend_alpha(1) == 0.0);
  CHECK(blend_alpha(0.5) == Approx(0.5));
  CHECK(blend_alpha(1.0 / 3) == Approx(20.0 / 27));
  const auto runs = contact_runs(mask_from({0, 1, 4, 7, 8, 9}, 10));
  REQUIRE(runs.size() == 3);
  CHECK(runs[0] == std::make_pair(0, 1));
  CHECK(runs[1] == std::make_pair(4, 4));
  CHECK(runs[2] == std::make_pair(7, 9));
  CHECK(contact_runs(std::vector<bool>(5, false)).empty());
}

TEST_CASE("foot_fix: step-2 blend weights on a hand-made pattern", "[model]") {
  // Contacts at 3..5 and 12..13 of 20 frames, L = 5.
  const int T = 20, L = 5;
  const std::vector<bool> c = mask_from({3, 4, 5, 12, 13}, T);
  const auto w = blend_weights(c, L);
  REQUIRE(w.size() == static_cast<size_t>(T));
  for (int s = 0; s < T; ++s) CHECK(w[s].self + w[s].left + w[s].right == Approx(1.0));

  // Contact frames: the pin itself.
  for (int s : {3, 4, 5, 12, 13}) {
    CHECK(w[s].self == 0.0);
    CHECK(w[s].left == 1.0);
    CHECK(w[s].l == s);
  }
  // Right-only: frame 0 (next contact 3), frames 1, 2, and 11 (12; its left contact 5 is 6 frames away).
  for (int s : {0, 1, 2, 11}) {
    const int r = s <= 2 ? 3 : 12;
    CHECK(w[s].l == -1);
    CHECK(w[s].r == r);
    const double ar = alpha((r - s + 1) / double(L + 1));
    CHECK(w[s].right == Approx(ar));
    CHECK(w[s].self == Approx(1 - ar));
  }
  // Left-only: frame 6 (5 is 1 away, 12 is 6 away) and 14..18 (13 is 1..5 away); 18 gets alpha(1) = 0.
  for (int s : {6, 14, 15, 18}) {
    const int l = s == 6 ? 5 : 13;
    CHECK(w[s].l == l);
    CHECK(w[s].r == -1);
    const double al = alpha((s - l + 1) / double(L + 1));
    CHECK(w[s].left == Approx(al));
    CHECK(w[s].self == Approx(1 - al));
  }
  CHECK(w[18].left == Approx(0.0).margin(1e-15));
  // Neither: frame 19 (6 frames from 13).
  CHECK(w[19].l == -1);
  CHECK(w[19].r == -1);
  CHECK(w[19].self == 1.0);
  // Both: frames 7..10 (left 5, right 12): (1 - a_b) right-only + a_b left-only.
  for (int s = 7; s <= 10; ++s) {
    CHECK(w[s].l == 5);
    CHECK(w[s].r == 12);
    const double al = alpha((s - 5 + 1) / double(L + 1)), ar = alpha((12 - s + 1) / double(L + 1));
    const double ab = alpha((s - 5 + 1) / double(12 - 5 + 1));
    CHECK(w[s].left == Approx(ab * al));
    CHECK(w[s].right == Approx((1 - ab) * ar));
    CHECK(w[s].self == Approx(ab * (1 - al) + (1 - ab) * (1 - ar)));
  }

  // The targets on a track p_t = (t, t^2, -t): runs pinned to their means, frame 8 written out.
  Eigen::MatrixXd p(T, 3);
  for (int t = 0; t < T; ++t) p.row(t) << t, t * t, -t;
  const Eigen::MatrixXd q = contact_targets(p, c, L);
  const Eigen::RowVector3d pin1(4, (9 + 16 + 25) / 3.0, -4), pin2(12.5, (144 + 169) / 2.0, -12.5);
  for (int s : {3, 4, 5}) CHECK((q.row(s) - pin1).norm() == Approx(0).margin(1e-12));
  for (int s : {12, 13}) CHECK((q.row(s) - pin2).norm() == Approx(0).margin(1e-12));
  {
    const double al = alpha(4 / 6.0), ar = alpha(5 / 6.0), ab = alpha(4 / 8.0);
    const Eigen::RowVector3d left = (1 - al) * p.row(8) + al * pin1, right = (1 - ar) * p.row(8) + ar * pin2;
    const Eigen::RowVector3d want = (1 - ab) * right + ab * left;
    CHECK((q.row(8) - want).norm() == Approx(0).margin(1e-12));
  }
  CHECK((q.row(19) - p.row(19)).norm() == 0.0);
  // L = 0: no blending, only the pins.
  const Eigen::MatrixXd q0 = contact_targets(p, c, 0);
  for (int s : {0, 2, 6, 8, 11, 14, 19}) CHECK((q0.row(s) - p.row(s)).norm() == 0.0);
  CHECK_THROWS_AS(blend_weights(c, -1), sb::Error);
}

TEST_CASE("foot_fix: differentiable FK matches io's FK", "[model]") {
  const Leg g = make_leg();
  const int T = g.m.frames, J = g.sk.num_joints();
  std::vector<std::vector<double>> r6v(J);
  std::vector<double> rootv, offv;
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j) {
      const auto r = io::matrix_to_6d(g.m.rot(t, j, J));
      for (int k = 0; k < 6; ++k) r6v[j].push_back(r[k]);
    }
    for (int k = 0; k < 3; ++k) rootv.push_back(g.m.root_positions[t][k]);
  }
  for (int j = 0; j < J; ++j)
    for (int k = 0; k < 3; ++k) offv.push_back(g.sk.offsets[j][k]);
  std::vector<Tensor> r6;
  for (int j = 0; j < J; ++j) r6.push_back(from_vector(r6v[j], {T, 6}, DType::F64));
  const Tensor pos =
      fk_from_6d(r6, from_vector(rootv, {T, 3}, DType::F64), g.sk.parents, from_vector(offv, {J, 3}, DType::F64));
  REQUIRE(pos.shape() == Shape({J, T, 3}));
  const std::vector<double> pv = pos.to_vector();
  const io::FkResult fk = io::forward_kinematics(g.sk, g.m);
  double err = 0;
  for (int t = 0; t < T; ++t)
    for (int j = 0; j < J; ++j)
      for (int k = 0; k < 3; ++k) err = std::max(err, std::abs(pv[(j * T + t) * 3 + k] - fk.pos(t, j)[k]));
  CHECK(err < 1e-12);
  r6.pop_back();
  CHECK_THROWS_AS(
      fk_from_6d(r6, from_vector(rootv, {T, 3}, DType::F64), g.sk.parents, from_vector(offv, {J, 3}, DType::F64)),
      sb::Error);
}

namespace {

// An IK problem on the synthetic leg: parameters off the rotation manifold, as they are after a few Adam
// steps, and targets away from the FK.
struct IkSetup {
  IkProblem p;
  std::vector<double> r6, d;
};
IkSetup ik_setup(const Leg& g, int T) {
  const int J = g.sk.num_joints();
  IkSetup s;
  IkProblem& p = s.p;
  p.frames = T;
  p.parents = g.sk.parents;
  p.offsets = g.sk.offsets;
  p.offsets[0].setZero();
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j) {
      const auto r = io::matrix_to_6d(g.m.rot(t + 8, j, J));
      for (int k = 0; k < 6; ++k) {
        p.r6_init.push_back(r[k]);
        s.r6.push_back(r[k] * (1 + 0.2 * std::sin(1.3 * t + 0.7 * j + k)) + 0.05 * std::cos(0.9 * t + k));
      }
      for (int k = 0; k < 3; ++k) p.targets.push_back(0.3 * std::sin(0.5 * t + j + k) + (k == 1 ? 0.5 : 0.0));
    }
    for (int k = 0; k < 3; ++k) {
      p.quirk.push_back(g.m.root_positions[t + 8][k]);
      s.d.push_back((t == 0 ? g.m.root_positions[8][k] : 0.005 * (k + 1)) + 0.01 * std::sin(t + 2.0 * k));
    }
  }
  return s;
}

// The hand-written adjoint against autograd through the engine ops, to 1e-10 of the largest gradient:
// over all entries, and separately over `focus` (entries of r6 that would drown in the others' scale).
void check_ik_gradient(const IkSetup& s, const std::vector<size_t>& focus = {}) {
  const int T = s.p.frames, J = static_cast<int>(s.p.parents.size());
  std::vector<double> g_r6(s.r6.size()), g_d(s.d.size());
  const double loss = ik_loss_and_gradient(s.p, s.r6.data(), s.d.data(), g_r6.data(), g_d.data());
  Tensor tr6 = from_vector(s.r6, {T, J, 6}, DType::F64), td = from_vector(s.d, {T, 3}, DType::F64);
  tr6.set_requires_grad(true);
  td.set_requires_grad(true);
  const Tensor l = ik_loss_autograd(s.p, tr6, td);
  const std::vector<Tensor> gr = sb::grad({l}, {tr6, td});
  CHECK(loss == Approx(l.item()).epsilon(1e-12));
  const std::vector<double> ar6 = gr[0].to_vector(), ad = gr[1].to_vector();
  auto compare = [](const std::vector<double>& a, const std::vector<double>& b, const std::vector<size_t>& at) {
    double scale = 0, err = 0;
    for (size_t i : at) scale = std::max(scale, std::abs(a[i])), err = std::max(err, std::abs(a[i] - b[i]));
    INFO("largest gradient " << scale << ", largest difference " << err);
    CHECK(scale > 1e-4);
    CHECK(err < 1e-10 * scale);
  };
  std::vector<size_t> all_r6(ar6.size()), all_d(ad.size());
  for (size_t i = 0; i < all_r6.size(); ++i) all_r6[i] = i;
  for (size_t i = 0; i < all_d.size(); ++i) all_d[i] = i;
  compare(ar6, g_r6, all_r6);
  compare(ad, g_d, all_d);
  if (!focus.empty()) compare(ar6, g_r6, focus);
}

}  // namespace

TEST_CASE("foot_fix: the IK's hand-written gradient matches autograd", "[model]") {
  check_ik_gradient(ik_setup(make_leg(), 12));
}

TEST_CASE("foot_fix: the IK gradient where a first 6D column is near zero (the clamped normalize)", "[model]") {
  // |a| <= 1e-8 takes normalize's clamped branch x = a / 1e-8 (linear, gradient g / 1e-8); a random
  // parameter never gets there, so the branch is forced on joint 2 in every frame.
  const Leg g = make_leg();
  IkSetup s = ik_setup(g, 6);
  const int J = g.sk.num_joints(), j = 2;
  REQUIRE(J > j);
  std::vector<size_t> focus;
  for (int t = 0; t < s.p.frames; ++t)
    for (int k = 0; k < 3; ++k) {
      const size_t i = (static_cast<size_t>(t) * J + j) * 6 + k;
      s.r6[i] = 1e-9 * (k + 1) * (t % 2 ? 1 : -1);  // |a| = 3.7e-9
      focus.push_back(i);
    }
  check_ik_gradient(s, focus);
}

TEST_CASE("foot_fix: a sliding synthetic foot gets pinned", "[model]") {
  const Leg g = make_leg();
  const int T = g.m.frames, J = g.sk.num_joints();
  const FootFixResult res = fix_foot_contacts(g.sk, g.m, g.contacts, ganimator());

  REQUIRE(res.report.contacts.size() == 2);
  CHECK(res.report.iterations == 500);
  CHECK(res.report.loss_last < res.report.loss_first);
  for (const auto& rc : res.report.contacts) {
    CHECK(rc.runs == 2);
    CHECK(rc.contact_frames == 32);
    // 15 steps of 5 mm, the mean in the middle: 3.75 cm either way (the root's yaw adds a little).
    CHECK(rc.slide_before == Approx(0.0375).epsilon(0.1));
    CHECK(rc.step_before == Approx(0.005).epsilon(0.1));
    INFO(rc.name << ": slide " << rc.slide_before << " -> " << rc.slide_after << " m, step " << rc.step_before << " -> "
                 << rc.step_after);
    CHECK(rc.slide_after * 10 <= rc.slide_before);
    CHECK(rc.step_after * 10 <= rc.step_before);
  }
  CHECK(res.motion.frames == T);
  CHECK(res.motion.frame_time == g.m.frame_time);
  CHECK(all_finite(res.motion));
  CHECK(max_orthonormality_error(res.motion) < 1e-12);

  // Frames more than L from any contact frame keep their joints within a couple of millimetres — except
  // the first and last frames, which the reference's quirk moves: its regulariser pulls each root
  // difference d_t towards the absolute p_t, and only the clip's ends are free to give way (the last
  // root rises by about 1% of its height).
  const io::FkResult before = io::forward_kinematics(g.sk, g.m), after = io::forward_kinematics(g.sk, res.motion);
  double far_move = 0;
  for (int t : {2, 3, 4, 31, 32, 33, 34})
    for (int j = 0; j < J; ++j) far_move = std::max(far_move, (after.pos(t, j) - before.pos(t, j)).norm());
  INFO("largest move of a joint far from contacts: " << far_move << " m");
  CHECK(far_move < 0.002);
  const double rise = res.motion.root_positions[T - 1].y() - g.m.root_positions[T - 1].y();
  INFO("last root rise " << rise << " m");
  CHECK(rise > 0.005 * 0.95);
  CHECK(rise < 0.03 * 0.95);

  // In metres (unit = 1) the same loss weights and learning rate hold the motion much more stiffly: the
  // slide still drops, but far less (see FootFixOptions::unit).
  FootFixOptions metres = ganimator();
  metres.unit = 1.0;
  const FootFixResult res_m = fix_foot_contacts(g.sk, g.m, g.contacts, metres);
  for (size_t c = 0; c < 2; ++c) {
    CHECK(res_m.report.contacts[c].slide_after < res_m.report.contacts[c].slide_before);
    CHECK(res_m.report.contacts[c].slide_after > res.report.contacts[c].slide_after);
  }

  // Unchanged inputs when nothing is in contact, and bad input.
  const FootFixResult none = fix_foot_contacts(g.sk, g.m, Eigen::MatrixXd::Zero(2, T), ganimator());
  CHECK(none.report.iterations == 0);
  CHECK(none.motion.rotations == g.m.rotations);
  CHECK_THROWS_AS(fix_foot_contacts(g.sk, g.m, Eigen::MatrixXd::Zero(2, T - 1)), sb::Error);
  FootFixOptions bad = ganimator();
  bad.iterations = -1;
  CHECK_THROWS_AS(fix_foot_contacts(g.sk, g.m, g.contacts, bad), sb::Error);
  bad = ganimator();
  bad.unit = 0;
  CHECK_THROWS_AS(fix_foot_contacts(g.sk, g.m, g.contacts, bad), sb::Error);
  Eigen::MatrixXd nan_contacts = g.contacts;
  nan_contacts(1, 7) = std::nan("");
  CHECK_THROWS_AS(fix_foot_contacts(g.sk, g.m, nan_contacts), sb::Error);
}

TEST_CASE("foot_fix: a real clip with a synthetic slide", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  const io::Clip clip = io::load_clip(dir + "/ganimator/Xia/normal.bvh");
  const io::Skeleton& sk = clip.skeleton;
  REQUIRE(sk.num_contacts() > 0);
  // Labels from the clip as it is; then the root drifts 4 mm/frame along x, so every contact slides.
  const Eigen::MatrixXd labels = io::contact_labels(sk, clip.motion);
  io::Motion m = clip.motion;
  for (int t = 0; t < m.frames; ++t) m.root_positions[t].x() += 0.004 * t;

  const FootFixOptions opt = ganimator();  // the defaults: 500 steps
  const auto t0 = std::chrono::steady_clock::now();
  const FootFixResult res = fix_foot_contacts(sk, m, labels, opt);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WARN("foot fix on " << m.frames << " frames x " << sk.num_joints() << " joints, " << opt.iterations
                      << " IK steps: " << secs << " s");
  CHECK(all_finite(res.motion));
  CHECK(max_orthonormality_error(res.motion) < 1e-10);
  CHECK(res.report.loss_last < res.report.loss_first);
  int pinned = 0;
  double before = 0, after = 0;
  for (const auto& rc : res.report.contacts) {
    before += rc.slide_before;
    after += rc.slide_after;
    INFO(rc.name << ": " << rc.runs << " runs, " << rc.contact_frames << " frames, slide " << rc.slide_before << " -> "
                 << rc.slide_after << " m");
    CHECK(std::isfinite(rc.slide_after));
    CHECK(rc.slide_after <= rc.slide_before + 1e-9);
    pinned += rc.runs;
  }
  CHECK(pinned > 0);
  // Only the contact joints (ToeBase) get new targets, the ankles keep theirs: the method leaves part
  // of a 4 mm/frame slide (measured: about 2.5x less), but must remove a good share of it.
  CHECK(after < 0.7 * before);
}
