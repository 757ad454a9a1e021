// --format glb on the verbs that write motions (blend, generate, reconstruct, crossfade): the GLB of a blend
// passes the glTF Validator's rules that apply (tests/support/glb_check.h), carries the sidecar in
// asset.extras and the contact CSV's values in its animation's extras, and Assimp reads it back
// (io/scene_reader.h) to the BVH of the same command's joint names and, after FK, world positions within
// 0.02 mm (measured 1.5e-6 m); --format and the output's ending choose the format and contradict each
// other as a usage error; an existing GLB is never replaced without --force.
#include <catch2/catch.hpp>

#include <cmath>
#include <sstream>

#include "io/atomic_file.h"
#include "io/bvh.h"
#include "io/json.h"
#include "io/scene_reader.h"
#include "support/cli.h"
#include "support/data.h"
#include "support/glb_check.h"

using namespace sb;
using io::json::Value;
using test::run_cli;
using test::slurp;

namespace {

// Largest distance (metres) between a BVH in units of `s` metres and a scene file's joints.
double world_gap(const io::BvhData& bvh, double s, const io::BvhData& scene) {
  const auto pa = io::bvh_world_positions(bvh), pb = io::bvh_world_positions(scene);
  REQUIRE(pa.size() == pb.size());
  double gap = 0;
  for (size_t i = 0; i < pa.size(); ++i) gap = std::max(gap, (s * pa[i] - pb[i]).norm());
  return gap;
}

std::vector<std::string> names_of(const io::BvhData& b) {
  std::vector<std::string> n;
  for (const auto& j : b.skeleton.joints) n.push_back(j.raw_name);
  return n;
}

// The BVH and GLB of one command have the same joints and world positions. The BVH is in the rig's unit,
// the GLB in metres: the unit is the ratio of a bone's lengths, and the GLB's figure is a person's height.
void same_motion(const std::string& bvh_path, const std::string& glb_path) {
  const io::BvhData bvh = io::read_bvh(bvh_path);
  const io::BvhData glb = io::read_scene(glb_path);
  REQUIRE(glb.skeleton.joints.size() == bvh.skeleton.joints.size());
  size_t bone = 0;
  for (size_t j = 1; j < bvh.skeleton.joints.size(); ++j)
    if (bvh.skeleton.joints[j].offset.norm() > bvh.skeleton.joints[bone].offset.norm()) bone = j;
  REQUIRE(bone > 0);
  const double unit = glb.skeleton.joints[bone].offset.norm() / bvh.skeleton.joints[bone].offset.norm();
  const auto rest = io::bvh_world_positions(glb);
  double lo = INFINITY, hi = -INFINITY;
  for (size_t j = 0; j < glb.skeleton.joints.size(); ++j)
    lo = std::min(lo, rest[j].y()), hi = std::max(hi, rest[j].y());
  CHECK(hi - lo > 0.5);
  CHECK(hi - lo < 2.5);
  CHECK(names_of(glb) == names_of(bvh));
  CHECK(glb.frames == bvh.frames);
  CHECK(glb.frame_time == Approx(bvh.frame_time).epsilon(1e-5));
  const double gap = world_gap(bvh, unit, glb);
  UNSCOPED_INFO(glb_path << ": largest world-position gap to the BVH " << gap << " m");
  CHECK(gap < 2e-5);
}

}  // namespace

TEST_CASE("cli gltf: blend, generate and reconstruct write a valid GLB with the BVH's motion, sidecar and contacts",
          "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string& model = test::tiny_xia_model(data);
  const std::string d = test::temp_dir();
  const std::string map = " --map 0:20,ramp:10,1:20 --seed 3";
  REQUIRE(run_cli("blend " + model + map + " -o " + d + "/b.bvh").rc == 0);
  auto r = run_cli("blend " + model + map + " -o " + d + "/g.glb --keep-raw");
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("wrote " + d + "/g.glb"));
  const std::string glb = slurp(d + "/g.glb");
  const test::Glb v = test::check_glb(glb);
  for (const auto& p : v.problems) UNSCOPED_INFO(p);
  CHECK(v.problems.empty());
  CHECK(test::check_glb(slurp(d + "/g.raw.glb")).problems.empty());
  // The sidecar's facts: asset.extras is OUT.json, which names the GLB.
  const Value side = io::json::parse(slurp(d + "/g.json"));
  CHECK(v.doc.at("asset").at("extras") == side);
  CHECK(side.at("files").at("glb").as_string() == "g.glb");
  CHECK(side.at("files").at("raw").as_string() == "g.raw.glb");
  // The contacts: the CSV's rows.
  std::istringstream csv(slurp(d + "/g.contacts.csv"));
  std::string line;
  std::getline(csv, line);
  const Value& c = v.doc.at("animations")[0].at("extras").at("contacts");
  std::string header = "frame";
  for (size_t k = 0; k < c.at("joints").size(); ++k) header += "," + c.at("joints")[k].as_string();
  CHECK(header == line);
  for (int t = 0; std::getline(csv, line); ++t) {
    std::istringstream row(line);
    std::string cell;
    std::getline(row, cell, ',');
    for (size_t k = 0; std::getline(row, cell, ','); ++k) CHECK(c.at("values")[t][k].as_number() == std::stod(cell));
  }
  same_motion(d + "/b.bvh", d + "/g.glb");

  // generate and reconstruct with --format glb (a name without an ending keeps it, as for BVH).
  REQUIRE(run_cli("generate " + model + " --motion 0 --frames 30 --seed 2 -o " + d + "/gen.bvh").rc == 0);
  REQUIRE(run_cli("generate " + model + " --motion 0 --frames 30 --seed 2 --format glb -o " + d + "/gen_glb.glb").rc ==
          0);
  same_motion(d + "/gen.bvh", d + "/gen_glb.glb");
  REQUIRE(run_cli("reconstruct " + model + " --motion 1 --format glb -o " + d + "/rec").rc == 0);
  CHECK(test::check_glb(slurp(d + "/rec")).problems.empty());
  CHECK(io::path_exists(d + "/rec.json"));

  // An existing GLB is not replaced without --force; the format and the ending must agree.
  r = run_cli("blend " + model + map + " -o " + d + "/g.glb");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("g.glb exists; pass --force"));
  r = run_cli("blend " + model + map + " --format glb -o " + d + "/x.bvh");
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Catch::Contains("--format glb contradicts"));
  r = run_cli("blend " + model + map + " --format obj -o " + d + "/x.obj");
  CHECK(r.rc == 2);
  CHECK_FALSE(io::path_exists(d + "/x.bvh"));
}

TEST_CASE("cli gltf: crossfade writes a GLB with the BVH's world positions", "[tools]") {
  SB_REQUIRE_DATA(data);
  const std::string d = test::temp_dir();
  const std::string args = " " + data + "/ganimator/Xia/normal.bvh@0:90 " + data +
                           "/ganimator/Xia/proud.bvh@0:100 --at 1 --over 0.5 --length 2.5 -o " + d;
  REQUIRE(run_cli("crossfade" + args + "/c.bvh").rc == 0);
  REQUIRE(run_cli("crossfade" + args + "/c.glb").rc == 0);
  const test::Glb v = test::check_glb(slurp(d + "/c.glb"));
  CHECK(v.problems.empty());
  CHECK(v.doc.at("asset").at("extras").at("verb").as_string() == "crossfade");
  same_motion(d + "/c.bvh", d + "/c.glb");
  const auto r = run_cli("crossfade" + args + "/c.glb --format bvh");
  CHECK(r.rc == 2);
  CHECK_THAT(r.err, Catch::Contains("--format bvh contradicts"));
}
