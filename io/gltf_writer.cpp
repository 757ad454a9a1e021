// The glTF 2.0 binary writer (io/gltf_writer.h). Layout: one buffer (the GLB's BIN chunk), one buffer view
// per accessor, packed back to back; every accessor is float32, so every view starts on a 4-byte boundary
// and needs no byteStride. Each accessor's min/max are the float32 values actually stored (the validator
// compares them exactly). Node i is BVH joint i (depth-first, so parents come first), End Sites follow.
// A joint's node has the BVH's rest offset as translation and no rest rotation (the BVH rest pose: a
// joint's rotation is relative to it), except the root, which carries the BVH frame -> +Y up turn; its
// animated rotation is the product of its rotation channels, its animated translation (joints with
// position channels only) the channels' values, both in metres. Quaternions keep the sign of the frame
// before, so LINEAR interpolation between frames takes the short way.
#include "io/gltf_writer.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "base/check.h"

namespace sb::io {

namespace {

using json::Value;

void put_u32(std::string& o, uint32_t v) {
  for (int b = 0; b < 4; ++b) o += static_cast<char>((v >> (8 * b)) & 0xFF);
}

// The BIN chunk being built, with the accessors and views that describe it.
struct Builder {
  std::string bin;
  Value views = Value::array(), accessors = Value::array();

