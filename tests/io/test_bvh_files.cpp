// Every shared BVH file (../shared/data/bvh): loads with the family, kept joints, unit scale and output
// frame count worked out from SPEC §2 and the file's header (see the table's comments), round-trips
// through the writer, and goes to features and back to a BVH with the same world positions.
#include <catch2/catch.hpp>
#include <map>

#include "io/bvh.h"
#include "io/clip.h"
#include "io/contacts.h"
#include "io/export.h"
#include "io/features.h"
#include "io/fk.h"
#include "support/data.h"

using namespace sb::io;

namespace {

struct Expect {
  const char* path;
  const char* family;
  int kept, contacts;
  double scale;
  int frames;  // at the effective rate (fps_mode = auto)
};

// How each value follows from the SPEC (auto fps: ceil(N/n) for n = round(1/(30 ft)) when within 0.01):
// - Mixamo (mixamo24, 0.01: hip heights 0.9-1.9 m are plausible); 60 fps -> every 2nd frame.
// - Xia / DME CMU 31-joint files have LeftHandIndex1: cmu31 (31 exact matches beat cmu25's 25); 120 fps -> /4.
// - cgspeed 01_01 names its index tips LFingers/RFingers: cmu31 is incomplete, cmu25 complete -> 25 joints.
// - Bandai: joint_Root is static with one child and is collapsed; bandai21 keeps the other 21 joints.
// - Truebones elephant (40 joints, 6 Foot/Toe/Hand names) and crab (56, six *_05/10/15_end tips): scale 1;
//   the crab's hip height is 0.28 m < 0.3 m, so the height rule decides (h <= 5 -> x1, the same) with a warning.
// - 131_01 (3dsMax CMU names) and 08_01 (DAZ names) match no template: generic; constant leaves dropped
//   repeatedly (131_01: LFingers, lhand, RFingers, rhand -> 27; 08_01: both eyes and 2 x 10 finger joints -> 21);
//   contacts by name (131_01: Left/Right Ankle and Toe; 08_01: rFoot, lFoot); units by h: 131_01 h ~ 14.9
//   -> CMU unit 0.056444, 08_01 h ~ 71 -> 0.01.
// - Boxing_Toes (lenient: 3069 frames, 100 fps): generic, all 21 joints move, h ~ 86 -> 0.01; 100 fps is
//   not a multiple of 30: t_m = m/30 for m <= floor(3068 * 0.01 * 30) = 920 -> 921 frames.
const Expect kFiles[] = {
    {"ganimator/Crabnew/Crab-dance-long.bvh", "crab56", 56, 6, 1.0, 384},
    {"ganimator/Elephant/idle1.bvh", "elephant40", 40, 6, 1.0, 201},
    {"ganimator/Joe/Salsa-Dancing-6.bvh", "mixamo24", 24, 4, 0.01, 648},
    {"ganimator/Malcolm/Gangnam-Style.bvh", "mixamo24", 24, 4, 0.01, 371},
    {"ganimator/Joe/Walk-In-Circle.bvh", "mixamo24", 24, 4, 0.01, 377},
    {"ganimator/Xia/normal.bvh", "cmu31", 31, 2, 0.056444, 90},
    {"ganimator/Xia/proud.bvh", "cmu31", 31, 2, 0.056444, 82},
    {"deep-motion-editing/xia_test/angry_13_000.bvh", "cmu31", 31, 2, 0.056444, 35},
    {"deep-motion-editing/xia_test/old_13_000.bvh", "cmu31", 31, 2, 0.056444, 48},
    {"deep-motion-editing/xia_test/strutting_01_000.bvh", "cmu31", 31, 2, 0.056444, 75},
    {"deep-motion-editing/blender_rendering/example.bvh", "cmu31", 31, 2, 0.056444, 70},
    {"bandai-namco-1/dataset-1_walk_normal_001.bvh", "bandai21", 21, 4, 0.01, 195},
    {"bandai-namco-1/dataset-1_walk_proud_001.bvh", "bandai21", 21, 4, 0.01, 331},
    {"bandai-namco-1/dataset-1_walk_tired_001.bvh", "bandai21", 21, 4, 0.01, 247},
    {"bandai-namco-1/dataset-1_run_happy_001.bvh", "bandai21", 21, 4, 0.01, 140},
    {"bandai-namco-1/dataset-1_dance-short_normal_001.bvh", "bandai21", 21, 4, 0.01, 1901},
    {"cmu-cgspeed-assimp/BVH/01_01.bvh", "cmu25", 25, 2, 0.056444, 688},
    {"bvh11/resources/131_01.bvh", "generic", 27, 4, 0.056444, 249},
    {"ganimator-pr17/Eight/08_01_trimmed.bvh", "generic", 21, 2, 0.01, 67},
    {"ganimator-pr17/Walking/walking.bvh", "mixamo24", 24, 4, 0.01, 31},
    {"_malformed/Boxing_Toes.bvh", "generic", 21, 4, 0.01, 921},
};

bool is_malformed(const Expect& e) { return std::string(e.path).rfind("_malformed/", 0) == 0; }

LoadOptions options_for(const Expect& e) {
  LoadOptions o;
  o.read.strict = !is_malformed(e);
  return o;
}

// Largest distance of a joint from the root in frame 0: "the skeleton's scale" for tolerances.
double extent(const BvhData& b) {
  const auto P = bvh_world_positions(b);
  const size_t J = b.skeleton.joints.size();
  double e = 0;
  for (size_t j = 0; j < J; ++j) e = std::max(e, (P[j] - P[0]).norm());
  return e;
}

}  // namespace

