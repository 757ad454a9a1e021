// The glTF 2.0 binary writer (io/gltf_writer.h): a shared BVH written as GLB passes the glTF Validator's
// rules that apply (tests/support/glb_check.h, which also catches a broken copy), and Assimp reads it back
// (io/scene_reader.h) to the BVH's joint names, frame count, frame time and, after FK, its world positions
// within 0.02 mm (float32 storage; measured 2.2e-6 m on a 65-joint rig); a z-up rig is turned to +Y up;
// contacts and asset.extras are where the header says; a motion glTF cannot hold is an error naming it.
#include <catch2/catch.hpp>

#include <cmath>
#include <map>

#include "base/check.h"
#include "io/atomic_file.h"
#include "io/bvh.h"
#include "io/fk.h"
#include "io/gltf_writer.h"
#include "io/json.h"
#include "io/scene_reader.h"
#include "support/cli.h"
#include "support/data.h"
#include "support/glb_check.h"

using namespace sb;
using io::json::Value;

namespace {

// The first `frames` frames of a BVH.
io::BvhData first_frames(io::BvhData b, int frames) {
  b.frames = b.header_frames = std::min(frames, b.frames);
  b.values.resize(static_cast<size_t>(b.frames) * b.skeleton.num_channels);
  return b;
}

// Largest distance (metres) between the BVH's joints (scaled by s, turned by up) and the scene's.
double world_gap(const io::BvhData& bvh, double s, const Eigen::Matrix3d& up, const io::BvhData& scene) {
  const auto pa = io::bvh_world_positions(bvh), pb = io::bvh_world_positions(scene);
  REQUIRE(pa.size() == pb.size());
  double gap = 0;
  for (size_t i = 0; i < pa.size(); ++i) gap = std::max(gap, (s * (up * pa[i]) - pb[i]).norm());
  return gap;
}

std::vector<std::string> names_of(const io::BvhData& b) {
  std::vector<std::string> n;
  for (const auto& j : b.skeleton.joints) n.push_back(j.raw_name);
  return n;
}

}  // namespace

TEST_CASE("gltf: a BVH written as GLB passes the validator rules and reads back to the same joints and motion",
          "[io]") {
  SB_REQUIRE_DATA(data);
  const std::string d = test::temp_dir();
  // CMU-style Xia (31 joints, End Sites, centimetre-scale units) and Mixamo Joe (65 joints, ':' names).
  for (const char* name : {"/ganimator/Xia/normal.bvh", "/ganimator/Joe/Walk-In-Circle.bvh"}) {
    const io::BvhData bvh = first_frames(io::read_bvh(data + name), 90);
    const double s = 0.01;
    io::GltfOptions g;
    g.metres_per_unit = s;
    g.asset_extras = Value::object({{"verb", "test"}});
    g.contact_names = {"LeftFoot", "RightFoot"};
    for (int t = 0; t < bvh.frames; ++t) g.contacts.push_back(t % 2), g.contacts.push_back(0.25);
    const std::string glb = io::format_glb(bvh, g);
    INFO(name);
    const test::Glb v = test::check_glb(glb);
    CHECK(v.problems.empty());
    for (const auto& p : v.problems) UNSCOPED_INFO(p);
    // One node per joint and End Site, one rotation channel per joint, translation for the root only.
    size_t ends = 0;
    for (const auto& j : bvh.skeleton.joints) ends += j.end_sites.size();
    CHECK(v.doc.at("nodes").size() == bvh.skeleton.joints.size() + ends);
    CHECK(v.doc.at("animations")[0].at("channels").size() == bvh.skeleton.joints.size() + 1);
    CHECK(v.doc.at("asset").at("extras").at("verb").as_string() == "test");
    const Value& c = v.doc.at("animations")[0].at("extras").at("contacts");
    CHECK(c.at("joints")[1].as_string() == "RightFoot");
    CHECK(c.at("values").size() == static_cast<size_t>(bvh.frames));
    CHECK(c.at("values")[3][0].as_number() == 1);
    CHECK(c.at("values")[3][1].as_number() == 0.25);

    const std::string path = d + "/m.glb";
    io::write_file_atomic(path, glb, "test", io::Replace::regular);
    const io::BvhData back = io::read_scene(path);
    CHECK(names_of(back) == names_of(bvh));
    CHECK(back.frames == bvh.frames);
    CHECK(back.frame_time == Approx(bvh.frame_time).epsilon(1e-6));
    const double gap = world_gap(bvh, s, Eigen::Matrix3d::Identity(), back);
    UNSCOPED_INFO("largest world-position gap " << gap << " m");
    CHECK(gap < 2e-5);
    // End Sites come back as End Sites of the same joints.
    for (size_t j = 0; j < bvh.skeleton.joints.size(); ++j)
      CHECK(back.skeleton.joints[j].end_sites.size() == bvh.skeleton.joints[j].end_sites.size());
  }
}

