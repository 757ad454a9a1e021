// The FBX / glTF / Collada reader (io/scene_reader.h): the Xia clips Blender exported as FBX and GLB load
// to the joints and, after FK, the world positions of the BVH they came from; pivot helper nodes fold into
// their joint (a glTF written here with and without one gives the same motion), Mixamo names are stripped,
// several skeletons and takes are chosen by name; every animated Assimp test model loads and every other
// one fails with a [scene] message naming it; the CLI inspects, trains on and blends from FBX files, and a
// blend written as glTF keeps the FBX's node names and rest orientations.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>

#include <assimp/scene.h>

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>

#include "base/check.h"
#include "base/text.h"
#include "io/bvh.h"
#include "io/clip.h"
#include "io/fk.h"
#include "io/gltf_writer.h"
#include "io/json.h"
#include "io/scene_reader.h"
#include "support/cli.h"
#include "support/data.h"
#include "support/files.h"

using namespace sb;
using io::json::Value;

// The Blender exports beside the shared BVH folder (../shared/data/blender-exports/xia): the test
// returns with a warning when they are missing, and fails under CI=true.
#define SB_REQUIRE_BLENDER_EXPORTS(dir, data)                        \
  const std::string dir = (data) + "/../blender-exports/xia";        \
  if (!test::is_directory(dir)) {                                    \
    if (test::in_ci()) FAIL("CI=true but " << dir << " is missing"); \
    WARN("skipped: " << dir << " is missing");                       \
    return;                                                          \
  }

namespace {

// Largest distance between the two files' joints over all frames (file units of the BVH).
double max_world_gap(const io::BvhData& a, const io::BvhData& b) {
  const auto pa = io::bvh_world_positions(a), pb = io::bvh_world_positions(b);
  REQUIRE(pa.size() == pb.size());
  double gap = 0;
  for (size_t i = 0; i < pa.size(); ++i) gap = std::max(gap, (pa[i] - pb[i]).norm());
  return gap;
}

// ---- a glTF written here: nodes, animations as float32 accessors in one base64 buffer ----------------

struct Gltf {
  std::vector<Value> nodes;
  std::vector<std::vector<int>> kids;
  Value accessors = Value::array(), views = Value::array(), anims = Value::array();
  std::string bin;
  std::vector<int> roots;

  int node(const std::string& name, Eigen::Vector3d t, Eigen::Quaterniond q, int parent = -1) {
    Value n = Value::object();
    n.set("name", name);
    n.set("translation", Value::array({Value(t.x()), Value(t.y()), Value(t.z())}));
    n.set("rotation", Value::array({Value(q.x()), Value(q.y()), Value(q.z()), Value(q.w())}));
    const int id = static_cast<int>(nodes.size());
    nodes.push_back(n);
    kids.emplace_back();
    if (parent < 0) roots.push_back(id);
    return id;
  }
  void child(int parent, int c) { kids[static_cast<size_t>(parent)].push_back(c); }
  int accessor(const std::vector<float>& v, const char* type, int count) {
    Value view = Value::object();
    view.set("buffer", 0);
    view.set("byteOffset", static_cast<int64_t>(bin.size()));
    view.set("byteLength", static_cast<int64_t>(v.size() * 4));
    bin.append(reinterpret_cast<const char*>(v.data()), v.size() * 4);
    views.push(view);
    Value a = Value::object();
    a.set("bufferView", static_cast<int64_t>(views.size() - 1));
    a.set("componentType", 5126);
    a.set("count", count);
    a.set("type", type);
    if (std::string(type) == "SCALAR") {
      a.set("min", Value::array({Value(*std::min_element(v.begin(), v.end()))}));
      a.set("max", Value::array({Value(*std::max_element(v.begin(), v.end()))}));
    }
    accessors.push(a);
    return static_cast<int>(accessors.size() - 1);
  }
  // One animation: per node, translations and/or rotations at frames k / 30 s.
  struct Track {
    int node;
    std::vector<Eigen::Vector3d> t;
    std::vector<Eigen::Quaterniond> r;
  };
  void animation(const std::string& name, const std::vector<Track>& tracks) {
    Value chans = Value::array(), samplers = Value::array();
    for (const auto& tr : tracks) {
      const int F = static_cast<int>(std::max(tr.t.size(), tr.r.size()));
      std::vector<float> times;
      for (int k = 0; k < F; ++k) times.push_back(static_cast<float>(k / 30.0));
      const int in = accessor(times, "SCALAR", F);
      const auto add = [&](const char* path, std::vector<float> out, const char* type) {
        Value s = Value::object();
        s.set("input", in);
        s.set("output", accessor(out, type, F));
        s.set("interpolation", "LINEAR");
        samplers.push(s);
        Value c = Value::object(), target = Value::object();
        c.set("sampler", static_cast<int64_t>(samplers.size() - 1));
        target.set("node", tr.node);
        target.set("path", path);
        c.set("target", target);
        chans.push(c);
      };
      if (!tr.t.empty()) {
        std::vector<float> o;
        for (const auto& v : tr.t) o.insert(o.end(), {float(v.x()), float(v.y()), float(v.z())});
        add("translation", o, "VEC3");
      }
      if (!tr.r.empty()) {
        std::vector<float> o;
        for (const auto& q : tr.r) o.insert(o.end(), {float(q.x()), float(q.y()), float(q.z()), float(q.w())});
        add("rotation", o, "VEC4");
      }
    }
    Value a = Value::object();
    a.set("name", name);
    a.set("channels", chans);
    a.set("samplers", samplers);
    anims.push(a);
  }
  // One animation of tracks with their own key times (s), interpolation and values (3 or 4 per key; for
  // CUBICSPLINE in-tangent, value, out-tangent per key).
  struct RawTrack {
    int node;
    std::string path;
    std::vector<float> times, values;
    std::string interpolation;
  };
  void raw_animation(const std::string& name, const std::vector<RawTrack>& tracks) {
    Value chans = Value::array(), samplers = Value::array();
    for (const auto& tr : tracks) {
      const int n = static_cast<int>(tr.times.size());
      const bool rot = tr.path == "rotation";
      Value s = Value::object();
      s.set("input", accessor(tr.times, "SCALAR", n));
      s.set("output", accessor(tr.values, rot ? "VEC4" : "VEC3", static_cast<int>(tr.values.size()) / (rot ? 4 : 3)));
      s.set("interpolation", tr.interpolation);
      samplers.push(s);
      Value c = Value::object(), target = Value::object();
      c.set("sampler", static_cast<int64_t>(samplers.size() - 1));
      target.set("node", tr.node);
      target.set("path", tr.path);
      c.set("target", target);
      chans.push(c);
    }
    Value a = Value::object();
    a.set("name", name);
    a.set("channels", chans);
    a.set("samplers", samplers);
    anims.push(a);
  }
  // The document with its buffer at `uri` (empty: no URI, a GLB's BIN chunk).
  Value document(const std::string& uri) const {
    Value doc = Value::object(), asset = Value::object(), scene = Value::object(), buffer = Value::object();
    asset.set("version", "2.0");
    doc.set("asset", asset);
    Value r = Value::array();
    for (int x : roots) r.push(Value(x));
    scene.set("nodes", r);
    doc.set("scenes", Value::array({scene}));
    doc.set("scene", 0);
    Value ns = Value::array();
    for (size_t i = 0; i < nodes.size(); ++i) {
      Value n = nodes[i];
      if (!kids[i].empty()) {
        Value c = Value::array();
        for (int k : kids[i]) c.push(Value(k));
        n.set("children", c);
      }
      ns.push(n);
    }
    doc.set("nodes", ns);
    buffer.set("byteLength", static_cast<int64_t>(bin.size()));
    if (!uri.empty()) buffer.set("uri", uri);
    doc.set("buffers", Value::array({buffer}));
    doc.set("bufferViews", views);
    doc.set("accessors", accessors);
    doc.set("animations", anims);
    return doc;
  }
  // A .gltf with the buffer embedded as a data: URI, or in the file `bin_file` beside it, named by `uri`.
  std::string write(const std::string& path, const std::string& bin_file = "", const std::string& uri = "") const {
    if (bin_file.empty()) {
      std::ofstream(path) << io::json::dump(document("data:application/octet-stream;base64," + text::base64(bin)), 1);
    } else {
      std::ofstream(path.substr(0, path.find_last_of('/') + 1) + bin_file, std::ios::binary) << bin;
      std::ofstream(path) << io::json::dump(document(uri.empty() ? bin_file : uri), 1);
    }
    return path;
  }
  // A GLB: the buffer as its BIN chunk, or (with `bin_file`) in that file beside it and no BIN chunk.
  std::string write_glb(const std::string& path, const std::string& bin_file = "") const {
    if (!bin_file.empty())
      std::ofstream(path.substr(0, path.find_last_of('/') + 1) + bin_file, std::ios::binary) << bin;
    return write_glb_doc(path, document(bin_file), !bin_file.empty());
  }
  // A GLB of `doc` (edited by a test) and the buffer as its BIN chunk unless `no_bin`.
  std::string write_glb_doc(const std::string& path, const Value& doc, bool no_bin = false) const {
    const std::string bin_file = no_bin ? "x" : "";
    std::string json = io::json::dump(doc);
    json.append((4 - json.size() % 4) % 4, ' ');
    std::string body = bin;
    body.append((4 - body.size() % 4) % 4, '\0');
    const auto u32 = [](uint32_t v) {
      std::string b(4, '\0');
      for (int k = 0; k < 4; ++k) b[static_cast<size_t>(k)] = static_cast<char>((v >> (8 * k)) & 0xFF);
      return b;
    };
    std::string glb = "glTF" + u32(2);
    const size_t total = 12 + 8 + json.size() + (bin_file.empty() ? 8 + body.size() : 0);
    glb += u32(static_cast<uint32_t>(total)) + u32(static_cast<uint32_t>(json.size())) + "JSON" + json;
    if (bin_file.empty()) glb += u32(static_cast<uint32_t>(body.size())) + std::string("BIN\0", 4) + body;
    std::ofstream(path, std::ios::binary) << glb;
    return path;
  }
};

Eigen::Quaterniond about(int axis, double rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(rad, Eigen::Vector3d::Unit(axis)));
}

