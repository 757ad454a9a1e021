// Feature layout (SPEC §2 "Layout"), the begin position and root integration, export options (units,
// dropped pose), and z-up files. The per-file encode/decode/export round trips are in test_bvh_files.cpp.
#include <catch2/catch.hpp>

#include "io/clip.h"
#include "io/contacts.h"
#include "io/export.h"
#include "io/features.h"
#include "io/fk.h"
#include "support/data.h"

using namespace sb::io;

TEST_CASE("io features: layout of rotation, contact and root blocks", "[io]") {
  SB_REQUIRE_DATA(dir);
  const Clip c = load_clip(dir + "/ganimator/Xia/normal.bvh");
  const Skeleton& sk = c.skeleton;
  const int J = sk.num_joints(), nc = sk.num_contacts(), T = c.motion.frames;
  const Eigen::MatrixXd L = contact_labels(sk, c.motion);
  const Eigen::MatrixXd F = encode_features(sk, c.motion, L);
  REQUIRE(F.rows() == 6 * (31 + 2 + 1));
  const int r = 6 * (J + nc);
  for (int t = 0; t < T; ++t) {
    const Eigen::Matrix3d& R = c.motion.rot(t, 3, J);
    REQUIRE(F(18, t) == R(0, 0));
    REQUIRE(F(23, t) == R(1, 2));
    for (int k = 0; k < nc; ++k) {
      REQUIRE(F(6 * (J + k), t) == L(k, t));
      for (int z = 1; z < 6; ++z) REQUIRE(F(6 * (J + k) + z, t) == 0.0);
    }
    REQUIRE(F(r + 1, t) == c.motion.root_positions[t].y());
    for (int z = 3; z < 6; ++z) REQUIRE(F(r + z, t) == 0.0);
    if (t > 0) REQUIRE(F(r, t) == c.motion.root_positions[t].x() - c.motion.root_positions[t - 1].x());
  }
  CHECK(F(r, 0) == F(r, 1));
  CHECK(F(r + 2, 0) == F(r + 2, 1));
  const Eigen::Vector2d b = begin_position(c.motion);
  CHECK(b.x() == c.motion.root_positions[0].x());
  CHECK(b.y() == c.motion.root_positions[0].z());
  // decoding from another begin shifts the trajectory rigidly
  const DecodedMotion d = decode_features(sk, F, b + Eigen::Vector2d(1, -2), c.motion.frame_time);
  CHECK((d.motion.root_positions[T - 1] - c.motion.root_positions[T - 1] - Eigen::Vector3d(1, 0, -2)).norm() < 1e-9);
  // columns layout decodes to the same motion
  const Eigen::MatrixXd Fc = encode_features(sk, c.motion, L, Rot6d::columns);
  const DecodedMotion dc = decode_features(sk, Fc, b, c.motion.frame_time, Rot6d::columns);
  CHECK((dc.motion.rot(5, 7, J) - c.motion.rot(5, 7, J)).norm() < 1e-12);
}

TEST_CASE("io features: export in metres and dropped poses", "[io]") {
  SB_REQUIRE_DATA(dir);
  const Clip c = load_clip(dir + "/ganimator/Joe/Walk-In-Circle.bvh");
  ExportOptions eo;
  eo.units = ExportUnits::metres;
  eo.rig = ExportRig::kept;
  const BvhData m = export_bvh(c.skeleton, c.rig, c.motion, eo);
  CHECK(m.frame_time == Approx(1.0 / 30));
  CHECK((m.skeleton.joints[1].offset - c.skeleton.offsets[1]).norm() < 1e-12);  // LeftUpLeg, metres
  CHECK(m.frame(0)[1] == Approx(c.motion.root_positions[0].y()));
  eo.rig = ExportRig::full;
  eo.units = ExportUnits::source;
  for (DroppedPose dp : {DroppedPose::mean, DroppedPose::first, DroppedPose::zero}) {
    eo.dropped_pose = dp;
    const BvhData f = export_bvh(c.skeleton, c.rig, c.motion, eo);
    CHECK(f.skeleton.joints.size() == 65);
    const int k = f.skeleton.find("LeftHandIndex2");
    REQUIRE(k >= 0);
    const double* v = f.frame(0) + f.skeleton.joints[k].first_channel;
    if (dp == DroppedPose::zero) CHECK(Eigen::Vector3d(v[0], v[1], v[2]).norm() < 1e-9);
    if (dp == DroppedPose::first) {
      const Eigen::Matrix3d R =
          euler_to_matrix(Eigen::Vector3d(v[0], v[1], v[2]), f.skeleton.joints[k].rotation_order());
      CHECK(rotation_angle_deg(R, c.rig.rest_first[k]) < 1e-6);
    }
    CHECK(f.skeleton.joints[k].raw_name == "mixamorig7:LeftHandIndex2");  // namespaces come back
  }
}

TEST_CASE("io features: a z-up file is turned to +Y up and exported back z-up", "[io]") {
  // root 90 above the floor along z, one leg hanging along -z
  const char* text =
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation "
      "Zrotation\n"
      " JOINT LeftFoot\n {\n  OFFSET 0 0 -90\n  CHANNELS 3 Xrotation Yrotation Zrotation\n  End Site\n  {\n   OFFSET 0 "
      "5 0\n  }\n }\n"
      "}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 0 90 0 0 0 10 0 0\n1 0 90 0 0 0 20 0 0\n";
  const BvhData b = parse_bvh(text, "zup.bvh");
  LoadOptions o;
  o.up_axis = 'z';
  const Clip c = clip_from_bvh(b, o);
  CHECK(c.unit_scale == 0.01);  // h = 90 along the up axis
  CHECK(c.motion.root_positions[0].y() == Approx(0.9));
  const FkResult fk = forward_kinematics(c.skeleton, c.motion);
  CHECK(fk.pos(0, 1).y() == Approx(0.0).margin(1e-12));
  ExportOptions eo;
  const BvhData back = export_bvh(c.skeleton, c.rig, c.motion, eo);
  const auto P0 = bvh_world_positions(b), P1 = bvh_world_positions(back);
  for (size_t i = 0; i < P0.size(); ++i) CHECK((P0[i] - P1[i]).norm() < 1e-5);
}