TEST_CASE("gltf: the frame rate is honoured and a z-up rig is turned to +Y up", "[io]") {
  SB_REQUIRE_DATA(data);
  io::BvhData bvh = first_frames(io::read_bvh(data + "/ganimator/Xia/normal.bvh"), 40);
  bvh.frame_time = 1.0 / 24;
  io::GltfOptions g;
  g.metres_per_unit = 0.05;
  g.up << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // z-up -> y-up (io/clip.cpp's turn for up_axis = z)
  const std::string glb = io::format_glb(bvh, g);
  const test::Glb v = test::check_glb(glb);
  CHECK(v.problems.empty());
  const Value& times = v.doc.at("accessors")[0];
  CHECK(times.at("max")[0].as_number() == static_cast<float>(39.0 / 24));
  const std::string path = test::temp_dir() + "/z.glb";
  io::write_file_atomic(path, glb, "test", io::Replace::regular);
  const io::BvhData back = io::read_scene(path);
  CHECK(back.frame_time == Approx(1.0 / 24).epsilon(1e-6));
  CHECK(world_gap(bvh, 0.05, g.up, back) < 1e-4);
  // Without the turn the positions differ: the check above can fail.
  CHECK(world_gap(bvh, 0.05, Eigen::Matrix3d::Identity(), back) > 0.1);
}

TEST_CASE("gltf: the validator checks catch a broken file", "[io]") {
  SB_REQUIRE_DATA(data);
  const io::BvhData bvh = first_frames(io::read_bvh(data + "/ganimator/Xia/normal.bvh"), 10);
  const std::string glb = io::format_glb(bvh);
  REQUIRE(test::check_glb(glb).problems.empty());
  // A stored float changed (the last frame of the last accessor): its max no longer matches.
  std::string changed = glb;
  changed[changed.size() - 2] = static_cast<char>(changed[changed.size() - 2] ^ 0x40);
  CHECK_FALSE(test::check_glb(changed).problems.empty());
  // A length that does not add up.
  std::string shorter = glb.substr(0, glb.size() - 4);
  CHECK_FALSE(test::check_glb(shorter).problems.empty());
}

TEST_CASE("gltf: a motion glTF cannot hold is an error naming it", "[io]") {
  io::BvhData b;
  b.path = "empty.bvh";
  CHECK_THROWS_WITH(io::format_glb(b), Catch::Contains("[gltf] empty.bvh:"));
  CHECK(io::is_glb_path("x/B.GLB"));
  CHECK_FALSE(io::is_glb_path("x.glb.bvh"));
}

TEST_CASE("gltf: a glTF source's rest pose comes back: node names, rest rotations and world positions", "[io]") {
  SB_REQUIRE_DATA(data);
  const std::string in = data + "/../blender-exports/xia/normal.glb";
  if (!test::is_directory(data + "/../blender-exports/xia")) {
    if (test::in_ci()) FAIL("CI=true but " << in << " is missing");
    WARN("skipped: " << in << " is missing");
    return;
  }
  // Blender's GLB: bones with rest rotations (bone rolls), read by Assimp.
  io::BvhData src = first_frames(io::read_scene(in), 60);
  const std::string out = test::temp_dir() + "/back.glb";
  const std::string glb = io::format_glb(src);
  CHECK(test::check_glb(glb).problems.empty());
  io::write_file_atomic(out, glb, "test", io::Replace::regular);
  const io::BvhData back = io::read_scene(out);
  CHECK(names_of(back) == names_of(src));
  CHECK(world_gap(src, 1.0, Eigen::Matrix3d::Identity(), back) < 2e-5);
  double worst = 0;
  int rotated = 0;
  for (size_t j = 0; j < src.skeleton.joints.size(); ++j) {
    worst = std::max(worst, (back.skeleton.joints[j].scene_rest - src.skeleton.joints[j].scene_rest).norm());
    rotated += !src.skeleton.joints[j].scene_rest.isIdentity(1e-3);
  }
  CHECK(worst < 1e-5);
  CHECK(rotated > 0);  // the file has rest rotations, so the check above could fail
  // The nodes' own rest rotations are the input file's, joint by joint (below the root, whose parent in
  // Blender's file is the armature node).
  const test::Glb a = test::check_glb(test::slurp(in)), b = test::check_glb(glb);
  std::map<std::string, Eigen::Quaterniond> input;
  for (size_t n = 0; n < a.doc.at("nodes").size(); ++n) {
    const Value& nd = a.doc.at("nodes")[n];
    if (!nd.find("name")) continue;
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if (const Value* r = nd.find("rotation"))
      q = Eigen::Quaterniond(r->operator[](3).as_number(), (*r)[0].as_number(), (*r)[1].as_number(),
                             (*r)[2].as_number());
    input[nd.at("name").as_string()] = q;
  }
  int compared = 0;
  for (size_t j = 1; j < src.skeleton.joints.size(); ++j) {
    const Value& nd = b.doc.at("nodes")[j];
    const auto it = input.find(nd.at("name").as_string());
    if (it == input.end()) continue;
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if (const Value* r = nd.find("rotation"))
      q = Eigen::Quaterniond((*r)[3].as_number(), (*r)[0].as_number(), (*r)[1].as_number(), (*r)[2].as_number());
    INFO(nd.at("name").as_string());
    CHECK(q.angularDistance(it->second) < 1e-4);
    ++compared;
  }
  CHECK(compared + 1 == static_cast<int>(src.skeleton.joints.size()));
}