constexpr int kFrames = 12;

// Hips (moving) -> Spine (rotating, behind a static pre-rotation) -> Head. With `helper`, the
// pre-rotation is an FBX pivot node "Spine_$AssimpFbx$_PreRotation" above Spine; without, it is folded
// into Spine's own rotation (what the reader must do with the helper).
std::string spine_gltf(const std::string& dir, bool helper, const std::string& prefix) {
  Gltf g;
  const Eigen::Quaterniond pre = about(2, 0.5);
  const int hips = g.node(prefix + "Hips", {0, 1, 0}, Eigen::Quaterniond::Identity());
  int spine_parent = hips;
  if (helper) {
    spine_parent = g.node(prefix + "Spine_$AssimpFbx$_PreRotation", {0, 0.1, 0}, pre, hips);
    g.child(hips, spine_parent);
  }
  const int spine = g.node(prefix + "Spine", helper ? Eigen::Vector3d(0, 0, 0) : Eigen::Vector3d(0, 0.1, 0),
                           helper ? Eigen::Quaterniond::Identity() : pre, spine_parent);
  g.child(spine_parent, spine);
  const int head = g.node(prefix + "Head", {0, 0.2, 0.05}, Eigen::Quaterniond::Identity(), spine);
  g.child(spine, head);
  g.child(head, g.node(prefix + "HeadTop_End", {0, 0.15, 0}, Eigen::Quaterniond::Identity(), head));  // not animated
  Gltf::Track th{hips, {}, {}}, ts{spine, {}, {}}, tk{head, {}, {}};
  for (int k = 0; k < kFrames; ++k) {
    th.t.push_back({0.02 * k, 1.0 + 0.01 * k, 0.05 * k});
    th.r.push_back(about(1, 0.05 * k));
    ts.r.push_back(helper ? about(0, 0.1 * k) : Eigen::Quaterniond(pre * about(0, 0.1 * k)));
    tk.r.push_back(Eigen::Quaterniond::Identity());
  }
  g.animation("walk", {th, ts, tk});
  return g.write(dir + (helper ? "/helper.gltf" : "/folded.gltf"));
}

// The two glTF readers must give the same BvhData, value for value (the native reader builds the scene
// Assimp's glTF2 importer builds, and both then go through the same code).
void require_same(const io::BvhData& a, const io::BvhData& b) {
  REQUIRE(a.skeleton.joints.size() == b.skeleton.joints.size());
  for (size_t j = 0; j < a.skeleton.joints.size(); ++j) {
    const io::BvhJoint &x = a.skeleton.joints[j], &y = b.skeleton.joints[j];
    INFO("joint " << j << " " << x.raw_name);
    CHECK(x.raw_name == y.raw_name);
    CHECK(x.parent == y.parent);
    CHECK(x.offset == y.offset);
    CHECK(x.channels == y.channels);
    CHECK(x.end_sites == y.end_sites);
    CHECK(x.scene_rest == y.scene_rest);
  }
  CHECK(a.frames == b.frames);
  CHECK(a.frame_time == b.frame_time);
  CHECK(a.warnings == b.warnings);
  size_t differ = 0;
  for (size_t i = 0; i < std::min(a.values.size(), b.values.size()); ++i) differ += a.values[i] != b.values[i];
  CHECK(a.values.size() == b.values.size());
  CHECK(differ == 0);
}

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

io::SceneChoice by(io::SceneReader r) {
  io::SceneChoice c;
  c.reader = r;
  return c;
}

// Both readers on one file: the same BvhData when Assimp reads it; when Assimp refuses it, the native reader
// refuses it too or reads it (it does not decode meshes, where most of Assimp's refusals are). Returns
// whether Assimp read it.
bool same_through_both(const std::string& p) {
  INFO(p);
  io::BvhData a;
  try {
    a = io::read_scene(p, by(io::SceneReader::assimp));
  } catch (const sb::Error& e) {
    CHECK_THAT(e.message(), Catch::StartsWith("[scene] " + p + ": "));
    try {
      io::read_scene(p, by(io::SceneReader::native));
    } catch (const sb::Error& e2) {
      CHECK_THAT(e2.message(), Catch::StartsWith("[scene] " + p + ": "));
    }
    return false;
  }
  io::SceneInfo info;
  const io::BvhData n = io::read_scene(p, by(io::SceneReader::native), &info);
  CHECK_THAT(info.format, Catch::Contains("skelblend's glTF 2.0 reader"));
  require_same(n, a);
  return true;
}
}  // namespace

TEST_CASE("scene: FBX pivot helper nodes fold into their joint, mixamorig: names are stripped", "[io]") {
  const std::string d = test::temp_dir();
  const io::BvhData a = io::read_scene(spine_gltf(d, true, "mixamorig:"));
  const io::BvhData b = io::read_scene(spine_gltf(d, false, ""));
  const Eigen::Quaterniond pre = about(2, 0.5);
  REQUIRE(a.skeleton.joints.size() == 3);  // the helper is no joint
  REQUIRE(b.skeleton.joints.size() == 3);
  for (size_t j = 0; j < 3; ++j) {
    CHECK(a.skeleton.joints[j].name == b.skeleton.joints[j].name);
    CHECK(a.skeleton.joints[j].parent == b.skeleton.joints[j].parent);
  }
  // A leaf the take does not move is an End Site of its joint, in world directions of the rest pose.
  REQUIRE(a.skeleton.joints[2].end_sites.size() == 1);
  CHECK((a.skeleton.joints[2].end_sites[0] - pre * Eigen::Vector3d(0, 0.15, 0)).norm() < 1e-6);
  CHECK(a.skeleton.joints[1].raw_name == "mixamorig:Spine");
  CHECK(a.skeleton.joints[1].name == "Spine");
  CHECK(a.frames == kFrames);
  CHECK(std::abs(a.frame_time - 1.0 / 30) < 1e-9);
  CHECK(max_world_gap(a, b) < 1e-5);
  // And the motion is the one written: the head's world position in the last frame, computed here.
  const int t = kFrames - 1;
  const Eigen::Vector3d hips(0.02 * t, 1.0 + 0.01 * t, 0.05 * t);
  const Eigen::Quaterniond rh = about(1, 0.05 * t), rs = rh * pre * about(0, 0.1 * t);
  const Eigen::Vector3d head = hips + rh * Eigen::Vector3d(0, 0.1, 0) + rs * Eigen::Vector3d(0, 0.2, 0.05);
  const auto pa = io::bvh_world_positions(a);
  CHECK((pa[static_cast<size_t>(t) * 3 + 2] - head).norm() < 1e-5);
  CHECK((pa[2] - pa[static_cast<size_t>(t) * 3 + 2]).norm() > 0.3);  // it moved
}