TEST_CASE("bvh files: every shared file loads with the expected family, joints, scale and frames", "[io]") {
  SB_REQUIRE_DATA(dir);
  for (const Expect& e : kFiles) {
    INFO(e.path);
    const Clip c = load_clip(dir + "/" + e.path, options_for(e));
    CHECK(c.skeleton.family == e.family);
    CHECK(c.skeleton.num_joints() == e.kept);
    CHECK(c.skeleton.num_contacts() == e.contacts);
    CHECK(c.unit_scale == Approx(e.scale).epsilon(1e-12));
    CHECK(c.motion.frames == e.frames);
    CHECK(c.motion.frame_time == Approx(1.0 / 30.0).epsilon(1e-12));
    CHECK(c.hip_height_m > 0.2);
    CHECK(c.hip_height_m < 2.0);
    for (int j = 1; j < c.skeleton.num_joints(); ++j) REQUIRE(c.skeleton.parents[j] < j);
  }
}

TEST_CASE("bvh files: the malformed file fails with both frame counts and loads leniently", "[io]") {
  SB_REQUIRE_DATA(dir);
  const std::string p = dir + "/_malformed/Boxing_Toes.bvh";
  CHECK_THROWS_WITH(read_bvh(p), Catch::Contains("Frames: says 3069 but 3070 data lines follow") &&
                                     Catch::Contains("Boxing_Toes.bvh:") && Catch::StartsWith("[bvh]"));
  BvhReadOptions lenient;
  lenient.strict = false;
  const BvhData b = read_bvh(p, lenient);
  CHECK(b.frames == 3069);
  CHECK(b.header_frames == 3069);
  REQUIRE(b.warnings.size() == 1);
  CHECK_THAT(b.warnings[0], Catch::Contains("3069") && Catch::Contains("3070"));
}

TEST_CASE("bvh files: read -> write -> read keeps the skeleton and world positions (1e-5 of its size)", "[io]") {
  SB_REQUIRE_DATA(dir);
  for (const Expect& e : kFiles) {
    INFO(e.path);
    const BvhData a = read_bvh(dir + "/" + e.path, options_for(e).read);
    const BvhData b = parse_bvh(format_bvh(a), "roundtrip.bvh");
    REQUIRE(b.skeleton.joints.size() == a.skeleton.joints.size());
    REQUIRE(b.skeleton.num_channels == a.skeleton.num_channels);
    REQUIRE(b.frames == a.frames);
    CHECK(b.frame_time == Approx(a.frame_time).epsilon(1e-6));
    for (size_t j = 0; j < a.skeleton.joints.size(); ++j) {
      const auto &ja = a.skeleton.joints[j], &jb = b.skeleton.joints[j];
      REQUIRE(ja.raw_name == jb.raw_name);
      REQUIRE(ja.parent == jb.parent);
      REQUIRE(ja.channels == jb.channels);
      REQUIRE((ja.offset - jb.offset).lpNorm<Eigen::Infinity>() <= 1e-6);
      REQUIRE(ja.end_sites.size() == jb.end_sites.size());
      for (size_t k = 0; k < ja.end_sites.size(); ++k) REQUIRE((ja.end_sites[k] - jb.end_sites[k]).norm() <= 1e-6);
    }
    const double tol = 1e-5 * extent(a);
    const auto Pa = bvh_world_positions(a), Pb = bvh_world_positions(b);
    double worst = 0;
    for (size_t i = 0; i < Pa.size(); ++i) worst = std::max(worst, (Pa[i] - Pb[i]).norm());
    CHECK(worst <= tol);
  }
}

