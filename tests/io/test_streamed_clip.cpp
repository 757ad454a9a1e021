// The streamed clip (io/clip.h) and convert's blockwise pipeline (io/convert.h) against the whole-array
// paths they replace in `inspect` and `convert`: the motion made in blocks equals the source-rate motion
// resampled by apply_frame_plan, the blockwise contact labels equal those of the whole motion, and
// convert_streamed's text equals, byte for byte, format_bvh(export_bvh(decode_features(encode_features(...))))
// on the whole motion, for block sizes from 2 frames up, on strided (120 fps), interpolated (odd rate),
// trimmed and collapsed-root clips, both rigs and both unit systems.
#include <catch2/catch.hpp>

#include "io/clip.h"
#include "io/contacts.h"
#include "io/convert.h"
#include "io/export.h"
#include "io/features.h"
#include "support/data.h"

using namespace sb::io;

namespace {

// The old whole-array convert: the whole motion through the features and back, exported, formatted.
std::string whole_convert(const Clip& c, const ExportOptions& eo) {
  const Eigen::MatrixXd F = encode_features(c.skeleton, c.motion, contact_labels(c.skeleton, c.motion));
  const DecodedMotion d = decode_features(c.skeleton, F, begin_position(c.motion), c.motion.frame_time);
  return format_bvh(export_bvh(c.skeleton, c.rig, d.motion, eo, "out.bvh"));
}

std::string streamed_convert(const StreamedClip& c, const ExportOptions& eo, int block) {
  std::string text;
  int pieces = 0;
  convert_streamed(
      c, eo, "out.bvh", [&](const std::string& s) { text += s, ++pieces; }, block);
  // The header, then one piece per block.
  CHECK(pieces == 1 + (c.frames() + block - 1) / block);
  return text;
}

BvhData with_frame_time(BvhData b, double ft) {
  b.frame_time = ft;
  return b;
}

}  // namespace

TEST_CASE("io streamed clip: blocks of the motion equal the source motion resampled as a whole", "[io]") {
  SB_REQUIRE_DATA(dir);
  const BvhData src = read_bvh(dir + "/ganimator/Xia/normal.bvh");  // 120 fps, y up, no collapsed root
  // 120 fps: every 4th frame; 1/0.0137 fps: interpolated at m/30 s.
  for (const double ft : {src.frame_time, 0.0137}) {
    INFO("frame time " << ft);
    const BvhData b = with_frame_time(src, ft);
    const StreamedClip sc = stream_clip(BvhData(b));
    const Skeleton& sk = sc.clip.skeleton;
    const int J = sk.num_joints();
    // The old path: every source frame as matrices, then apply_frame_plan over the whole motion.
    Motion m;
    m.frame_time = b.frame_time;
    m.frames = b.frames;
    for (int t = 0; t < b.frames; ++t) {
      for (int j = 0; j < J; ++j)
        m.rotations.push_back(joint_local_rotation(b.skeleton.joints[sk.source_index[j]], b.frame(t)));
      m.root_positions.push_back(sc.clip.unit_scale * joint_local_translation(b.skeleton.joints[0], b.frame(t)));
    }
    const FramePlan plan = plan_frame_rate(b.frames, b.frame_time, FpsMode::automatic);
    REQUIRE((ft == src.frame_time) == (plan.w[1] == 0.0));
    const Motion want = apply_frame_plan(m, J, plan);
    REQUIRE(sc.frames() == want.frames);
    for (const int block : {1, 7, 64, 100000}) {
      for (int t0 = 0; t0 < sc.frames(); t0 += block) {
        const int n = std::min(block, sc.frames() - t0);
        const Motion got = sc.motion(t0, n);
        for (int i = 0; i < n; ++i) {
          REQUIRE(got.root_positions[i] == want.root_positions[t0 + i]);
          for (int j = 0; j < J; ++j) REQUIRE(got.rot(i, j, J) == want.rot(t0 + i, j, J));
        }
      }
    }
    // load_clip's motion is the same (it is built on the streamed clip).
    const Clip c = clip_from_bvh(b);
    REQUIRE(c.motion.rotations == want.rotations);
    REQUIRE(c.motion.root_positions == want.root_positions);
    // Contact labels a few frames at a time: those of the whole motion.
    const Eigen::MatrixXd L = contact_labels(sk, c.motion);
    REQUIRE(L.sum() > 0);
    for (const int block : {1, 2, 5, 2048}) CHECK(contact_labels(sc, block) == L);
  }
}