TEST_CASE("scene: several skeletons and takes are chosen by --skeleton / --take and listed", "[io]") {
  const std::string d = test::temp_dir();
  Gltf g;
  const int hips = g.node("mixamorig:Hips", {0, 1, 0}, Eigen::Quaterniond::Identity());
  const int spine = g.node("mixamorig:Spine", {0, 0.2, 0}, Eigen::Quaterniond::Identity(), hips);
  g.child(hips, spine);
  const int prop = g.node("Prop", {1, 0, 0}, Eigen::Quaterniond::Identity());
  Gltf::Track th{hips, {}, {}}, tp{prop, {}, {}}, ts{spine, {}, {}};
  for (int k = 0; k < 5; ++k) {
    th.t.push_back({0.1 * k, 1, 0});
    tp.r.push_back(about(1, 0.2 * k));
    ts.r.push_back(about(0, 0.1 * k));
  }
  g.animation("Armature|walk", {th, tp, ts});
  g.animation("run", {th});
  const std::string p = g.write(d + "/two.gltf");
  io::SceneInfo info;
  io::BvhData b = io::read_scene(p, {}, &info);
  CHECK(b.skeleton.joints.size() == 2);  // the larger skeleton by default
  CHECK(b.skeleton.joints[0].name == "Hips");
  CHECK(info.skeletons.size() == 2);
  CHECK(info.takes == std::vector<std::string>{"Armature|walk", "run"});
  CHECK_THAT(info.take, Catch::StartsWith("Armature|walk"));
  CHECK_THAT(info.skeleton, Catch::StartsWith("mixamorig:Hips"));
  b = io::read_scene(p, {"Prop", "walk"}, &info);  // a take by the part after '|'
  REQUIRE(b.skeleton.joints.size() == 1);
  CHECK(b.skeleton.joints[0].name == "Prop");
  CHECK_THAT(info.skeleton, Catch::StartsWith("Prop"));
  b = io::read_scene(p, {"", "1"}, &info);  // by index
  CHECK_THAT(info.take, Catch::StartsWith("run"));
  CHECK(b.frames == 5);
  CHECK_THAT(test::error_of([&] {
               io::read_scene(p, {"", "jump"});
             }),
             Catch::Contains("[scene] " + p + ": no take 'jump'") && Catch::Contains("'Armature|walk', 'run'"));
  CHECK_THAT(test::error_of([&] {
               io::read_scene(p, {"Tail", ""});
             }),
             Catch::Contains("no skeleton 'Tail'") && Catch::Contains("Prop (1 joints)"));
}

TEST_CASE("scene: bad scene files are scene errors naming the file", "[io]") {
  const std::string d = test::temp_dir();
  CHECK_THAT(test::error_of([&] { io::read_scene(d + "/none.fbx"); }),
             Catch::StartsWith("[scene] " + d + "/none.fbx: cannot open"));
  std::ofstream(d + "/junk.fbx") << "this is not an FBX file\n";
  CHECK_THAT(test::error_of([&] { io::read_scene(d + "/junk.fbx"); }),
             Catch::StartsWith("[scene] " + d + "/junk.fbx: Assimp cannot read it"));
  std::ofstream(d + "/empty.glb");
  CHECK_THAT(test::error_of([&] { io::read_scene(d + "/empty.glb"); }),
             Catch::StartsWith("[scene] " + d + "/empty.glb: "));
  CHECK_THAT(test::error_of([&] { io::load_clip(d + "/junk.fbx"); }), Catch::StartsWith("[scene] "));  // dispatch
  CHECK(io::is_scene_path("a/Walk.FBX"));
  CHECK(io::is_scene_path("x.glb"));
  CHECK(io::is_scene_path("x.gltf"));
  CHECK(io::is_scene_path("x.dae"));
  CHECK_FALSE(io::is_scene_path("x.bvh"));
  CHECK_FALSE(io::is_scene_path("dir.fbx/x"));
}

TEST_CASE("scene: a glTF and a GLB whose buffer is a .bin file beside them load, a missing one is named", "[io]") {
  // The same take with its buffer embedded (data: URI, or the GLB's BIN chunk) and in a file next to the
  // scene: equal values. The files are read with the working directory elsewhere (the build tree), so a
  // name resolved against it instead of the scene's directory fails.
  const std::string d = test::temp_dir();
  Gltf g;
  const int hips = g.node("Hips", {0, 1, 0}, Eigen::Quaterniond::Identity());
  const int spine = g.node("Spine", {0, 0.2, 0}, Eigen::Quaterniond::Identity(), hips);
  g.child(hips, spine);
  Gltf::Track th{hips, {}, {}}, ts{spine, {}, {}};
  for (int k = 0; k < kFrames; ++k) {
    th.t.push_back({0.1 * k, 1 + 0.01 * k, 0});
    th.r.push_back(about(1, 0.05 * k));
    ts.r.push_back(about(0, 0.1 * k));
  }
  g.animation("walk", {th, ts});
  const io::BvhData ref = io::read_scene(g.write(d + "/embedded.gltf"));
  REQUIRE(ref.frames == kFrames);
  CHECK(io::read_scene(g.write_glb(d + "/embedded.glb")).values == ref.values);
  CHECK(io::read_scene(g.write(d + "/ext.gltf", "ext.bin")).values == ref.values);
  CHECK(io::read_scene(g.write_glb(d + "/ext_glb.glb", "ext_glb.bin")).values == ref.values);
  // A percent-encoded URI names the file by its decoded name (RFC 3986).
  CHECK(io::read_scene(g.write(d + "/spaced.gltf", "my clip.bin", "my%20clip.bin")).values == ref.values);
  std::filesystem::remove(d + "/ext.bin");
  std::filesystem::remove(d + "/ext_glb.bin");
  CHECK_THAT(test::error_of([&] { io::read_scene(d + "/ext.gltf"); }),
             Catch::StartsWith("[scene] " + d + "/ext.gltf: buffer 0 is the file 'ext.bin', which cannot be read: " +
                               d + "/ext.bin: cannot open"));
  CHECK_THAT(test::error_of([&] { io::read_scene(d + "/ext_glb.glb"); }),
             Catch::StartsWith("[scene] " + d +
                               "/ext_glb.glb: buffer 0 is the file 'ext_glb.bin', which cannot be "
                               "read: " +
                               d + "/ext_glb.bin: cannot open"));
}

