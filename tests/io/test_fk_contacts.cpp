// FK against hand-computed positions (two bones), and contact labels on real walks.
#include <catch2/catch.hpp>

#include "io/clip.h"
#include "io/contacts.h"
#include "io/fk.h"
#include "support/data.h"

using namespace sb::io;

TEST_CASE("io fk: two-bone skeleton matches hand-computed positions", "[io]") {
  Skeleton sk;
  sk.names = {"root", "elbow", "hand"};
  sk.parents = {-1, 0, 1};
  sk.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(2, 0, 0)};
  Motion m;
  m.frames = 1;
  const double h = 3.14159265358979323846 / 2;
  // root rotated +90 deg about z (x -> y), elbow +90 deg about z again, root at (0.5, 1, 0)
  m.rotations = {axis_rotation(2, h), axis_rotation(2, h), Eigen::Matrix3d::Identity()};
  m.root_positions = {Eigen::Vector3d(0.5, 1, 0)};
  const FkResult r = forward_kinematics(sk, m);
  // elbow = root + Rz(90) (1,0,0) = (0.5, 2, 0); hand = elbow + Rz(180) (2,0,0) = (-1.5, 2, 0)
  CHECK((r.pos(0, 0) - Eigen::Vector3d(0.5, 1, 0)).norm() < 1e-12);
  CHECK((r.pos(0, 1) - Eigen::Vector3d(0.5, 2, 0)).norm() < 1e-12);
  CHECK((r.pos(0, 2) - Eigen::Vector3d(-1.5, 2, 0)).norm() < 1e-12);
  CHECK((r.globals[2] - axis_rotation(2, 2 * h)).norm() < 1e-12);
  // a rotation about the bone's own axis moves nothing downstream of the offset direction
  m.rotations[1] = axis_rotation(2, h) * axis_rotation(0, 0.7);
  CHECK((forward_kinematics(sk, m).pos(0, 2) - Eigen::Vector3d(-1.5, 2, 0)).norm() < 1e-12);
}

TEST_CASE("io contacts: labels are speed < threshold, frame 0 is 0", "[io]") {
  Skeleton sk;
  sk.names = {"root", "foot"};
  sk.parents = {-1, 0};
  sk.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, -1, 0)};
  sk.contacts = {1};
  sk.contact_threshold = 0.018;
  Motion m;
  m.frames = 4;
  m.rotations.assign(8, Eigen::Matrix3d::Identity());
  m.root_positions = {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0.01, 1, 0), Eigen::Vector3d(0.03, 1, 0),
                      Eigen::Vector3d(0.0479, 1, 0)};
  const Eigen::MatrixXd L = contact_labels(sk, m);
  CHECK(L.rows() == 1);
  CHECK(L(0, 0) == 0.0);
  CHECK(L(0, 1) == 1.0);  // 0.01 m/frame
  CHECK(L(0, 2) == 0.0);  // 0.02
  CHECK(L(0, 3) == 1.0);  // 0.0179
}

namespace {
// Number of switches between "only left" and "only right" phases.
int alternations(const Eigen::RowVectorXd& l, const Eigen::RowVectorXd& r) {
  int last = 0, switches = 0;
  for (int t = 0; t < l.size(); ++t) {
    const int s = (l[t] > 0.5 && r[t] < 0.5) ? 1 : (r[t] > 0.5 && l[t] < 0.5) ? 2 : 0;
    if (s && last && s != last) ++switches;
    if (s) last = s;
  }
  return switches;
}
}  // namespace

TEST_CASE("io contacts: real walks alternate between the feet with plausible fractions", "[io]") {
  SB_REQUIRE_DATA(dir);
  struct W {
    const char* file;
    int left, right;  // contact rows of the two feet (toe rows)
    int min_switches;
  };
  // Xia normal: 3 s straight walk, ~5 steps. Bandai walk: 6.5 s, ~11 steps (Toes_L row 1, Toes_R row 3).
  // Mixamo Walk-In-Circle: 12.5 s (LeftToeBase row 2, RightToeBase row 3).
  for (const W& w : {W{"ganimator/Xia/normal.bvh", 0, 1, 3}, W{"bandai-namco-1/dataset-1_walk_normal_001.bvh", 1, 3, 6},
                     W{"ganimator/Joe/Walk-In-Circle.bvh", 2, 3, 10}}) {
    INFO(w.file);
    const Clip c = load_clip(dir + "/" + w.file);
    const Eigen::MatrixXd L = contact_labels(c.skeleton, c.motion);
    // The frame-by-frame labels equal those of the whole-motion FK, bit for bit.
    CHECK(L == contact_labels(c.skeleton, forward_kinematics(c.skeleton, c.motion)));
    const double fl = L.row(w.left).mean(), fr = L.row(w.right).mean();
    CHECK(fl > 0.3);
    CHECK(fl < 0.75);
    CHECK(fr > 0.3);
    CHECK(fr < 0.75);
    // most frames have at least one foot down in a walk
    int any = 0;
    for (int t = 1; t < L.cols(); ++t) any += (L(w.left, t) > 0.5 || L(w.right, t) > 0.5);
    CHECK(any > 0.8 * (L.cols() - 1));
    CHECK(alternations(L.row(w.left), L.row(w.right)) >= w.min_switches);
  }
}