TEST_CASE("io streamed clip: convert_streamed writes the whole-array path's bytes for any block size", "[io]") {
  SB_REQUIRE_DATA(dir);
  struct Case {
    std::string file;
    LoadOptions lo;
    double frame_time = 0;  // 0: the file's
  };
  std::vector<Case> cases(5);
  cases[0].file = "ganimator/Xia/normal.bvh";
  cases[1].file = "ganimator/Xia/normal.bvh";
  cases[1].frame_time = 0.0137;                                    // interpolated
  cases[2].file = "bandai-namco-1/dataset-1_walk_normal_001.bvh";  // a collapsed static root
  cases[3].file = "cmu-cgspeed-assimp/BVH/01_01.bvh";
  cases[3].lo.fps_mode = FpsMode::native;  // 2,752 frames: many blocks
  cases[4].file = "cmu-cgspeed-assimp/BVH/01_01.bvh";
  cases[4].lo.from_s = 1.0;
  cases[4].lo.to_s = 9.5;
  cases[4].lo.up_axis = 'z';
  for (const auto& cs : cases) {
    BvhData b = read_bvh(dir + "/" + cs.file);
    if (cs.frame_time > 0) b.frame_time = cs.frame_time;
    const Clip whole = clip_from_bvh(b, cs.lo);
    const StreamedClip sc = stream_clip(BvhData(b), cs.lo);
    for (const ExportRig rig : {ExportRig::full, ExportRig::kept}) {
      ExportOptions eo;
      eo.rig = rig;
      eo.units = rig == ExportRig::kept ? ExportUnits::metres : ExportUnits::source;
      eo.dropped_pose = rig == ExportRig::kept ? DroppedPose::first : DroppedPose::mean;
      const std::string want = whole_convert(whole, eo);
      for (const int block : {2, 3, 64, 2048}) {
        INFO(cs.file << " frame time " << cs.frame_time << " rig " << (rig == ExportRig::full ? "full" : "kept")
                     << " block " << block << " of " << sc.frames() << " frames");
        CHECK(streamed_convert(sc, eo, block) == want);
      }
    }
  }
}

TEST_CASE("io streamed clip: released frames, ranges and an unreadable output are refused", "[io]") {
  SB_REQUIRE_DATA(dir);
  StreamedClip sc = stream_clip(dir + "/ganimator/Xia/normal.bvh");
  CHECK_THROWS_WITH(sc.motion(sc.frames() - 1, 2), Catch::Contains("of a " + std::to_string(sc.frames()) + "-frame"));
  sc.release();
  CHECK_THROWS_WITH(sc.motion(0, 1), Catch::Contains("the source frames were released"));
  // A value export refuses names its frame in the whole output, whatever block it is in: source frame 200
  // (120 fps) is output frame 50, in the 13th block of 4.
  BvhData b = read_bvh(dir + "/ganimator/Xia/normal.bvh");
  REQUIRE(b.skeleton.joints[0].channels[0] == ChannelType::Xposition);
  b.frame(200)[0] = 2e9;
  const StreamedClip bad = stream_clip(std::move(b));
  std::string text;
  CHECK_THROWS_WITH(convert_streamed(
                        bad, ExportOptions{}, "o.bvh", [&](const std::string& s) { text += s; }, 4),
                    Catch::Contains("o.bvh: frame 50 channel 0 is"));
}
