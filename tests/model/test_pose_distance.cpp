// Pose distance in body heights (model/eval/pose_distance.h): the rest-pose height, frames that do not change
// when the whole motion is turned about +Y or moved, the distance of a known offset, nearest poses
// against brute force and independent of the thread count.
#include <catch2/catch.hpp>

#include <cmath>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "base/check.h"
#include "io/fk.h"
#include "io/rotations.h"
#include "model/eval/pose_distance.h"

using namespace sb;
using namespace sb::model;

namespace {

io::Skeleton little_body() {
  io::Skeleton sk;
  sk.names = {"Hips", "Leg", "Foot", "Spine", "Head"};
  sk.parents = {-1, 0, 1, 0, 3};
  sk.offsets = {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0.1, -0.45, 0), Eigen::Vector3d(0, -0.45, 0.05),
                Eigen::Vector3d(0, 0.3, 0), Eigen::Vector3d(0, 0.45, 0)};
  sk.orders.assign(5, io::EulerOrder{});
  sk.source_index = {0, 1, 2, 3, 4};
  return sk;
}

io::Motion swinging(const io::Skeleton& sk, int T, double yaw, const Eigen::Vector3d& shift) {
  const int J = sk.num_joints();
  io::Motion m;
  m.frames = T;
  m.rotations.resize(static_cast<size_t>(T) * J);
  m.root_positions.resize(T);
  for (int t = 0; t < T; ++t) {
    m.rot(t, 0, J) = io::axis_rotation(1, yaw + 0.3 * std::sin(0.2 * t));
    m.rot(t, 1, J) = io::axis_rotation(0, 0.5 * std::sin(0.3 * t));
    m.rot(t, 2, J) = io::axis_rotation(0, 0.2 * std::cos(0.3 * t));
    m.rot(t, 3, J) = io::axis_rotation(2, 0.1 * std::sin(0.1 * t));
    m.rot(t, 4, J) = Eigen::Matrix3d::Identity();
    m.root_positions[t] = io::axis_rotation(1, yaw) * Eigen::Vector3d(0.02 * t, 0.9, 0.01 * t) + shift;
  }
  return m;
}

}  // namespace

TEST_CASE("pose distance: body height of the rest pose", "[model][pose]") {
  const io::Skeleton sk = little_body();
  // Head top at 0.75 above the hips, foot 0.9 below.
  CHECK(body_height(sk) == Approx(1.65));
  io::Skeleton flat = sk;  // a body lying along +z: measured by its length
  for (auto& o : flat.offsets) o = Eigen::Vector3d(0, 0.01 * o.y(), o.y());
  CHECK(body_height(flat) == Approx(1.65));
  io::Skeleton bad = sk;
  bad.parents[2] = 3;
  CHECK_THROWS_AS(body_height(bad), sb::Error);
}

TEST_CASE("pose distance: heading-free and root-relative", "[model][pose]") {
  const io::Skeleton sk = little_body();
  const double h = body_height(sk);
  const Eigen::MatrixXd a = pose_frames(io::forward_kinematics(sk, swinging(sk, 40, 0.0, Eigen::Vector3d::Zero())), h);
  const Eigen::MatrixXd b =
      pose_frames(io::forward_kinematics(sk, swinging(sk, 40, 1.3, Eigen::Vector3d(5, 0.2, -3))), h);
  CHECK((a - b).cwiseAbs().maxCoeff() < 1e-12);
  for (int t = 0; t < 40; ++t) CHECK(pose_distance(a, t, b, t) < 1e-12);
  // One joint 3.3 cm off on a 1.65 m body, 5 joints: 0.02 / 5 = 0.004 body heights.
  Eigen::MatrixXd c = a;
  c(3 * 2 + 1, 7) += 0.02;
  CHECK(pose_distance(a, 7, c, 7) == Approx(0.004));
}

TEST_CASE("pose distance: nearest poses against brute force, any thread count", "[model][pose]") {
  const io::Skeleton sk = little_body();
  const double h = body_height(sk);
  const Eigen::MatrixXd a = pose_frames(io::forward_kinematics(sk, swinging(sk, 37, 0.2, Eigen::Vector3d::Zero())), h);
  io::Motion mb = swinging(sk, 53, 0.0, Eigen::Vector3d::Zero());
  for (auto& R : mb.rotations) R = R * io::axis_rotation(2, 0.05);  // a slightly other style
  const Eigen::MatrixXd b = pose_frames(io::forward_kinematics(sk, mb), h);
  const NearestPoses n = nearest_poses(a, b);
  REQUIRE(n.a_to_b.size() == 37);
  REQUIRE(n.b_to_a.size() == 53);
  for (int i = 0; i < 37; ++i) {
    double best = 1e300;
    for (int u = 0; u < 53; ++u) best = std::min(best, pose_distance(a, i, b, u));
    CHECK(n.a_to_b[i] == best);
    CHECK(n.a_to_b[i] > 0);
  }
  for (int u = 0; u < 53; ++u) {
    double best = 1e300;
    for (int i = 0; i < 37; ++i) best = std::min(best, pose_distance(a, i, b, u));
    CHECK(n.b_to_a[u] == best);
  }
#ifdef _OPENMP
  const int prev = omp_get_max_threads();
  omp_set_num_threads(1);
  const NearestPoses one = nearest_poses(a, b);
  omp_set_num_threads(prev);
  CHECK(one.a_to_b == n.a_to_b);
  CHECK(one.b_to_a == n.b_to_a);
#endif
  CHECK_THROWS_AS(nearest_poses(a, b.topRows(6)), sb::Error);
}