  // `data`: count elements of `width` floats; returns the accessor index.
  int add(const std::vector<float>& data, int width, const char* type) {
    const size_t count = data.size() / width;
    std::vector<float> lo(width, std::numeric_limits<float>::infinity()), hi(width, -lo[0]);
    for (size_t i = 0; i < count; ++i)
      for (int c = 0; c < width; ++c) {
        lo[c] = std::min(lo[c], data[i * width + c]);
        hi[c] = std::max(hi[c], data[i * width + c]);
      }
    const size_t offset = bin.size();
    for (float f : data) {
      uint32_t bits;
      std::memcpy(&bits, &f, 4);
      put_u32(bin, bits);
    }
    Value view = Value::object();
    view.set("buffer", 0);
    view.set("byteOffset", offset);
    view.set("byteLength", data.size() * 4);
    views.push(view);
    Value acc = Value::object();
    acc.set("bufferView", views.size() - 1);
    acc.set("componentType", 5126);  // FLOAT
    acc.set("count", count);
    acc.set("type", type);
    Value mn = Value::array(), mx = Value::array();
    for (int c = 0; c < width; ++c) mn.push(static_cast<double>(lo[c])), mx.push(static_cast<double>(hi[c]));
    acc.set("min", mn);
    acc.set("max", mx);
    accessors.push(acc);
    return static_cast<int>(accessors.size() - 1);
  }
};

Value vec_value(const Eigen::Vector3d& v) {
  Value a = Value::array();
  for (int c = 0; c < 3; ++c) a.push(static_cast<double>(static_cast<float>(v[c])));
  return a;
}

}  // namespace

double gltf_metres_per_unit(const SourceRig& rig, bool metres) {
  if (metres) return 1.0;
  for (const auto& j : rig.bvh.joints)
    if (!j.scene_rest.isIdentity(0)) return 1.0;
  return rig.unit_scale;
}

bool is_glb_path(const std::string& path) {
  if (path.size() < 4) return false;
  std::string e = path.substr(path.size() - 4);
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e == ".glb";
}

std::string format_glb(const BvhData& bvh, const GltfOptions& opt) {
  if (!bvh.rotations.empty()) {  // a scene file read for loading: its rotations as channels
    BvhData e = bvh;
    fill_euler_channels(e);
    return format_glb(e, opt);
  }
  const auto& joints = bvh.skeleton.joints;
  const int J = static_cast<int>(joints.size()), F = bvh.frames;
  const double s = opt.metres_per_unit;
  SB_CHECK(J > 0 && F > 0, "[gltf] {}: a motion of {} joints and {} frames cannot be written", bvh.path, J, F);
  SB_CHECK(std::isfinite(bvh.frame_time) && bvh.frame_time > 0, "[gltf] {}: frame time {} is not positive", bvh.path,
           bvh.frame_time);
  SB_CHECK(std::isfinite(s) && s > 0, "[gltf] {}: unit {} m is not positive", bvh.path, s);
  SB_CHECK(bvh.values.size() == static_cast<size_t>(F) * bvh.skeleton.num_channels,
           "[gltf] {}: {} values for {} frames of {} channels", bvh.path, bvh.values.size(), F,
           bvh.skeleton.num_channels);
  SB_CHECK(opt.contacts.size() == static_cast<size_t>(F) * opt.contact_names.size(),
           "[gltf] {}: {} contact values for {} frames of {} contacts", bvh.path, opt.contacts.size(), F,
           opt.contact_names.size());
  // glTF's unsigned 32-bit lengths: times, J rotations and at most J translations per frame.
  const double bytes = 4.0 * F * (1 + 7.0 * J) + 1e6;
  SB_CHECK(bytes < 4.0e9, "[gltf] {}: {} frames of {} joints exceed a GLB's 4 GiB", bvh.path, F, J);
  const Eigen::Quaterniond up(opt.up);
  bool scene_rest = false;  // rest orientations from an FBX/glTF/Collada source
  for (const auto& j : joints) scene_rest = scene_rest || !j.scene_rest.isIdentity(0);

  Builder b;
  std::vector<float> times(F);
  for (int t = 0; t < F; ++t) times[t] = static_cast<float>(t * bvh.frame_time);
  const int time_acc = b.add(times, 1, "SCALAR");

  // Nodes: joints, then End Sites.
  Value nodes = Value::array();
  const auto children = bvh.skeleton.children();
  std::vector<std::vector<int>> kids(J);
  int next = J;
  for (int j = 0; j < J; ++j) {
    for (int c : children[j]) kids[j].push_back(c);
    for (size_t e = 0; e < joints[j].end_sites.size(); ++e) kids[j].push_back(next++);
  }
  for (int j = 0; j < J; ++j) {
    Value n = Value::object();
    n.set("name", joints[j].raw_name);
    if (!kids[j].empty()) {
      Value k = Value::array();
      for (int c : kids[j]) k.push(c);
      n.set("children", k);
    }
    // Rest: the BVH's offset and, for a scene source, the file's rest rotation, both in the parent's frame.
    const int p = joints[j].parent;
    const Eigen::Matrix3d Wp = p < 0 ? opt.up : Eigen::Matrix3d(joints[p].scene_rest);
    const Eigen::Vector3d offset = (p < 0 ? opt.up : Wp.transpose()) * (s * joints[j].offset);
    const Eigen::Matrix3d rest =
        p < 0 ? Eigen::Matrix3d(opt.up * joints[j].scene_rest) : Eigen::Matrix3d(Wp.transpose() * joints[j].scene_rest);
    if (!rest.isIdentity(0)) {
      Eigen::Quaterniond q(rest);
      q.normalize();
      if (q.w() < 0) q.coeffs() = -q.coeffs();
      Value qv = Value::array();
      for (double c : {q.x(), q.y(), q.z(), q.w()}) qv.push(static_cast<double>(static_cast<float>(c)));
      n.set("rotation", qv);
    }
    if (!offset.isZero(0)) n.set("translation", vec_value(offset));
    nodes.push(n);
  }
  for (int j = 0; j < J; ++j)
    for (size_t e = 0; e < joints[j].end_sites.size(); ++e) {
      Value n = Value::object();
      n.set("name", joints[j].raw_name + (e == 0 ? "_end" : "_end" + std::to_string(e + 1)));
      n.set("translation", vec_value(joints[j].scene_rest.transpose() * (s * joints[j].end_sites[e])));
      nodes.push(n);
    }

  // The animation: per joint a rotation sampler, and a translation sampler where it has position channels.
  Value samplers = Value::array(), channels = Value::array();
  const auto channel = [&](int node, const char* path, int output) {
    Value sm = Value::object();
    sm.set("input", time_acc);
    sm.set("interpolation", "LINEAR");
    sm.set("output", output);
    samplers.push(sm);
    Value tg = Value::object();
    tg.set("node", node);
    tg.set("path", path);
    Value ch = Value::object();
    ch.set("sampler", samplers.size() - 1);
    ch.set("target", tg);
    channels.push(ch);
  };
  std::vector<float> rot(static_cast<size_t>(F) * 4), pos(static_cast<size_t>(F) * 3);
  const auto store = [](float* r, Eigen::Quaterniond q, Eigen::Quaterniond& prev) {
    q.normalize();
    if (q.dot(prev) < 0) q.coeffs() = -q.coeffs();
    prev = q;
    r[0] = static_cast<float>(q.x()), r[1] = static_cast<float>(q.y());
    r[2] = static_cast<float>(q.z()), r[3] = static_cast<float>(q.w());
  };
  if (!scene_rest) {
    for (int j = 0; j < J; ++j) {
      const BvhJoint& jt = joints[j];
      Eigen::Quaterniond prev = Eigen::Quaterniond::Identity();
      for (int t = 0; t < F; ++t) {
        const Eigen::Quaterniond q(joint_local_rotation(jt, bvh.frame(t)));
        store(&rot[static_cast<size_t>(t) * 4], j == 0 ? up * q : q, prev);
      }
      channel(j, "rotation", b.add(rot, 4, "VEC4"));
      if (!jt.has_position_channels()) continue;
      for (int t = 0; t < F; ++t) {
        Eigen::Vector3d p = s * joint_local_translation(jt, bvh.frame(t));
        if (j == 0) p = opt.up * p;
        for (int c = 0; c < 3; ++c) pos[static_cast<size_t>(t) * 3 + c] = static_cast<float>(p[c]);
      }
      channel(j, "translation", b.add(pos, 3, "VEC3"));
    }
  } else {
    // The file's rest orientations W: a node's rotation is O_p^T O with O = G W (G the BVH's world
    // rotation, FK over the joints), its translation O_p^T (p - p_p), which is W_p^T times the BVH's
    // offset for joints without position channels (their channels are then constant and left out).
    std::vector<Eigen::Matrix3d> O(static_cast<size_t>(F) * J), G(J);
    std::vector<Eigen::Vector3d> P(static_cast<size_t>(F) * J);
    for (int t = 0; t < F; ++t) {
      const double* f = bvh.frame(t);
      for (int j = 0; j < J; ++j) {
        const BvhJoint& jt = joints[j];
        const Eigen::Matrix3d R = joint_local_rotation(jt, f);
        const Eigen::Vector3d tr = s * joint_local_translation(jt, f);
        const size_t i = static_cast<size_t>(t) * J + j;
        if (jt.parent < 0) {
          G[j] = opt.up * R;
          P[i] = opt.up * tr;
        } else {
          P[i] = P[static_cast<size_t>(t) * J + jt.parent] + G[jt.parent] * tr;
          G[j] = G[jt.parent] * R;
        }
        O[i] = G[j] * jt.scene_rest;
      }
    }
    for (int j = 0; j < J; ++j) {
      const BvhJoint& jt = joints[j];
      Eigen::Quaterniond prev = Eigen::Quaterniond::Identity();
      for (int t = 0; t < F; ++t) {
        const size_t i = static_cast<size_t>(t) * J + j, ip = static_cast<size_t>(t) * J + jt.parent;
        const Eigen::Matrix3d L = jt.parent < 0 ? O[i] : Eigen::Matrix3d(O[ip].transpose() * O[i]);
        store(&rot[static_cast<size_t>(t) * 4], Eigen::Quaterniond(L), prev);
      }
      channel(j, "rotation", b.add(rot, 4, "VEC4"));
      if (!jt.has_position_channels()) continue;
      for (int t = 0; t < F; ++t) {
        const size_t i = static_cast<size_t>(t) * J + j, ip = static_cast<size_t>(t) * J + jt.parent;
        const Eigen::Vector3d p = jt.parent < 0 ? P[i] : Eigen::Vector3d(O[ip].transpose() * (P[i] - P[ip]));
        for (int c = 0; c < 3; ++c) pos[static_cast<size_t>(t) * 3 + c] = static_cast<float>(p[c]);
      }
      channel(j, "translation", b.add(pos, 3, "VEC3"));
    }
  }
  Value anim = Value::object();
  anim.set("name", opt.animation);
  anim.set("channels", channels);
  anim.set("samplers", samplers);
  {
    Value ex = Value::object();
    ex.set("frames", F);
    ex.set("frame_time", bvh.frame_time);
    if (!opt.contact_names.empty()) {
      Value c = Value::object(), names = Value::array(), rows = Value::array();
      for (const auto& n : opt.contact_names) names.push(n);
      const size_t n = opt.contact_names.size();
      for (int t = 0; t < F; ++t) {
        Value row = Value::array();
        for (size_t k = 0; k < n; ++k) row.push(opt.contacts[t * n + k]);
        rows.push(row);
      }
      c.set("joints", names);
      c.set("values", rows);
      ex.set("contacts", c);
    }
    anim.set("extras", ex);
  }

  Value doc = Value::object();
  Value asset = Value::object();
  asset.set("version", "2.0");
  asset.set("generator", "skelblend " SKELBLEND_VERSION);
  if (!opt.asset_extras.is_null()) asset.set("extras", opt.asset_extras);
  doc.set("asset", asset);
  doc.set("scene", 0);
  Value scene = Value::object(), roots = Value::array();
  roots.push(0);
  scene.set("nodes", roots);
  Value scenes = Value::array();
  scenes.push(scene);
  doc.set("scenes", scenes);
  doc.set("nodes", nodes);
  Value anims = Value::array();
  anims.push(anim);
  doc.set("animations", anims);
  doc.set("accessors", b.accessors);
  doc.set("bufferViews", b.views);
  Value buffer = Value::object();
  buffer.set("byteLength", b.bin.size());
  Value buffers = Value::array();
  buffers.push(buffer);
  doc.set("buffers", buffers);

  std::string js = json::dump(doc);
  while (js.size() % 4) js += ' ';  // the JSON chunk is padded with spaces, the BIN chunk with zeros
  while (b.bin.size() % 4) b.bin += '\0';
  std::string glb;
  const size_t total = 12 + 8 + js.size() + 8 + b.bin.size();
  SB_CHECK(total < (uint64_t{1} << 32), "[gltf] {}: {} bytes exceed a GLB's 4 GiB", bvh.path, total);
  glb.reserve(total);
  put_u32(glb, 0x46546C67);  // "glTF"
  put_u32(glb, 2);
  put_u32(glb, static_cast<uint32_t>(total));
  put_u32(glb, static_cast<uint32_t>(js.size()));
  put_u32(glb, 0x4E4F534A);  // "JSON"
  glb += js;
  put_u32(glb, static_cast<uint32_t>(b.bin.size()));
  put_u32(glb, 0x004E4942);  // "BIN\0"
  glb += b.bin;
  return glb;
}

}  // namespace sb::io