TEST_CASE("bvh files: features -> motion -> BVH (kept and full rigs) reproduce the clip's world positions", "[io]") {
  SB_REQUIRE_DATA(dir);
  for (const Expect& e : kFiles) {
    INFO(e.path);
    const LoadOptions opt = options_for(e);
    const BvhData src = read_bvh(dir + "/" + e.path, opt.read);
    const Clip c = clip_from_bvh(src, opt);
    const Skeleton& sk = c.skeleton;
    const int J = sk.num_joints(), T = c.motion.frames;
    const Eigen::MatrixXd L = contact_labels(sk, c.motion);
    const Eigen::MatrixXd F = encode_features(sk, c.motion, L);
    REQUIRE(F.rows() == 6 * (J + sk.num_contacts() + 1));
    REQUIRE(F.cols() == T);
    REQUIRE(F.allFinite());
    const DecodedMotion d = decode_features(sk, F, begin_position(c.motion), c.motion.frame_time);
    double rot_err = 0, root_err = 0;
    for (int t = 0; t < T; ++t) {
      root_err = std::max(root_err, (d.motion.root_positions[t] - c.motion.root_positions[t]).norm());
      for (int j = 0; j < J; ++j) rot_err = std::max(rot_err, (d.motion.rot(t, j, J) - c.motion.rot(t, j, J)).norm());
    }
    CHECK(rot_err < 1e-12);
    CHECK(root_err < 1e-9);
    CHECK((d.contacts - L).norm() == 0.0);

    const FkResult fk = forward_kinematics(sk, c.motion);
    const double tol = 1e-5 * extent(src) * c.unit_scale;
    for (ExportRig rig : {ExportRig::kept, ExportRig::full}) {
      INFO((rig == ExportRig::kept ? "kept rig" : "full rig"));
      ExportOptions eo;
      eo.rig = rig;
      const BvhData out = parse_bvh(format_bvh(export_bvh(sk, c.rig, d.motion, eo)), "exported.bvh");
      CHECK(out.frames == T);
      CHECK(out.skeleton.joints.size() ==
            (rig == ExportRig::kept ? static_cast<size_t>(J) : src.skeleton.joints.size()));
      const auto P = bvh_world_positions(out);
      const size_t NJ = out.skeleton.joints.size();
      double worst = 0;
      for (int j = 0; j < J; ++j) {
        const int k = out.skeleton.find(sk.names[j]);
        REQUIRE(k >= 0);
        for (int t = 0; t < T; ++t) worst = std::max(worst, (P[t * NJ + k] * c.unit_scale - fk.pos(t, j)).norm());
      }
      CHECK(worst <= tol);
      // The exported file reads back as the same skeleton family and joints.
      const Clip back = clip_from_bvh(out, LoadOptions{});
      CHECK(back.skeleton.family == sk.family);
      CHECK(back.skeleton.num_joints() == J);
      CHECK(back.unit_scale == Approx(c.unit_scale));
    }
  }
}

TEST_CASE("bvh files: full rig puts dropped constant joints back where the source had them", "[io]") {
  SB_REQUIRE_DATA(dir);
  // Generic skeletons drop only constant leaves, so the full export must reproduce every source joint.
  for (const char* f : {"bvh11/resources/131_01.bvh", "ganimator-pr17/Eight/08_01_trimmed.bvh"}) {
    INFO(f);
    LoadOptions opt;
    opt.fps_mode = FpsMode::native;
    const BvhData src = read_bvh(dir + "/" + f);
    const Clip c = clip_from_bvh(src, opt);
    REQUIRE(c.skeleton.num_joints() < static_cast<int>(src.skeleton.joints.size()));
    for (DroppedPose dp : {DroppedPose::mean, DroppedPose::first}) {
      ExportOptions eo;
      eo.dropped_pose = dp;
      const BvhData out = parse_bvh(format_bvh(export_bvh(c.skeleton, c.rig, c.motion, eo)), "full.bvh");
      const auto Ps = bvh_world_positions(src), Po = bvh_world_positions(out);
      REQUIRE(Ps.size() == Po.size());
      double worst = 0;
      for (size_t i = 0; i < Ps.size(); ++i) worst = std::max(worst, (Ps[i] - Po[i]).norm());
      CHECK(worst <= 1e-5 * extent(src));
    }
  }
}