TEST_CASE("scene: Xia FBX and GLB from Blender give the BVH's joints and world positions", "[io]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_BLENDER_EXPORTS(dir, data);
  for (const char* clip : {"normal", "proud"}) {
    const io::BvhData bvh = io::read_bvh(data + "/ganimator/Xia/" + clip + ".bvh");
    for (const char* ext : {".fbx", ".glb"}) {
      const std::string p = dir + "/" + clip + ext;
      INFO(p);
      const io::BvhData s = io::read_scene(p);
      REQUIRE(s.skeleton.joints.size() == bvh.skeleton.joints.size());
      for (size_t j = 0; j < s.skeleton.joints.size(); ++j) {
        CHECK(s.skeleton.joints[j].raw_name == bvh.skeleton.joints[j].raw_name);
        CHECK(s.skeleton.joints[j].parent == bvh.skeleton.joints[j].parent);
      }
      REQUIRE(s.frames == bvh.frames);
      // Frame timing: the FBX keeps the BVH's 0.008333 s (as Blender's custom 120.005 fps), the GLB
      // stores 1/120 s; the GLB's first key is Blender's frame 1, read as frame 0.
      CHECK(std::abs(s.frame_time - bvh.frame_time) < (std::string(ext) == ".fbx" ? 1e-8 : 5e-7));
      // Scale: Blender took one BVH unit for a metre, so the file's metres are the BVH's numbers. The GLB
      // holds every frame (measured: 1e-5 units apart, float32); the FBX has Blender's key reduction
      // (bake_anim_simplify_factor 1.0), whose thinned curves put joints up to 0.16 units (0.9% of the
      // 17-unit height, 9 mm at the cmu31 scale) off the BVH.
      const bool fbx = std::string(ext) == ".fbx";
      const double size = 17.0;  // the character's height in BVH units, about
      const double gap = max_world_gap(s, bvh);
      INFO("largest joint distance " << gap << " BVH units");
      CHECK(gap < (fbx ? 0.25 : 1e-4));
      // Rest pose: the GLB's is Blender's rest, the BVH's zero pose, so its offsets are the BVH's. Blender
      // writes an FBX armature's nodes in the pose of its current frame (the bind pose goes only with a
      // skinned mesh), so there the rest is the first frame and only the bone lengths are the BVH's.
      for (size_t j = 1; j < s.skeleton.joints.size(); ++j) {
        const Eigen::Vector3d a = s.skeleton.joints[j].offset, b = bvh.skeleton.joints[j].offset;
        CHECK((fbx ? std::abs(a.norm() - b.norm()) : (a - b).norm()) < 1e-4 * size);
      }
      // As clips: the same family, scale, kept joints and frames at 30 fps.
      const io::Clip cs = io::load_clip(p), cb = io::load_clip(data + "/ganimator/Xia/" + clip + ".bvh");
      CHECK(cs.skeleton.family == cb.skeleton.family);
      CHECK(cs.unit_scale == Approx(cb.unit_scale));
      CHECK(cs.skeleton.names == cb.skeleton.names);
      CHECK(cs.motion.frames == cb.motion.frames);
      const io::FkResult fs = io::forward_kinematics(cs.skeleton, cs.motion),
                         fb = io::forward_kinematics(cb.skeleton, cb.motion);
      double clip_gap = 0;
      for (int j = 0; j < cs.skeleton.num_joints(); ++j)
        clip_gap = std::max(clip_gap, (io::joint_track(fs, j) - io::joint_track(fb, j)).cwiseAbs().maxCoeff());
      INFO("largest clip coordinate gap " << clip_gap << " m");
      CHECK(clip_gap < (fbx ? 0.015 : 1e-4));
    }
  }
}

