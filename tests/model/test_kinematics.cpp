// The differentiable feature decoding and FK (model/net/kinematics.h) against io's double-precision FK on a
// real clip, the 6D decoding in both layouts, and gradchecks of FK and the contact loss.
#include "io/fk.h"
#include "io/rotations.h"
#include "model/net/kinematics.h"
#include "model/train/training_set.h"
#include "support/data.h"
#include "support/gradcheck.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::model;

TEST_CASE("kinematics: joint_positions equals io's FK on a real clip", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = Options::preset("quick");
  auto m = load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh@0:30")}, o, false);
  const auto& sk = m[0].clip.skeleton;
  KinematicSkeleton ks = kinematic_skeleton(sk, DType::F64);
  Tensor f = features_tensor(m[0].features, DType::F64);
  std::vector<double> p = joint_positions(f, ks, m[0].begin.x(), m[0].begin.y()).to_vector();
  io::FkResult ref = io::forward_kinematics(sk, m[0].clip.motion);
  const int J = sk.num_joints();
  double err = 0;
  for (int t = 0; t < ref.frames; ++t)
    for (int j = 0; j < J; ++j)
      for (int a = 0; a < 3; ++a) err = std::max(err, std::abs(p[(t * J + j) * 3 + a] - ref.pos(t, j)[a]));
  CHECK(err < 1e-9);
}

TEST_CASE("kinematics: rotation_from_6d decodes both layouts", "[model]") {
  Eigen::Matrix3d R = io::euler_to_matrix({30, -50, 70}, io::EulerOrder::parse("zyx"));
  for (auto layout : {io::Rot6d::rows, io::Rot6d::columns}) {
    auto r6 = io::matrix_to_6d(R, layout);
    Tensor t = from_vector(std::vector<double>(r6.data(), r6.data() + 6), {6}, DType::F64);
    auto v = rotation_from_6d(t, layout == io::Rot6d::rows).to_vector();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) CHECK(std::abs(v[i * 3 + j] - R(i, j)) < 1e-12);
  }
}

TEST_CASE("kinematics: gradchecks of FK and the contact loss (both forms)", "[gradcheck]") {
  // 3 joints in a chain, one contact on the last joint: E = 5, C = 30.
  KinematicSkeleton ks;
  ks.parents = {-1, 0, 1};
  ks.contacts = {2};
  ks.offsets = from_vector({0, 0, 0, 0, -0.4, 0, 0.1, -0.4, 0.05}, {3, 3}, DType::F64);
  Tensor f = test::random_tensor({30, 6}, 3);
  test::check_gradients([&](auto& v) { return joint_positions(v[0], ks, 0.2, -0.1); }, {f}, {1e-6, 1e-5, 1e-8, 4});
  for (bool paper : {false, true})
    test::check_gradients([&](auto& v) { return contact_loss(v[0], ks, 0.2, -0.1, paper); }, {f},
                          {1e-6, 1e-5, 1e-8, 4});
}
