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

#include "base/check.h"
#include "base/text.h"
#include "io/bvh.h"
#include "io/clip.h"
#include "io/fk.h"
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
    std::string json = io::json::dump(document(bin_file));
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
  // A bad scene file: exit 1 naming it, nothing written.
  std::ofstream(d + "/bad.glb") << "glTF?";
  r = test::run_cli("train " + d + "/bad.glb " + dir + "/proud.fbx -o " + d + "/bad.skb" + test::kTinyTrain);
  CHECK(r.rc == 1);
  CHECK_THAT(r.err, Catch::Contains("[scene] " + d + "/bad.glb: "));
  CHECK_FALSE(std::filesystem::exists(d + "/bad.skb"));
}