// What load_clip reads (SceneChoice::euler_channels false) against the Euler channels of the same file: the
// largest entry difference of the joints' local rotations, and whether every carried matrix is a rotation.
struct CarriedGap {
  std::vector<double> per_joint;
  double orthonormal = 0;
};
CarriedGap carried_gap(const io::BvhData& euler, const io::BvhData& carried) {
  const size_t J = euler.skeleton.joints.size();
  REQUIRE(carried.skeleton.joints.size() == J);
  REQUIRE(carried.frames == euler.frames);
  REQUIRE(carried.rotations.size() == static_cast<size_t>(carried.frames) * J);
  CarriedGap g;
  g.per_joint.assign(J, 0.0);
  for (int t = 0; t < euler.frames; ++t)
    for (size_t j = 0; j < J; ++j) {
      const Eigen::Matrix3d R = carried.local_rotation(t, static_cast<int>(j));
      g.per_joint[j] =
          std::max(g.per_joint[j], (R - euler.local_rotation(t, static_cast<int>(j))).cwiseAbs().maxCoeff());
      g.orthonormal = std::max(g.orthonormal, (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff());
    }
  return g;
}

TEST_CASE("scene: load_clip's carried rotation matrices are the Euler channels' rotations", "[io]") {
  // Armature (x100 in its node and in constant scale keys, as Blender's FBX armatures; folded into the world
  // frame) -> Hips (moves) -> Spine (rest rotation) -> Chest (no channel) -> Neck (its translation keys stretch
  // the bone) -> Head (scale keys 1 +- 3e-7, as Blender writes); Hips -> Leg (uniform scale 2) -> Foot; Hips ->
  // Tail (scale 1, 1.5, 1) -> Tip. Every joint but the root and the non-uniformly scaled chain takes the
  // direct path (io/scene_reader.cpp); the Euler channels go through the world
  // transforms, whose matrices are rotations only to 1e-7 (Assimp's float decomposition of the static nodes
  // gives scales of 1 +- 6e-8; Head's keys 3e-7): the two agree to that, and the direct path's rotations are
  // the keys' own, rest_p L rest_k^T, to rounding.
  const std::string d = test::temp_dir();
  Gltf g;
  const int arm = g.node("Armature", {0, 0, 0}, about(0, -1.5707963267948966));
  const int hips = g.node("Hips", {0, 0.1, 1}, Eigen::Quaterniond::Identity(), arm);
  const int spine = g.node("Spine", {0, 0.1, 0}, about(2, 0.5), hips);
  const int chest = g.node("Chest", {0, 0.2, 0}, about(1, 0.3), spine);
  const int neck = g.node("Neck", {0, 0.15, 0.02}, Eigen::Quaterniond::Identity(), chest);
  const int head = g.node("Head", {0, 0.1, 0}, about(0, 0.2), neck);
  const int leg = g.node("Leg", {0.1, -0.05, 0}, about(2, 3.0), hips);
  const int foot = g.node("Foot", {0, -0.4, 0}, Eigen::Quaterniond::Identity(), leg);
  const int tail = g.node("Tail", {0, 0, -0.1}, about(0, 2.0), hips);
  const int tip = g.node("Tip", {0, 0.3, 0}, Eigen::Quaterniond::Identity(), tail);
  const auto scale = [&](int n, double x, double y, double z) {
    g.nodes[static_cast<size_t>(n)].set("scale", Value::array({Value(x), Value(y), Value(z)}));
  };
  scale(arm, 100, 100, 100);
  scale(leg, 2, 2, 2);
  scale(tail, 1, 1.5, 1);
  for (auto [p, c] : {std::pair{arm, hips},
                      {hips, spine},
                      {spine, chest},
                      {chest, neck},
                      {neck, head},
                      {hips, leg},
                      {leg, foot},
                      {hips, tail},
                      {tail, tip}})
    g.child(p, c);
  std::vector<float> times, hips_t, neck_t, head_s, arm_s;
  std::map<int, std::vector<float>> rot;
  for (int k = 0; k < kFrames; ++k) {
    times.push_back(static_cast<float>(k / 30.0));
    hips_t.insert(hips_t.end(), {0.02f * k, 0.1f + 0.01f * k, 1.0f + 0.05f * k});
    neck_t.insert(neck_t.end(), {0.0f, 0.15f + 0.01f * k, 0.02f});  // up to 0.11 off its 0.15 rest offset
    head_s.insert(head_s.end(), {1.0f + 3e-7f, 1.0f - 2e-7f, 1.0f});
    arm_s.insert(arm_s.end(), {100.0f, 100.0f, 100.0f});
    const std::pair<int, Eigen::Quaterniond> keys[] = {{hips, about(1, 0.05 * k)},
                                                       {spine, about(2, 0.5) * about(0, 0.1 * k)},
                                                       {neck, about(0, 0.9 - 0.2 * k) * about(1, 0.07 * k)},
                                                       {head, about(0, 0.2) * about(2, 0.15 * k)},
                                                       {leg, about(2, 3.0) * about(0, -0.08 * k)},
                                                       {foot, about(1, 1.4 + 0.02 * k)},  // near ZYX's gimbal lock
                                                       {tip, about(2, 0.1 * k) * about(0, 0.05 * k)}};
    for (const auto& [n, q] : keys)
      rot[n].insert(rot[n].end(), {float(q.x()), float(q.y()), float(q.z()), float(q.w())});
  }
  std::vector<Gltf::RawTrack> tracks{{hips, "translation", times, hips_t, "LINEAR"},
                                     {neck, "translation", times, neck_t, "LINEAR"},
                                     {head, "scale", times, head_s, "LINEAR"},
                                     {arm, "scale", times, arm_s, "LINEAR"}};
  for (const auto& [n, v] : rot) tracks.push_back({n, "rotation", times, v, "LINEAR"});
  g.raw_animation("walk", tracks);
  const std::string p = g.write_glb(d + "/rig.glb");
  io::SceneChoice matrices;
  matrices.euler_channels = false;
  for (const io::SceneReader reader : {io::SceneReader::native, io::SceneReader::assimp}) {
    INFO("reader " << static_cast<int>(reader));
    const io::BvhData e = io::read_scene(p, by(reader));
    io::SceneChoice m = matrices;
    m.reader = reader;
    const io::BvhData c = io::read_scene(p, m);
    REQUIRE(e.skeleton.joints.size() == 9);
    CHECK(e.skeleton.joints[0].name == "Hips");
    CHECK(e.rotations.empty());
    const CarriedGap gap = carried_gap(e, c);
    for (size_t j = 0; j < gap.per_joint.size(); ++j) {
      INFO(e.skeleton.joints[j].name << ": largest entry difference " << gap.per_joint[j]);
      CHECK(gap.per_joint[j] < (e.skeleton.joints[j].name == "Head" ? 2e-6 : 1e-6));
    }
    CHECK(gap.orthonormal < 1e-13);
    // The direct path against the keys: joint k's local rotation is rest_p L_k rest_k^T (scene_rest, the rest
    // orientations read from the file), L_k its normalised float key.
    const auto rest = [&](const char* name) { return c.skeleton.joints[c.skeleton.find(name)].scene_rest; };
    for (const auto& [name, parent, n] : {std::tuple{"Spine", "Hips", spine},
                                          {"Neck", "Chest", neck},
                                          {"Head", "Neck", head},
                                          {"Leg", "Hips", leg},
                                          {"Foot", "Leg", foot}}) {
      double key_gap = 0;
      for (int t = 0; t < c.frames; ++t) {
        const float* v = &rot[n][static_cast<size_t>(4 * t)];
        const Eigen::Matrix3d L = Eigen::Quaterniond(v[3], v[0], v[1], v[2]).normalized().toRotationMatrix();
        const Eigen::Matrix3d want = rest(parent) * L * rest(name).transpose();
        key_gap = std::max(key_gap, (c.local_rotation(t, c.skeleton.find(name)) - want).cwiseAbs().maxCoeff());
      }
      INFO(name << ": largest entry difference from rest_p L rest_k^T " << key_gap);
      CHECK(key_gap < 1e-12);
    }
    // The root's position channels are the same numbers; the rotation channels are NaN until filled.
    for (int t = 0; t < c.frames; ++t) {
      for (int a = 0; a < 3; ++a) CHECK(c.frame(t)[a] == e.frame(t)[a]);
      for (int k = 3; k < c.skeleton.num_channels; ++k) CHECK(std::isnan(c.frame(t)[k]));
    }
    // The stretched bone is found by either path, with the same words.
    REQUIRE(e.warnings.size() == 1);
    CHECK(e.warnings[0].find("'Neck'") != std::string::npos);
    CHECK(c.warnings == e.warnings);
    // Filled as channels (what the BVH and glTF writers do): the same angles, and as BVH text the same motion.
    io::BvhData f = c;
    io::fill_euler_channels(f);
    CHECK(f.rotations.empty());
    REQUIRE(f.values.size() == e.values.size());
    double angle = 0;
    for (size_t k = 0; k < f.values.size(); ++k) angle = std::max(angle, std::abs(f.values[k] - e.values[k]));
    CHECK(angle < 1e-3);  // degrees: Head's 3e-7, nothing near the +-180 wrap here
    CHECK(max_world_gap(io::parse_bvh(io::format_bvh(c), "c"), io::parse_bvh(io::format_bvh(e), "e")) < 1e-5);
    // As clips: load_clip's (carried) against the Euler channels' path.
    const io::Clip lc = io::load_clip(p, [&] {
      io::LoadOptions o;
      o.scene.reader = reader;
      return o;
    }());
    const io::Clip ec = io::clip_from_scene(io::read_scene(p, by(reader)));
    REQUIRE(lc.skeleton.names == ec.skeleton.names);
    REQUIRE(lc.motion.frames == ec.motion.frames);
    CHECK(lc.warnings == ec.warnings);
    double clip_gap = 0;
    for (size_t k = 0; k < lc.motion.rotations.size(); ++k)
      clip_gap = std::max(clip_gap, (lc.motion.rotations[k] - ec.motion.rotations[k]).cwiseAbs().maxCoeff());
    CHECK(clip_gap < 2e-6);
    CHECK(lc.motion.root_positions == ec.motion.root_positions);
    for (size_t j = 0; j < lc.rig.rest_mean.size(); ++j)
      CHECK((lc.rig.rest_mean[j] - ec.rig.rest_mean[j]).cwiseAbs().maxCoeff() < 2e-6);
    // A cut: the carried matrices are trimmed with the values.
    io::LoadOptions cut;
    cut.scene.reader = reader;
    cut.from_s = 0.1;
    cut.to_s = 0.3;
    const io::Clip lcut = io::load_clip(p, cut), ecut = io::clip_from_scene(io::read_scene(p, by(reader)), cut);
    REQUIRE(lcut.motion.frames == ecut.motion.frames);
    CHECK(lcut.motion.frames < lc.motion.frames);
    double cut_gap = 0;
    for (size_t k = 0; k < lcut.motion.rotations.size(); ++k)
      cut_gap = std::max(cut_gap, (lcut.motion.rotations[k] - ecut.motion.rotations[k]).cwiseAbs().maxCoeff());
    CHECK(cut_gap < 2e-6);
    CHECK(lcut.motion.root_positions == ecut.motion.root_positions);
    // The glTF writer takes carried rotations as their channels.
    CHECK(io::format_glb(c) == io::format_glb(f));
  }
}

TEST_CASE("scene: Blender's Xia files load as matrices nearer the BVH than through Euler channels", "[io]") {
  // Blender's GLB and FBX bones carry scale keys of 1 +- 3e-7, so the Euler path decomposes matrices that are
  // rotations only to 1e-6, and near ZYX's gimbal lock that error grows (proud.glb: 9e-5); load_clip's matrices
  // are the keys' own rotations. Measured (2026-12-24): carried against Euler channels at most 1.3e-6 (normal)
  // and 9.2e-5 (proud); world positions 1.2e-5 BVH units from the BVH against 2.4e-5 through Euler channels.
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_BLENDER_EXPORTS(dir, data);
  io::SceneChoice matrices;
  matrices.euler_channels = false;
  for (const char* clip : {"normal", "proud"}) {
    const io::BvhData bvh = io::read_bvh(data + "/ganimator/Xia/" + clip + ".bvh");
    for (const char* ext : {".fbx", ".glb"}) {
      const std::string p = dir + "/" + clip + ext;
      INFO(p);
      const bool fbx = std::string(ext) == ".fbx";
      const io::BvhData e = io::read_scene(p), c = io::read_scene(p, matrices);
      const CarriedGap gap = carried_gap(e, c);
      CHECK(*std::max_element(gap.per_joint.begin(), gap.per_joint.end()) < 2e-4);
      CHECK(gap.orthonormal < 1e-13);
      const double ge = max_world_gap(e, bvh), gc = max_world_gap(c, bvh);
      INFO("world gap to the BVH: Euler channels " << ge << ", carried " << gc);
      CHECK(gc < (fbx ? 0.25 : 1e-4));
      // The FBX's gap is its key reduction's (0.12-0.16 units either way).
      const bool nearer = fbx ? std::abs(gc - ge) < 1e-4 : gc <= ge;
      CHECK(nearer);
    }
  }
}

TEST_CASE("scene: Assimp's test models load or fail with a scene message naming them, never a crash", "[io][slow]") {
  const std::string root = "/usr/share/assimp/models";
  if (!test::is_directory(root)) {
    WARN("skipped: " << root << " is missing (Debian's assimp-testmodels)");
    return;
  }
  int loaded = 0, refused = 0;
  std::vector<std::string> names;
  for (const char* sub : {"FBX", "glTF2", "Collada"})
    for (const auto& e : std::filesystem::recursive_directory_iterator(root + "/" + sub))
      if (e.is_regular_file() && io::is_scene_path(e.path().string())) names.push_back(e.path().string());
  std::sort(names.begin(), names.end());
  for (const auto& p : names) {
    INFO(p);
    try {
      const io::BvhData b = io::read_scene(p);
      CHECK(b.frames >= 1);
      CHECK_FALSE(b.skeleton.joints.empty());
      for (double v : b.values) REQUIRE(std::isfinite(v));
      ++loaded;
    } catch (const sb::Error& e) {
      CHECK_THAT(e.message(), Catch::StartsWith("[scene] " + p + ": "));
      ++refused;
    }
  }
  // The animated ones: FBX/animation_with_skeleton, FBX/huesitos, glTF2/simple_skin, two Collada files.
  CHECK(loaded >= 5);
  CHECK(refused > 20);
  const io::BvhData hues = io::read_scene(root + "/FBX/huesitos.fbx");
  CHECK(hues.skeleton.joints.size() == 9);
  CHECK(hues.frames == 40);
}

TEST_CASE("scene: the glTF reader gives the Assimp path's BvhData on written glTF and GLB files", "[io]") {
  const std::string d = test::temp_dir();
  CHECK(same_through_both(spine_gltf(d, true, "mixamorig:")));
  CHECK(same_through_both(spine_gltf(d, false, "")));
  Gltf g;
  const int hips = g.node("Hips", {0, 1, 0}, Eigen::Quaterniond::Identity());
  const int spine = g.node("Spine", {0, 0.2, 0}, about(2, 0.3), hips);
  g.child(hips, spine);
  Gltf::Track th{hips, {}, {}}, ts{spine, {}, {}};
  for (int k = 0; k < kFrames; ++k) {
    th.t.push_back({0.1 * k, 1 + 0.01 * k, 0});
    ts.r.push_back(about(0, 0.1 * k) * about(1, 0.05 * k));
  }
  g.animation("walk", {th, ts});
  CHECK(same_through_both(g.write(d + "/embedded.gltf")));
  CHECK(same_through_both(g.write_glb(d + "/embedded.glb")));
  CHECK(same_through_both(g.write(d + "/ext.gltf", "ext.bin")));
  CHECK(same_through_both(g.write_glb(d + "/ext_glb.glb", "ext_glb.bin")));
  CHECK(same_through_both(g.write(d + "/spaced.gltf", "my clip.bin", "my%20clip.bin")));
}

TEST_CASE("scene: the glTF reader gives the Assimp path's BvhData on the Xia GLBs and a Salsa GLB", "[io][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_BLENDER_EXPORTS(dir, data);
  for (const char* clip : {"normal", "proud"}) CHECK(same_through_both(dir + "/" + clip + ".glb"));
  // The 1,295-frame Salsa clip as Assimp's own glTF exporter writes it (bench/bench_bvh_parse.cpp times it).
  Assimp::Importer imp;
  const aiScene* sc = imp.ReadFile(data + "/ganimator/Joe/Salsa-Dancing-6.bvh", 0);
  REQUIRE(sc);
  const std::string out = test::temp_dir() + "/salsa.glb";
  Assimp::Exporter ex;
  REQUIRE(ex.Export(sc, "glb2", out) == AI_SUCCESS);
  CHECK(same_through_both(out));
  CHECK(io::read_scene(out).frames == 1295);
}

TEST_CASE("scene: the glTF reader gives the Assimp path's BvhData on Assimp's glTF2 samples", "[io][slow]") {
  const std::string root = "/usr/share/assimp/models/glTF2";
  if (!test::is_directory(root)) {
    WARN("skipped: " << root << " is missing (Debian's assimp-testmodels)");
    return;
  }
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root))
    if (e.is_regular_file() && io::is_scene_path(e.path().string())) names.push_back(e.path().string());
  std::sort(names.begin(), names.end());
  int both = 0;
  for (const auto& p : names) both += same_through_both(p);
  CHECK(both >= 1);  // simple_skin: the one animated sample
  const io::BvhData skin = io::read_scene(root + "/simple_skin/simple_skin.gltf");
  CHECK(skin.skeleton.joints.size() == 2);
}

TEST_CASE("scene: normalized-integer glTF rotations read as the floats they stand for", "[io]") {
  // glTF allows rotation outputs as normalized integers (here SHORT: value / 32767). The scene reader reads
  // float keys in place and decodes these once into floats (io/scene_reader.cpp, Track::set): the same
  // BvhData, bit for bit, as a file holding those floats.
  const std::string d = test::temp_dir();
  std::vector<int16_t> shorts;
  std::vector<float> times, rot, pos;
  for (int k = 0; k <= 12; ++k) {
    times.push_back(static_cast<float>(k / 30.0));
    pos.insert(pos.end(), {0.01f * static_cast<float>(k), 1.0f, 0.0f});
    const Eigen::Quaterniond q = about(2, 0.05 * k) * about(0, 0.03 * k);
    for (double c : {q.x(), q.y(), q.z(), q.w()}) {
      const auto v = static_cast<int16_t>(std::lround(c * 32767));
      shorts.push_back(v);
      rot.push_back(static_cast<float>(std::max(v / 32767.0, -1.0)));
    }
  }
  Gltf g;
  const int hips = g.node("Hips", {0, 1, 0}, Eigen::Quaterniond::Identity());
  const int spine = g.node("Spine", {0, 0.2, 0}, Eigen::Quaterniond::Identity(), hips);
  g.child(hips, spine);
  g.raw_animation("turn", {{hips, "translation", times, pos, "LINEAR"}, {spine, "rotation", times, rot, "LINEAR"}});
  const io::BvhData want = io::read_scene(g.write_glb(d + "/float.glb"), by(io::SceneReader::native));
  // The same file with Spine's rotation output (accessor 3: input and output per track) as SHORTs.
  Gltf gi = g;
  Value view = Value::object();
  view.set("buffer", 0);
  view.set("byteOffset", static_cast<int64_t>(gi.bin.size()));
  view.set("byteLength", static_cast<int64_t>(shorts.size() * 2));
  gi.bin.append(reinterpret_cast<const char*>(shorts.data()), shorts.size() * 2);
  gi.views.push(view);
  Value accessors = Value::array();
  for (size_t k = 0; k < g.accessors.size(); ++k) {
    Value a = g.accessors[k];
    if (k == 3) {
      a.set("bufferView", static_cast<int64_t>(gi.views.size() - 1));
      a.set("componentType", 5122);
      a.set("normalized", true);
    }
    accessors.push(a);
  }
  gi.accessors = accessors;
  const io::BvhData got = io::read_scene(gi.write_glb(d + "/short.glb"), by(io::SceneReader::native));
  REQUIRE(got.frames == 13);
  REQUIRE(got.skeleton.joints.size() == 2);
  CHECK(got.values == want.values);
  const int z = got.skeleton.joints[1].first_channel;  // Spine's Z angle turns 0.05 rad a frame
  CHECK(got.frame(12)[z] == Approx(0.6 / (3.14159265358979323846 / 180)).margin(0.05));
}

TEST_CASE("scene: glTF STEP and CUBICSPLINE samplers are sampled as glTF defines them", "[io]") {
  // Hips' translation is a cubic spline over two keys (0 s and 0.4 s); Spine's rotation steps at 0.2 s;
  // Head's dense LINEAR keys (k / 30 s) set the frame spacing. Assimp reads every sampler as linear between
  // key values, so its frames between keys differ: the native reader's are the glTF ones.
  const std::string d = test::temp_dir();
  Gltf g;
  const int hips = g.node("Hips", {0, 1, 0}, Eigen::Quaterniond::Identity());
  const int spine = g.node("Spine", {0, 0.2, 0}, Eigen::Quaterniond::Identity(), hips);
  g.child(hips, spine);
  const int head = g.node("Head", {0, 0.2, 0}, Eigen::Quaterniond::Identity(), spine);
  g.child(spine, head);
  std::vector<float> dense_t, dense_r;
  for (int k = 0; k <= 12; ++k) {
    dense_t.push_back(static_cast<float>(k / 30.0));
    const Eigen::Quaterniond q = about(1, 0.02 * k);
    dense_r.insert(dense_r.end(), {float(q.x()), float(q.y()), float(q.z()), float(q.w())});
  }
  const Eigen::Quaterniond s0 = about(0, 0.0), s1 = about(0, 0.5), s2 = about(0, 1.0);
  std::vector<float> step_r;
  for (const auto& q : {s0, s1, s2})
    step_r.insert(step_r.end(), {float(q.x()), float(q.y()), float(q.z()), float(q.w())});
  // in-tangent, value, out-tangent per key: out of key 0 is (1, 0, 0.5) m/s, into key 1 (0, -1, 0).
  const std::vector<float> cubic = {0, 0, 0, 0, 1, 0, 1, 0, 0.5f, 0, -1, 0, 0.4f, 1, 0, 0, 0, 0};
  g.raw_animation("moves", {{hips, "translation", {0.0f, 0.4f}, cubic, "CUBICSPLINE"},
                            {spine, "rotation", {0.0f, 0.2f, 0.4f}, step_r, "STEP"},
                            {head, "rotation", dense_t, dense_r, "LINEAR"}});
  const std::string p = g.write_glb(d + "/interp.glb");
  const io::BvhData b = io::read_scene(p, by(io::SceneReader::native));
  REQUIRE(b.frames == 13);
  const auto pos = io::bvh_world_positions(b);
  for (int t = 0; t <= 12; ++t) {
    INFO("frame " << t);
    const double s = t / 12.0, dt = 0.4, s2 = s * s, s3 = s2 * s;
    const Eigen::Vector3d v0(0, 1, 0), v1(0.4, 1, 0), out0(1, 0, 0.5), in1(0, -1, 0);
    const Eigen::Vector3d want =
        (2 * s3 - 3 * s2 + 1) * v0 + (s3 - 2 * s2 + s) * dt * out0 + (-2 * s3 + 3 * s2) * v1 + (s3 - s2) * dt * in1;
    CHECK((pos[static_cast<size_t>(t) * 3] - want).norm() < 1e-6);
    // Spine holds each key until the next: X angle 0 deg before 0.2 s (frame 6), 28.65 deg from there on.
    const io::BvhJoint& sj = b.skeleton.joints[1];
    const double x = b.frame(t)[sj.first_channel + 2];
    CHECK(x == Approx(t < 6 ? 0.0 : t < 12 ? 28.6478897565 : 57.2957795131).margin(1e-4));
  }
  // Through Assimp the same file is linear between key values: frame 3's Spine angle is halfway to key 1.
  const io::BvhData a = io::read_scene(p, by(io::SceneReader::assimp));
  CHECK(a.frame(3)[a.skeleton.joints[1].first_channel + 2] == Approx(14.3239448783).margin(1e-4));
  CHECK(a.frame(6)[0] == Approx(0.2).margin(1e-6));   // linear between 0 and 0.4
  CHECK(b.frame(6)[0] == Approx(0.25).margin(1e-6));  // 0.2 + (1/8 - 1/2 + 1/2) * 0.4 s * 1 m/s
}

namespace {

// Hips and Spine, `frames` keys: Hips moving along x, Spine turning about x.
Gltf two_joint_walk(int frames) {
  Gltf g;
  const int hips = g.node("Hips", {0, 1, 0}, Eigen::Quaterniond::Identity());
  const int spine = g.node("Spine", {0, 0.2, 0}, Eigen::Quaterniond::Identity(), hips);
  g.child(hips, spine);
  Gltf::Track th{hips, {}, {}}, ts{spine, {}, {}};
  for (int k = 0; k < frames; ++k) {
    th.t.push_back({0.1 * k, 1, 0});
    ts.r.push_back(about(0, 0.1 * k));
  }
  g.animation("walk", {th, ts});
  return g;
}

}  // namespace

TEST_CASE("scene: crafted glTF files are scene errors naming the file and the problem", "[io]") {
  const std::string d = test::temp_dir();
  Gltf g = two_joint_walk(6);
  const Value doc = g.document("");
  REQUIRE(io::read_scene(g.write_glb_doc(d + "/ok.glb", doc), by(io::SceneReader::native)).frames == 6);
  int n = 0;
  const auto refused = [&](const std::function<void(Value&)>& edit, const std::string& what) {
    Value e = doc;
    edit(e);
    const std::string p = g.write_glb_doc(d + "/bad" + std::to_string(n++) + ".glb", e);
    INFO(what);
    const std::string err = test::error_of([&] { io::read_scene(p, by(io::SceneReader::native)); });
    CHECK_THAT(err, Catch::StartsWith("[scene] " + p + ": ") && Catch::Contains(what));
  };
  const auto set = [](Value& v, const std::string& key, Value x) { v.set(key, std::move(x)); };
  const auto edit_array = [](Value& doc, const char* key, size_t i, const std::function<void(Value&)>& f) {
    Value a = doc.at(key);
    Value item = a[i];
    f(item);
    Value out = Value::array();
    for (size_t k = 0; k < a.size(); ++k) out.push(k == i ? item : a[k]);
    doc.set(key, out);
  };
  refused([&](Value& e) { edit_array(e, "accessors", 0, [&](Value& a) { set(a, "count", 100000); }); },
          "runs past its bufferView");
  refused([&](Value& e) { edit_array(e, "bufferViews", 0, [&](Value& v) { set(v, "byteOffset", 1 << 20); }); },
          "lies beyond buffer 0");
  refused([&](Value& e) { edit_array(e, "bufferViews", 1, [&](Value& v) { set(v, "byteStride", 4); }); },
          "byteStride 4 is less than an element");
  refused([&](Value& e) { edit_array(e, "accessors", 1, [&](Value& a) { set(a, "bufferView", 99); }); },
          "bufferView is 99, not an index below");
  refused([&](Value& e) { edit_array(e, "accessors", 1, [&](Value& a) { set(a, "componentType", 5125); }); },
          "componentType 5125");
  refused(
      [&](Value& e) { edit_array(e, "nodes", 0, [&](Value& nd) { set(nd, "children", Value::array({Value(7)})); }); },
      "child is 7, not an index below 2");
  refused(
      [&](Value& e) { edit_array(e, "nodes", 1, [&](Value& nd) { set(nd, "children", Value::array({Value(0)})); }); },
      "appears twice in the scene's node tree");
  refused(
      [&](Value& e) { edit_array(e, "nodes", 0, [&](Value& nd) { set(nd, "rotation", Value::array({Value(1)})); }); },
      "'rotation' is not an array of 4 numbers");
  // The first animation's first sampler with another interpolation.
  const auto first_sampler_interpolation = [&](const char* kind) {
    return [&, kind](Value& e) {
      edit_array(e, "animations", 0, [&](Value& an) {
        Value smp = an.at("samplers");
        Value s0 = smp[0];
        s0.set("interpolation", kind);
        Value out = Value::array();
        for (size_t k = 0; k < smp.size(); ++k) out.push(k == 0 ? s0 : smp[k]);
        an.set("samplers", out);
      });
    };
  };
  refused(
      [&](Value& e) {
        edit_array(e, "animations", 0, [&](Value& an) {
          Value c = an.at("channels");
          Value c0 = c[0];
          c0.set("sampler", 40);
          Value out = Value::array({c0});
          an.set("channels", out);
        });
      },
      "sampler is 40, not an index below");
  refused(first_sampler_interpolation("SMOOTH"), "interpolation 'SMOOTH'");
  refused(first_sampler_interpolation("CUBICSPLINE"), "6 key times but 6 values (18 needed)");
  refused([&](Value& e) { set(e, "scene", 3); }, "'scene' is 3, not an index below 1");
  refused([&](Value& e) { set(e, "asset", Value::object()); }, "no asset.version");
  refused(
      [&](Value& e) {
        edit_array(e, "buffers", 0, [&](Value& b) { set(b, "uri", "data:application/octet-stream;base64,@@"); });
      },
      "not base64 data");
  refused([&](Value& e) { edit_array(e, "buffers", 0, [&](Value& b) { set(b, "byteLength", 1 << 24); }); },
          "fewer than its byteLength");
  // A sparse accessor: Hips' translations with element 2 replaced by (5, 6, 7) through sparse indices and
  // values appended to the buffer.
  Gltf gs = g;
  const size_t at = gs.bin.size();
  const uint16_t idx = 2;
  const float val[3] = {5, 6, 7};
  gs.bin.append(reinterpret_cast<const char*>(&idx), 2);
  gs.bin.append(2, '\0');
  gs.bin.append(reinterpret_cast<const char*>(val), 12);
  Value sparse = gs.document("");
  Value views = sparse.at("bufferViews");
  for (size_t off : {at, at + 4}) {
    Value v = Value::object();
    v.set("buffer", 0);
    v.set("byteOffset", static_cast<int64_t>(off));
    v.set("byteLength", off == at ? 2 : 12);
    views.push(v);
  }
  sparse.set("bufferViews", views);
  edit_array(sparse, "accessors", 1, [&](Value& a) {
    Value sp = Value::object(), ix = Value::object(), vs = Value::object();
    ix.set("bufferView", static_cast<int64_t>(views.size() - 2));
    ix.set("componentType", 5123);
    vs.set("bufferView", static_cast<int64_t>(views.size() - 1));
    sp.set("count", 1);
    sp.set("indices", ix);
    sp.set("values", vs);
    a.set("sparse", sp);
  });
  const io::BvhData sb = io::read_scene(gs.write_glb_doc(d + "/sparse.glb", sparse), by(io::SceneReader::native));
  REQUIRE(sb.frames == 6);
  CHECK(Eigen::Vector3d(sb.frame(2)[0], sb.frame(2)[1], sb.frame(2)[2]) == Eigen::Vector3d(5, 6, 7));
  CHECK(Eigen::Vector3d(sb.frame(3)[0], sb.frame(3)[1], sb.frame(3)[2]).isApprox(Eigen::Vector3d(0.3, 1, 0), 1e-6));
  // A required extension the reader does not know goes to Assimp in the automatic choice (and says so);
  // the native reader alone refuses it.
  Value ext = doc;
  ext.set("extensionsRequired", Value::array({Value("EXT_unknown_motion")}));
  ext.set("extensionsUsed", Value::array({Value("EXT_unknown_motion")}));
  const std::string ep = g.write_glb_doc(d + "/ext.glb", ext);
  CHECK_THAT(test::error_of([&] { io::read_scene(ep, by(io::SceneReader::native)); }),
             Catch::Contains("it requires the extension EXT_unknown_motion, which the glTF reader leaves to Assimp"));
  io::SceneInfo info;
  try {
    io::read_scene(ep, {}, &info);
    CHECK_THAT(info.format, Catch::Contains("read by Assimp: it requires the extension EXT_unknown_motion"));
  } catch (const sb::Error& e) {
    CHECK_THAT(e.message(), Catch::StartsWith("[scene] " + ep + ": Assimp"));
  }
  refused(
      [&](Value& e) {
        edit_array(e, "accessors", 1, [&](Value& a) {
          Value sp = Value::object();
          sp.set("count", 1);
          a.set("sparse", sp);
        });
      },
      "sparse lacks a count, its indices or its values");
  // A chain of 1,100 nodes: deeper than any rig, refused before anything recurses over it.
  Gltf deep;
  int prev = deep.node("n0", {0, 0.1, 0}, Eigen::Quaterniond::Identity());
  for (int k = 1; k < 1100; ++k) {
    const int nk = deep.node("n" + std::to_string(k), {0, 0.1, 0}, Eigen::Quaterniond::Identity(), prev);
    deep.child(prev, nk);
    prev = nk;
  }
  deep.animation("a", {{0, {{0, 0, 0}, {0, 1, 0}}, {}}});
  const std::string dp = deep.write_glb(d + "/deep.glb");
  CHECK_THAT(test::error_of([&] { io::read_scene(dp); }),
             Catch::StartsWith("[scene] " + dp + ": its node tree is deeper than 1024 nodes"));
  // GLB container damage.
  const std::string ok = slurp(d + "/ok.glb");
  const auto glb_refused = [&](std::string bytes, const std::string& what) {
    const std::string p = d + "/bad" + std::to_string(n++) + ".glb";
    std::ofstream(p, std::ios::binary) << bytes;
    INFO(what);
    CHECK_THAT(test::error_of([&] { io::read_scene(p); }),
               Catch::StartsWith("[scene] " + p + ": ") && Catch::Contains(what));
  };
  glb_refused("glTF", "does not start with the 'glTF' header");
  glb_refused(ok.substr(0, ok.size() / 2), "the GLB header says");
  std::string chunk = ok;
  chunk[12] = '\xff';
  chunk[13] = '\xff';
  glb_refused(chunk, "past the end of the file");
}

TEST_CASE("scene: corrupted copies of a GLB load or fail with a scene message, never a crash", "[io]") {
  // Truncations and random byte changes of a small GLB, through the native reader: every outcome is a clip
  // or an sb::Error naming the file.
  const std::string d = test::temp_dir();
  Gltf g = two_joint_walk(8);
  const std::string ok = slurp(g.write_glb(d + "/ok.glb"));
  std::mt19937 rng(21);
  int loaded = 0, refused = 0;
  const std::string p = d + "/fuzz.glb";
  for (int trial = 0; trial < 400; ++trial) {
    std::string bytes = ok;
    if (trial < 100) {
      bytes.resize(static_cast<size_t>(rng() % ok.size()));
    } else {
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int f = 0; f < flips; ++f) bytes[rng() % bytes.size()] = static_cast<char>(rng() & 0xFF);
    }
    std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
    try {
      const io::BvhData b = io::read_scene(p, by(io::SceneReader::native));
      for (double v : b.values) REQUIRE(std::isfinite(v));
      ++loaded;
    } catch (const sb::Error& e) {
      INFO("trial " << trial);
      REQUIRE_THAT(e.message(), Catch::StartsWith("[scene] " + p + ": "));
      ++refused;
    }
  }
  CHECK(loaded > 0);
  CHECK(refused > 100);
}

TEST_CASE("cli scene: inspect an FBX, train a tiny model on the Xia FBX pair and blend", "[tools][slow]") {
  SB_REQUIRE_DATA(data);
  SB_REQUIRE_BLENDER_EXPORTS(dir, data);
  auto r = test::run_cli("inspect " + dir + "/normal.fbx");
  REQUIRE(r.rc == 0);
  CHECK_THAT(r.out, Catch::Contains("takes       1: read normal|normal (360 frames at 120 fps)") &&
                        Catch::Contains("skeletons   1: read Hips (31 joints, under 'normal')") &&
                        Catch::Contains("family      cmu31"));
  r = test::run_cli("inspect --json " + dir + "/proud.glb");
  REQUIRE(r.rc == 0);
  const Value js = io::json::parse(r.out).at("files")[0];
  CHECK(js.at("scene").at("takes").size() == 1);
  CHECK(js.at("kept_joints").size() == 31);
  r = test::run_cli("inspect --take nope " + dir + "/proud.glb");
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("no take 'nope' (--take); the file has 'proud'"));

  const std::string d = test::temp_dir();
  r = test::run_cli("train " + dir + "/normal.fbx@0:40 " + dir + "/proud.fbx@0:36 -o " + d + "/m.skb" +
                    test::kTinyTrain);
  REQUIRE(r.rc == 0);
  r = test::run_cli("blend " + d + "/m.skb --map normal:30,ramp:10,proud:30 -o " + d + "/b.bvh");
  REQUIRE(r.rc == 0);
  const io::BvhData out = io::read_bvh(d + "/b.bvh");
  CHECK(out.skeleton.joints.size() == 31);
  CHECK(out.frames == 70);
  // Written back as glTF, the blend drops onto the FBX's rig: its node names, rest orientations and size
  // (the file's numbers, though the unit rule scaled them for the model), and the BVH's world positions
  // (float32 storage of coordinates up to ~200 file units: within 1e-4 of them; measured 3.3e-5).
  const std::string seeded = "blend " + d + "/m.skb --map normal:30,ramp:10,proud:30 --seed 5 -o " + d;
  REQUIRE(test::run_cli(seeded + "/s.bvh").rc == 0);
  REQUIRE(test::run_cli(seeded + "/g.glb").rc == 0);
  const io::BvhData rig = io::read_scene(dir + "/normal.fbx"), glb = io::read_scene(d + "/g.glb");
  REQUIRE(glb.skeleton.joints.size() == rig.skeleton.joints.size());
  double rest_gap = 0;
  for (size_t j = 0; j < rig.skeleton.joints.size(); ++j) {
    CHECK(glb.skeleton.joints[j].raw_name == rig.skeleton.joints[j].raw_name);
    rest_gap = std::max(rest_gap, (glb.skeleton.joints[j].scene_rest - rig.skeleton.joints[j].scene_rest).norm());
  }
  CHECK(rest_gap < 1e-5);
  CHECK(max_world_gap(io::read_bvh(d + "/s.bvh"), glb) < 1e-4);
  CHECK(same_through_both(d + "/g.glb"));  // skelblend's own GLB: both glTF readers agree
  // A bad scene file: exit 1 naming it, nothing written.
  std::ofstream(d + "/bad.glb") << "glTF?";
  r = test::run_cli("train " + d + "/bad.glb " + dir + "/proud.fbx -o " + d + "/bad.skb" + test::kTinyTrain);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("[scene] " + d + "/bad.glb: "));
  CHECK_FALSE(std::filesystem::exists(d + "/bad.skb"));
}
