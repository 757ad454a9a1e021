// The scene reader (io/scene_reader.h). A .glb / .gltf is read by io/gltf_reader.h into the aiScene Assimp's
// glTF2 importer would make (nodes, bone names, node animations; the keys read in place from the file's accessors,
// the same values), so what follows is one code path for both;
// FBX, Collada and the glTF files that reader leaves to Assimp go through Assimp with no post-processing step:
// none is needed to read nodes and animations (the mesh steps would only cost time), and
// aiProcess_ValidateDataStructure refuses armature-only files ("No materials remaining"). FBX pivots stay as
// Assimp's helper nodes (AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, its default) and are folded here by composing
// every node's transform per frame: the same code then handles helpers, an armature above the root, scale and
// non-joint nodes between joints. Frames are sampled at the take's key spacing from its first key (linear for
// translation and scale, shortest-arc slerp for rotation between keys; glTF's STEP and CUBICSPLINE as glTF
// defines them), a frame within float rounding of a key taking that key. Speed and what it is spent on:
// docs/performance.md "Scene file loading" and docs/motion-representation.md "Parse speed"
// (bench/bench_bvh_parse.cpp).
#include "io/scene_reader.h"

#include <assimp/DefaultIOSystem.h>
#include <assimp/config.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <assimp/Importer.hpp>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <map>
#include <tuple>
#include <type_traits>

#include "base/check.h"
#include "base/text.h"
#include "io/gltf_reader.h"
#include "io/input_file.h"
#include "io/json.h"
#include "io/limits.h"
#include "io/rotations.h"

namespace sb::io {

namespace {

constexpr const char* kHelperMark = "_$AssimpFbx$_";
constexpr uint64_t kMaxSceneBytes = uint64_t{1} << 30;  // as a BVH file (io/input_file.h)
constexpr uint64_t kMaxValueBytes = uint64_t{1} << 30;  // frames x channels x 8 bytes of one take
// A scale this close to 1 is no scale for the carried rotations' direct path (scene_to_bvh): Blender writes its
// bones' unit scale as keys of 1 +- 3e-7, which would otherwise send every joint through the world transforms.
constexpr double kNearUnit = 1e-6;

std::string lower_extension(const std::string& path) {
  const auto slash = path.find_last_of('/');
  const auto dot = path.rfind('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string e = path.substr(dot);
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

Eigen::Matrix4d to_eigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d r;
  r << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3, m.d4;
  return r;
}

// A BVH-safe joint name: no whitespace or braces (the BVH writer puts names on the JOINT line).
std::string joint_name(const std::string& raw, size_t index) {
  std::string s;
  for (unsigned char c : raw) s += (c <= 0x20 || c == '{' || c == '}' || c == 0x7F) ? '_' : static_cast<char>(c);
  if (s.empty()) s = "node" + std::to_string(index);
  if (s.size() > limits::kMaxJointNameBytes) s.resize(limits::kMaxJointNameBytes);
  return s;
}

std::string strip_namespace(const std::string& n) {
  const auto p = n.rfind(':');
  return p == std::string::npos ? n : n.substr(p + 1);
}

struct Node {
  const aiNode* node = nullptr;
  int parent = -1;
  std::string name;
  int owner = -1;  // the joint a pivot helper belongs to (itself for other nodes)
  bool helper = false;
  Eigen::Vector3d t, s;  // static transform, decomposed (for channels that lack a component)
  Eigen::Quaterniond q;
  bool unit_scale = false;  // s is exactly (1, 1, 1)
  bool near_unit = false;   // s is (1, 1, 1) within kNearUnit
  double uniform = 0;       // 1 when near_unit, else s's mean when its parts agree within kNearUnit, else 0
  Eigen::Matrix4d local;
};

// One channel component's keys (0 position, 1 rotation, 2 scale): Assimp's key array, or those of the glTF
// reader, which leaves them in the file's accessors (GltfScene::Channel) and reads them with the same float
// values and times its keys would hold.
struct Keys {
  const aiVectorKey* vk = nullptr;  // position or scale keys
  const aiQuatKey* qk = nullptr;    // rotation keys
  const GltfScene::Accessor* in = nullptr;
  const GltfScene::Accessor* out = nullptr;
  bool cubic = false;  // glTF cubic spline: out holds in-tangent, value, out-tangent per key
  size_t n = 0;

  double time(size_t k) const {
    if (in) return static_cast<double>(in->f(k, 0) * 1000.f);
    return vk ? vk[k].mTime : qk[k].mTime;
  }
  aiVector3D vec(size_t k) const {
    if (!out) return vk[k].mValue;
    const size_t i = cubic ? 3 * k + 1 : k;
    return aiVector3D(out->f(i, 0), out->f(i, 1), out->f(i, 2));
  }
  aiQuaternion quat(size_t k) const {
    if (!out) return qk[k].mValue;
    const size_t i = cubic ? 3 * k + 1 : k;
    return aiQuaternion(out->f(i, 3), out->f(i, 0), out->f(i, 1), out->f(i, 2));
  }
};

Keys keys_of(const aiNodeAnim* ch, const GltfScene::Channel* gc, int component) {
  Keys k;
  if (gc && gc->times[component].n) {
    k.in = &gc->times[component];
    k.out = &gc->values[component];
    k.cubic = gc->interpolation[component] == 'C';
    k.n = k.in->n;
  } else if (component == 1) {
    k.qk = ch->mRotationKeys;
    k.n = ch->mNumRotationKeys;
  } else {
    k.vk = component == 0 ? ch->mPositionKeys : ch->mScalingKeys;
    k.n = component == 0 ? ch->mNumPositionKeys : ch->mNumScalingKeys;
  }
  return k;
}

// One channel component's keys (position, rotation or scale) as doubles, sampled at ticks: the last key
// with time <= t (key 0 before the first), and between keys by the glTF interpolation (Assimp's scenes:
// linear, shortest-arc slerp for rotations). Frames are sampled at increasing ticks, so a cursor moves
// forward a key or so a frame instead of a binary search; keys out of order (no reader writes them) keep
// the search, which gives the same key on sorted keys.
struct Track {
  // Key k's time is the double at tp + k * ts and its value the floats at vp + k * vs + off[x] (x, y, z, w):
  // Assimp's key arrays and the glTF reader's float accessors are read in place, one way, without a branch
  // per key; glTF key times are converted to doubles once per input accessor, normalized-integer rotations
  // to floats once (`store`).
  const char* tp = nullptr;
  const char* vp = nullptr;
  size_t ts = 0, vs = 0, off[4] = {0, 4, 8, 12};
  std::vector<float> store;
  size_t n = 0;
  const std::vector<double>* tangents = nullptr;  // cubic splines: per key, in then out (3 or 4 values each)
  char interpolation = 'L';
  bool unit = false;       // scale keys all exactly 1
  bool near_unit = false;  // scale keys all 1 within kNearUnit
  double constant = 0;     // scale keys: 1 when near_unit, else one uniform scale (within kNearUnit) or 0
  bool sorted = true;
  bool is_rotation = false;
  size_t at = 0;

  bool empty() const { return n == 0; }
  double time(size_t k) const {
    double t;
    std::memcpy(&t, tp + k * ts, 8);
    return t;
  }
  float value(size_t k, int x) const {
    float v;
    std::memcpy(&v, vp + k * vs + off[x], 4);
    return v;
  }
  // `time_cache`: ks's times as doubles (glTF keys), else null; `cache_sorted`: whether they are in order
  // (known once per shared input: -1 when not known).
  void set(const Keys& ks, const GltfScene::Channel* gc, int component, const double* time_cache, int cache_sorted) {
    n = ks.n;
    is_rotation = component == 1;
    if (!n) return;
    if (ks.in) {
      tp = reinterpret_cast<const char*>(time_cache);
      ts = 8;
      const GltfScene::Accessor& o = *ks.out;
      if (o.type == 5126 && o.p) {
        vp = o.p + (ks.cubic ? o.stride : 0);
        vs = o.stride * (ks.cubic ? 3 : 1);
      } else {
        const size_t m = is_rotation ? 4 : 3;
        store.resize(n * m);
        for (size_t k = 0; k < n; ++k)
          for (size_t x = 0; x < m; ++x) store[k * m + x] = o.f(ks.cubic ? 3 * k + 1 : k, x);
        vp = reinterpret_cast<const char*>(store.data());
        vs = 4 * m;
      }
    } else if (ks.qk) {
      tp = reinterpret_cast<const char*>(&ks.qk[0].mTime);
      ts = sizeof(aiQuatKey);
      vp = reinterpret_cast<const char*>(&ks.qk[0].mValue);
      vs = sizeof(aiQuatKey);
      // aiQuaternion holds w, x, y, z
      off[0] = offsetof(aiQuaternion, x), off[1] = offsetof(aiQuaternion, y), off[2] = offsetof(aiQuaternion, z);
      off[3] = offsetof(aiQuaternion, w);
    } else {
      tp = reinterpret_cast<const char*>(&ks.vk[0].mTime);
      ts = sizeof(aiVectorKey);
      vp = reinterpret_cast<const char*>(&ks.vk[0].mValue);
      vs = sizeof(aiVectorKey);
    }
    unit = near_unit = true;
    if (cache_sorted >= 0)
      sorted = cache_sorted == 1;
    else
      for (size_t k = 1; k < n; ++k)
        if (!(time(k - 1) <= time(k))) sorted = false;
    if (component != 1)
      for (size_t k = 0; k < n; ++k) {
        unit = unit && value(k, 0) == 1 && value(k, 1) == 1 && value(k, 2) == 1;
        if (component == 2)
          for (int x = 0; x < 3; ++x) near_unit = near_unit && std::abs(value(k, x) - 1.0) <= kNearUnit;
      }
    if (component == 2) {
      const double s0 = (value(0, 0) + value(0, 1) + value(0, 2)) / 3.0;
      bool same = s0 > 0;
      for (size_t k = 0; k < n && same; ++k)
        for (int x = 0; x < 3; ++x) same = same && std::abs(value(k, x) - s0) <= kNearUnit * s0;
      constant = near_unit ? 1.0 : same ? s0 : 0.0;
    }
    if (gc) interpolation = gc->interpolation[component];
    if (interpolation == 'C' && gc && gc->tangents[component].size() == n * (component == 1 ? 8 : 6))
      tangents = &gc->tangents[component];
    else if (interpolation == 'C')
      interpolation = 'L';
  }
  size_t before(double t) {
    if (!sorted || at >= n || (at > 0 && time(at) > t)) {
      size_t lo = 0, hi = n;
      while (hi - lo > 1) {
        const size_t mid = (lo + hi) / 2;
        (time(mid) <= t ? lo : hi) = mid;
      }
      return at = lo;
    }
    while (at + 1 < n && time(at + 1) <= t) ++at;
    return at;
  }
  // The weight of key i + 1 at t, 0 on a key. Frames sampled at the key spacing land on keys up to the
  // rounding of the key times: glTF stores them as float seconds (Assimp's ticks: float milliseconds), so
  // a frame within 4 float ulps of a key is that key (not a slerp 1e-7 of the way to the next one).
  double weight(size_t i, double t) const {
    if (i + 1 >= n || t <= time(i)) return 0;
    const double snap = 4.8e-7 * std::max(std::abs(t), 1.0);  // 4 * 2^-23 relative
    if (t - time(i) <= snap) return 0;
    if (time(i + 1) - t <= snap) return 1;
    const double w = (t - time(i)) / (time(i + 1) - time(i));
    return w < 1e-9 ? 0 : w > 1 - 1e-9 ? 1 : w;
  }
  Eigen::Vector4d raw(size_t k) const {
    return {value(k, 0), value(k, 1), value(k, 2), is_rotation ? value(k, 3) : 0.0};
  }
  // glTF 2.0 Appendix C: p(s) = (2s^3 - 3s^2 + 1) v_i + (s^3 - 2s^2 + s) d b_i + (-2s^3 + 3s^2) v_i+1
  // + (s^3 - s^2) d a_i+1, with d the key interval in seconds, b the out and a the in tangents.
  Eigen::Vector4d hermite(size_t i, double w) const {
    const size_t m = is_rotation ? 4 : 3;
    const double d = (time(i + 1) - time(i)) / 1000.0;  // ticks are milliseconds (glTF)
    const double s2 = w * w, s3 = s2 * w;
    Eigen::Vector4d b = Eigen::Vector4d::Zero(), a = Eigen::Vector4d::Zero();
    for (size_t x = 0; x < m; ++x) {
      b[static_cast<int>(x)] = (*tangents)[(2 * i + 1) * m + x];
      a[static_cast<int>(x)] = (*tangents)[(2 * i + 2) * m + x];
    }
    return (2 * s3 - 3 * s2 + 1) * raw(i) + (s3 - 2 * s2 + w) * d * b + (-2 * s3 + 3 * s2) * raw(i + 1) +
           (s3 - s2) * d * a;
  }
  Eigen::Vector3d vec(double t) {
    const size_t i = before(t);
    const double w = weight(i, t);
    const auto v = [&](size_t k) { return Eigen::Vector3d(value(k, 0), value(k, 1), value(k, 2)); };
    if (w == 0 || w == 1 || interpolation == 'S') return v(w == 1 ? i + 1 : i);
    if (interpolation == 'C') return hermite(i, w).head<3>();
    return v(i) * (1 - w) + v(i + 1) * w;
  }
  // quat(t)'s coefficients (x, y, z, w), except that on a key they are the key's own, not normalised
  // (rotation_of normalises).
  Eigen::Vector4d quat_coeffs(double t) {
    const size_t i = before(t);
    const double w = weight(i, t);
    if (w == 0 || w == 1 || interpolation == 'S') return raw(w == 1 ? i + 1 : i);
    return quat(t).coeffs();
  }
  Eigen::Quaterniond quat(double t) {
    const size_t i = before(t);
    const double w = weight(i, t);
    const auto q = [&](size_t k) {
      return Eigen::Quaterniond(value(k, 3), value(k, 0), value(k, 1), value(k, 2)).normalized();
    };
    if (w == 0 || w == 1 || interpolation == 'S') return q(w == 1 ? i + 1 : i);
    if (interpolation == 'C') {
      const Eigen::Vector4d h = hermite(i, w);
      return h.norm() > 1e-12 ? Eigen::Quaterniond(h).normalized() : q(i);
    }
    return q(i).slerp(w, q(i + 1));
  }
};

// The rotation matrix of the quaternion with coefficients v = (x, y, z, w) / |v| (v != 0): Eigen's
// toRotationMatrix with 2 / |v|^2 for its 2, the normalisation folded into one division. Written in place (the
// carried rotations' array is the frame loop's one large store).
void rotation_of(const Eigen::Vector4d& v, Eigen::Matrix3d& r) {
  const double s = 2.0 / v.squaredNorm();
  const double x = v[0], y = v[1], z = v[2], w = v[3];
  const double tx = s * x, ty = s * y, tz = s * z;
  const double twx = tx * w, twy = ty * w, twz = tz * w, txx = tx * x, txy = ty * x, txz = tz * x, tyy = ty * y,
               tyz = tz * y, tzz = tz * z;
  r(0, 0) = 1 - (tyy + tzz), r(0, 1) = txy - twz, r(0, 2) = txz + twy;
  r(1, 0) = txy + twz, r(1, 1) = 1 - (txx + tzz), r(1, 2) = tyz - twx;
  r(2, 0) = txz - twy, r(2, 1) = tyz + twx, r(2, 2) = 1 - (txx + tyy);
}

struct Affine {
  Eigen::Matrix3d A;
  Eigen::Vector3d t;
};

Eigen::Quaterniond quat(const aiQuaternion& q) { return Eigen::Quaterniond(q.w, q.x, q.y, q.z).normalized(); }

// The rotation of a node's world transform: exact division when its scale is uniform (nearly always),
// the SVD projection otherwise (a non-uniform scale or shear along the chain).
Eigen::Matrix3d rotation_part(const Eigen::Matrix3d& A) {
  const Eigen::Matrix3d AtA = A.transpose() * A;
  const double s2 = AtA.trace() / 3;
  if (s2 > 0 && (AtA - s2 * Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-6 * s2 && A.determinant() > 0)
    return A / std::sqrt(s2);
  return project_to_rotation(A);
}

Eigen::Matrix4d compose(const Eigen::Vector3d& t, const Eigen::Quaterniond& q, const Eigen::Vector3d& s) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 3>(0, 0) = q.toRotationMatrix() * s.asDiagonal();
  m.block<3, 1>(0, 3) = t;
  return m;
}

// The glTF input accessor whose key times finite_keys checked last: samplers share their input (Blender's
// GLBs: one per action, for every channel), so its times are checked once.
struct CheckedTimes {
  const char* p = nullptr;
  size_t stride = 0, n = 0;
};

bool finite_keys(const aiNodeAnim* ch, const GltfScene::Channel* gc, CheckedTimes& checked) {
  for (int c = 0; c < 3; ++c) {
    const Keys ks = keys_of(ch, gc, c);
    if (ks.in && ks.in->type == 5126 && ks.in->p && ks.out->type == 5126 && ks.out->p) {
      // glTF float accessors (every exporter's): the same tests on the floats in place, without a branch per key.
      const bool times_done = checked.p == ks.in->p && checked.stride == ks.in->stride && checked.n == ks.n;
      const char* tp = ks.in->p;
      const char* vp = ks.out->p + (ks.cubic ? ks.out->stride : 0);
      const size_t ts = ks.in->stride, vs = ks.out->stride * (ks.cubic ? 3 : 1), m = c == 1 ? 4 : 3;
      bool ok = true;
      if (!times_done)
        for (size_t k = 0; k < ks.n; ++k) {
          float t;
          std::memcpy(&t, tp + k * ts, 4);
          ok &= std::isfinite(static_cast<double>(t * 1000.f));
        }
      if (!ok) return false;
      checked = {ks.in->p, ks.in->stride, ks.n};
      for (size_t k = 0; k < ks.n; ++k) {
        float v[4];
        std::memcpy(v, vp + k * vs, 4 * m);
        if (c == 1) {
          const double n2 = double(v[3]) * v[3] + double(v[0]) * v[0] + double(v[1]) * v[1] + double(v[2]) * v[2];
          ok &= std::isfinite(n2) && n2 >= 1e-12;
        } else {
          ok &= std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
        }
      }
      if (!ok) return false;
      continue;
    }
    for (size_t k = 0; k < ks.n; ++k) {
      if (!std::isfinite(ks.time(k))) return false;
      if (c == 1) {
        const aiQuaternion v = ks.quat(k);
        const double n2 = double(v.w) * v.w + double(v.x) * v.x + double(v.y) * v.y + double(v.z) * v.z;
        if (!std::isfinite(n2) || n2 < 1e-12) return false;
      } else {
        const aiVector3D v = ks.vec(k);
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) return false;
      }
    }
  }
  return true;
}

// Whether a channel's keys change over the take (tolerances far below anything visible). A key equal to the
// first is no change (a still joint's keys all are), without the lengths' square roots or the angle's atan2.
bool channel_varies(const aiNodeAnim* ch, const GltfScene::Channel* gc) {
  for (int c = 0; c < 3; ++c) {
    const Keys ks = keys_of(ch, gc, c);
    if (ks.n < 2) continue;
    // The exact tests (angularDistance's atan2, the float Length's root) only where a cheap one cannot tell:
    // the angle from the normalised dot product (angle = 2 acos d: 1 - d above 2e-11 is an angle above 1.26e-5,
    // below 5e-12 one below 6.4e-6), the length from its square (1e-5 relative margins, far beyond the float
    // root's rounding).
    if (c == 1) {
      const aiQuaternion q0 = ks.quat(0);
      const double n0 = double(q0.w) * q0.w + double(q0.x) * q0.x + double(q0.y) * q0.y + double(q0.z) * q0.z;
      for (size_t k = 1; k < ks.n; ++k) {
        const aiQuaternion q = ks.quat(k);
        if (q == q0) continue;
        const double n = double(q.w) * q.w + double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z;
        const double d = std::abs(double(q.w) * q0.w + double(q.x) * q0.x + double(q.y) * q0.y + double(q.z) * q0.z) /
                         std::sqrt(n * n0);
        if (1 - d > 2e-11) return true;
        if (1 - d < 5e-12) continue;
        if (quat(q).angularDistance(quat(q0)) > 1e-5) return true;
      }
    } else {
      const aiVector3D v0 = ks.vec(0);
      const double limit = 1e-5 * (1 + v0.Length()), limit2 = limit * limit;
      for (size_t k = 1; k < ks.n; ++k) {
        const aiVector3D v = ks.vec(k);
        if (v == v0) continue;
        const aiVector3D d = v - v0;
        const double d2 = d.SquareLength();
        if (d2 > limit2 * (1 + 1e-5)) return true;
        if (d2 < limit2 * (1 - 1e-5)) continue;
        if (d.Length() > limit) return true;
      }
    }
  }
  return false;
}

template <class T>
bool metadata(const aiScene* sc, const char* key, T& out) {
  return sc->mMetaData && sc->mMetaData->Get(key, out);
}

// FBX: the file's axis system (GlobalSettings, which Assimp leaves as metadata) -> +Y up, +Z front, +X
// right; its unit (UnitScaleFactor: centimetres per unit) -> metres. Other formats: Assimp's scene is
// already +Y up (glTF by definition; Collada's up axis and unit are applied to its root node).
void fbx_frame(const aiScene* sc, const std::string& path, Eigen::Matrix3d& M, double& metres, SceneInfo& info) {
  int up = 1, up_sign = 1, front = 2, front_sign = 1, coord = 0, coord_sign = 1;
  if (!metadata(sc, "UpAxis", up)) return;
  metadata(sc, "UpAxisSign", up_sign);
  metadata(sc, "FrontAxis", front);
  metadata(sc, "FrontAxisSign", front_sign);
  metadata(sc, "CoordAxis", coord);
  metadata(sc, "CoordAxisSign", coord_sign);
  double unit = 1.0;
  float unit_f = 1.0f;
  if (sc->mMetaData->Get("UnitScaleFactor", unit_f))
    unit = unit_f;
  else
    metadata(sc, "UnitScaleFactor", unit);
  SB_CHECK(std::isfinite(unit) && unit > 0 && unit < 1e9, "[scene] {}: UnitScaleFactor {} is not a unit", path, unit);
  metres = unit / 100.0;
  info.units = fmt::format("{:g} cm per unit (FBX UnitScaleFactor): x{:g} to metres", unit, metres);
  const auto axis_ok = [](int a) { return a >= 0 && a <= 2; };
  if (!axis_ok(up) || !axis_ok(front) || !axis_ok(coord) || up == front || up == coord || front == coord) {
    info.axes = "+Y up (the file's axis settings are inconsistent and were ignored)";
    return;
  }
  // Columns: the file's right, up and front directions in its own coordinates; M maps them to x, y, z.
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  F(coord, 0) = coord_sign < 0 ? -1 : 1;
  F(up, 1) = up_sign < 0 ? -1 : 1;
  F(front, 2) = front_sign < 0 ? -1 : 1;
  if (F.determinant() < 0) F.col(2) = -F.col(2);  // a left-handed declaration: keep the rotation part
  M = F.transpose();
  const char* names = "XYZ";
  info.axes = M.isIdentity()
                  ? std::string("+Y up (the file's axes)")
                  : fmt::format("turned to +Y up from the file's {}{} up", up_sign < 0 ? '-' : '+', names[up]);
}

struct Skeleton {
  int root = -1;
  std::string name, above;  // root joint's name; the node above it (armature), if any
  std::vector<int> joints;  // node indices, depth-first
  std::vector<int> end_sites;
};

// The files a scene read from memory names (a glTF's buffer files) are opened next to the scene file,
// not in the working directory, and by their percent-decoded name when the name as written is not there.
class BesideIOSystem : public Assimp::DefaultIOSystem {
 public:
  explicit BesideIOSystem(std::string dir) : dir_(std::move(dir)) {}
  bool Exists(const char* file) const override {
    return DefaultIOSystem::Exists(resolve(file).c_str()) ||
           DefaultIOSystem::Exists(resolve(text::percent_decoded(file)).c_str());
  }
  Assimp::IOStream* Open(const char* file, const char* mode = "rb") override {
    Assimp::IOStream* s = DefaultIOSystem::Open(resolve(file).c_str(), mode);
    return s ? s : DefaultIOSystem::Open(resolve(text::percent_decoded(file)).c_str(), mode);
  }

 private:
  std::string resolve(const std::string& f) const { return f.empty() || f[0] == '/' ? f : dir_ + f; }
  std::string dir_;
};

// The buffer files a glTF's JSON names (buffers with a URI that is not a data: URI), next to the file:
// each must open, or the error names the glTF, the buffer and the file (Assimp would say "could not open
// referenced file" without the directory it looked in, or for a GLB read from memory, "buffer view out of
// range"). JSON that the strict reader refuses is left to Assimp and its message. Returns whether any
// buffer is external (a GLB without a BIN chunk then goes to Assimp as its JSON).
bool check_gltf_buffers(const std::string& path, const std::string& json_text) {
  if (json_text.find("\"uri\"") == std::string::npos) return false;  // Blender's GLBs: no URI at all
  json::Value doc;
  try {
    doc = json::parse(json_text);
  } catch (const sb::Error&) {
    return false;
  }
  const json::Value* buffers = doc.is_object() ? doc.find("buffers") : nullptr;
  if (!buffers || !buffers->is_array()) return false;
  const auto slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
  bool external = false;
  for (size_t i = 0; i < buffers->size(); ++i) {
    const json::Value* uri = (*buffers)[i].is_object() ? (*buffers)[i].find("uri") : nullptr;
    if (!uri || !uri->is_string()) continue;
    const std::string& u = uri->as_string();
    if (u.rfind("data:", 0) == 0 || u.find("://") != std::string::npos) continue;
    external = true;
    const std::string name = text::percent_decoded(u);
    const std::string file = !name.empty() && name[0] == '/' ? name : dir + name;
    try {
      InputFile check(file, kMaxSceneBytes, "scene", "a glTF buffer");
    } catch (const sb::Error& e) {
      std::string why = e.message();  // "[scene] FILE: cannot open: No such file or directory"
      if (why.rfind("[scene] ", 0) == 0) why = why.substr(8);
      SB_FAIL("[scene] {}: buffer {} is the file '{}', which cannot be read: {}", path, i, u, why);
    }
  }
  return external;
}

// The JSON chunk of a GLB (the first chunk; empty when the header is not a GLB's), and whether a BIN
// chunk follows it.
std::string glb_json(const std::string& bytes, bool& has_bin) {
  const auto u32 = [&](size_t at) {
    uint32_t v = 0;
    for (int k = 3; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(bytes[at + k]);
    return v;
  };
  has_bin = false;
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0 || u32(16) != 0x4E4F534Au) return {};
  const uint64_t n = u32(12);
  if (n > bytes.size() - 20) return {};
  has_bin = bytes.size() - 20 - n >= 8 && u32(20 + n + 4) == 0x004E4942u;
  return bytes.substr(20, n);
}

// The scene through Assimp: `importer` owns it.
const aiScene* assimp_scene(const std::string& path, const std::string& ext, Assimp::Importer& importer) {
  // The input checks every clip gets (regular file, size bound, a FIFO refused), before Assimp opens it.
  // FBX, GLB and .gltf files are read once here and handed to Assimp from memory; the files a glTF names
  // (buffers, checked first by check_gltf_buffers) are opened next to it by BesideIOSystem. A .dae may
  // name files too and is opened by Assimp itself, as is an empty file, for Assimp's message.
  std::string bytes, hint = ext.empty() ? std::string() : ext.substr(1);
  if (ext == ".fbx" || ext == ".glb") {
    bytes = read_input_file(path, kMaxSceneBytes, "scene", "a scene file");
    bool has_bin = false;
    std::string json_chunk = ext == ".glb" ? glb_json(bytes, has_bin) : std::string();
    // Assimp 5.2 takes a GLB's buffer 0 for its BIN chunk even when it names a file: a GLB without a BIN
    // chunk is its JSON, a .gltf, to Assimp.
    if (check_gltf_buffers(path, json_chunk) && !has_bin) bytes = std::move(json_chunk), hint = "gltf";
  } else if (ext == ".gltf") {
    bytes = read_input_file(path, kMaxSceneBytes, "scene", "a scene file");
    check_gltf_buffers(path, bytes);
  } else {
    InputFile check(path, kMaxSceneBytes, "scene", "a scene file");
  }
  const bool in_memory = !bytes.empty();
  const auto slash = path.find_last_of('/');
  if (in_memory) importer.SetIOHandler(new BesideIOSystem(slash == std::string::npos ? "" : path.substr(0, slash + 1)));
  // No post-processing (see the file comment). Dummy skeleton meshes are of no use here, nor FBX
  // materials, textures, lights, cameras and extra geometry layers (their nodes stay in the hierarchy;
  // skin weights stay: mesh bones are joint candidates).
  importer.SetPropertyBool(AI_CONFIG_IMPORT_NO_SKELETON_MESHES, true);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_MATERIALS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_TEXTURES, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_LIGHTS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_CAMERAS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_ALL_GEOMETRY_LAYERS, false);
  const aiScene* sc =
      in_memory ? importer.ReadFileFromMemory(bytes.data(), bytes.size(), 0, hint.c_str()) : importer.ReadFile(path, 0);
  if (!sc || !sc->mRootNode) {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "no scene";
    SB_FAIL("[scene] {}: Assimp cannot read it: {}", path, why);
  }
  return sc;
}

BvhData scene_to_bvh(const aiScene* sc, const GltfScene* gltf, const std::string& path, const std::string& ext,
                     const SceneChoice& choice, SceneInfo& info);

}  // namespace

bool is_scene_path(const std::string& path) {
  const std::string e = lower_extension(path);
  return e == ".fbx" || e == ".gltf" || e == ".glb" || e == ".dae";
}

BvhData read_scene(const std::string& path, const SceneChoice& choice, SceneInfo* info_out) {
  SceneInfo info;
  const std::string ext = lower_extension(path);
  BvhData b;
  bool done = false;
  std::string why;
  if ((ext == ".glb" || ext == ".gltf") && choice.reader != SceneReader::assimp) {
    const std::string bytes = read_input_file(path, kMaxSceneBytes, "scene", "a scene file");
    const GltfScene g = read_gltf_scene(path, bytes, ext == ".glb", &why);
    if (g.scene) {
      info.format = ext.substr(1) + " (skelblend's glTF 2.0 reader)";
      b = scene_to_bvh(g.scene.get(), &g, path, ext, choice, info);
      done = true;
    } else {
      SB_CHECK(choice.reader != SceneReader::native, "[scene] {}: {}, which the glTF reader leaves to Assimp", path,
               why);
    }
  }
  if (!done) {
    Assimp::Importer importer;
    const aiScene* sc = assimp_scene(path, ext, importer);
    aiString fmt_name;
    if (sc->mMetaData && sc->mMetaData->Get("SourceAsset_Format", fmt_name)) info.format = fmt_name.C_Str();
    if (!why.empty()) info.format += " (read by Assimp: " + why + ")";
    b = scene_to_bvh(sc, nullptr, path, ext, choice, info);
  }
  if (info_out) *info_out = std::move(info);
  return b;
}

namespace {

BvhData scene_to_bvh(const aiScene* sc, const GltfScene* gltf, const std::string& path, const std::string& ext,
                     const SceneChoice& choice, SceneInfo& info) {
  Eigen::Matrix3d M;
  double metres = 1.0;
  M.setIdentity();
  info.units = "metres (the file's unit)";
  info.axes = "+Y up (the file's axes)";
  if (ext == ".fbx") fbx_frame(sc, path, M, metres, info);

  // Nodes, depth first (children in file order), with parents.
  std::vector<Node> nodes;
  {
    std::vector<std::pair<const aiNode*, int>> stack{{sc->mRootNode, -1}};
    while (!stack.empty()) {
      auto [n, parent] = stack.back();
      stack.pop_back();
      SB_CHECK(nodes.size() < static_cast<size_t>(limits::kMaxSourceJoints) * 4, "[scene] {}: more than {} nodes", path,
               limits::kMaxSourceJoints * 4);
      Node nd;
      nd.node = n;
      nd.parent = parent;
      nd.name = n->mName.C_Str();
      nd.local = to_eigen(n->mTransformation);
      SB_CHECK(nd.local.allFinite(), "[scene] {}: node '{}' has a non-finite transform", path, nd.name);
      aiVector3D s, t;
      aiQuaternion q;
      n->mTransformation.Decompose(s, q, t);
      nd.t = {t.x, t.y, t.z};
      nd.s = {s.x, s.y, s.z};
      nd.q = Eigen::Quaterniond(q.w, q.x, q.y, q.z);
      nd.q = nd.q.norm() > 1e-12 ? nd.q.normalized() : Eigen::Quaterniond::Identity();
      nd.unit_scale = nd.s == Eigen::Vector3d::Ones();
      nd.near_unit = (nd.s - Eigen::Vector3d::Ones()).cwiseAbs().maxCoeff() <= kNearUnit;
      const double mean = nd.s.sum() / 3;
      nd.uniform = nd.near_unit                                                             ? 1.0
                   : mean > 0 && (nd.s.array() - mean).abs().maxCoeff() <= kNearUnit * mean ? mean
                                                                                            : 0.0;
      // In double from its parts (a float matrix's rotation is orthonormal only to ~1e-7), as animated nodes are.
      if (nd.s.allFinite() && nd.s.minCoeff() > 0) nd.local = compose(nd.t, nd.q, nd.s);
      const int me = static_cast<int>(nodes.size());
      nodes.push_back(nd);
      for (unsigned c = n->mNumChildren; c-- > 0;) stack.push_back({n->mChildren[c], me});
    }
  }
  const int N = static_cast<int>(nodes.size());
  std::map<std::string, int> by_name;
  for (int i = N; i-- > 0;) by_name[nodes[i].name] = i;  // the first node of a name wins
  // Pivot helpers: "X_$AssimpFbx$_PreRotation" belongs to X, the first node of that name below it.
  for (int i = 0; i < N; ++i) {
    nodes[i].owner = i;
    const auto at = nodes[i].name.find(kHelperMark);
    if (at == std::string::npos) continue;
    nodes[i].helper = true;
    const auto it = by_name.find(nodes[i].name.substr(0, at));
    if (it != by_name.end() && it->second > i) nodes[i].owner = it->second;
  }
  const auto below = [&](int a, int d) {  // d is a or below a
    for (; d >= 0; d = nodes[d].parent)
      if (d == a) return true;
    return false;
  };

  // Takes: the animations with node channels.
  std::vector<int> takes;
  std::vector<std::string> take_names;
  for (unsigned a = 0; a < sc->mNumAnimations; ++a) {
    const aiAnimation* A = sc->mAnimations[a];
    if (!A || A->mNumChannels == 0) continue;
    takes.push_back(static_cast<int>(a));
    std::string nm = A->mName.C_Str();
    if (nm.empty()) nm = "take" + std::to_string(a);
    take_names.push_back(nm);
  }
  SB_CHECK(sc->mNumAnimations > 0, "[scene] {}: holds no animation, so no motion to read", path);
  SB_CHECK(!takes.empty(), "[scene] {}: its {} animation{} move no nodes (mesh or morph animation only), so no motion",
           path, sc->mNumAnimations, sc->mNumAnimations == 1 ? "" : "s");
  int ti = 0;
  if (!choice.take.empty()) {
    ti = -1;
    for (size_t k = 0; k < takes.size() && ti < 0; ++k) {
      const std::string& nm = take_names[k];
      const auto bar = nm.rfind('|');
      if (nm == choice.take || (bar != std::string::npos && nm.substr(bar + 1) == choice.take) ||
          std::to_string(k) == choice.take)
        ti = static_cast<int>(k);
    }
    std::string all;
    for (const auto& nm : take_names) all += (all.empty() ? "'" : ", '") + nm + "'";
    SB_CHECK(ti >= 0, "[scene] {}: no take '{}' (--take); the file has {}", path, choice.take, all);
  }
  const aiAnimation* anim = sc->mAnimations[takes[ti]];
  std::vector<const aiNodeAnim*> channel(N, nullptr);
  std::vector<const GltfScene::Channel*> gltf_channel(N, nullptr);  // interpolation and tangents (glTF)
  CheckedTimes checked_times;
  for (unsigned c = 0; c < anim->mNumChannels; ++c) {
    const aiNodeAnim* ch = anim->mChannels[c];
    if (!ch) continue;
    const auto it = by_name.find(ch->mNodeName.C_Str());
    if (it == by_name.end()) continue;  // a channel of no node: Assimp keeps such, nothing moves
    const GltfScene::Channel* gc = gltf ? &gltf->channels[static_cast<size_t>(takes[ti])][c] : nullptr;
    SB_CHECK(finite_keys(ch, gc, checked_times), "[scene] {}: take '{}' has a non-finite or zero key for node '{}'",
             path, take_names[ti], ch->mNodeName.C_Str());
    channel[it->second] = ch;
    gltf_channel[it->second] = gc;
  }

  // Joint candidates: nodes the take moves (a helper's motion is its joint's) and bones of skinned meshes.
  std::vector<char> cand(N, 0), bone(N, 0), varies(N, 0);
  for (int i = 0; i < N; ++i)
    if (channel[i]) {
      cand[nodes[i].owner] = 1;
      if (channel_varies(channel[i], gltf_channel[i])) varies[nodes[i].owner] = 1;
    }
  for (unsigned m = 0; m < sc->mNumMeshes; ++m) {
    const aiMesh* mesh = sc->mMeshes[m];
    for (unsigned b = 0; mesh && b < mesh->mNumBones; ++b) {
      const auto it = by_name.find(mesh->mBones[b]->mName.C_Str());
      if (it != by_name.end()) cand[nodes[it->second].owner] = bone[nodes[it->second].owner] = 1;
    }
  }
  for (int i = 0; i < N; ++i)
    if (nodes[i].helper) cand[i] = 0;
  // Skeletons: each top-most candidate with the candidates below it and the nodes between them.
  std::vector<Skeleton> skeletons;
  std::vector<int> top_of(N, -1);
  for (int i = 0; i < N; ++i) {
    if (!cand[i]) continue;
    int top = i;
    for (int a = nodes[i].parent; a >= 0; a = nodes[a].parent)
      if (cand[a]) top = a;
    top_of[i] = top;
  }
  for (int r = 0; r < N; ++r) {
    if (top_of[r] != r) continue;
    std::vector<char> in(N, 0);
    for (int i = 0; i < N; ++i)
      if (top_of[i] == r)
        for (int a = i; a != r && a >= 0; a = nodes[a].parent) in[a] = !nodes[a].helper;
    in[r] = 1;
    int root = r;
    std::string above;
    // A static node with one branch of joints below it (the armature object) is part of the world frame.
    for (;;) {
      if (varies[root] || bone[root]) break;
      int only = -1, count = 0;
      for (int i = root + 1; i < N; ++i) {
        if (!in[i] || !below(root, i)) continue;
        int p = nodes[i].parent;
        while (p != root && !in[p]) p = nodes[p].parent;
        if (p == root) only = i, ++count;
      }
      if (count != 1) break;
      above = nodes[root].name;
      in[root] = 0;
      root = only;
    }
    Skeleton s;
    s.root = root;
    s.name = nodes[root].name;
    if (above.empty() && nodes[root].parent > 0) above = nodes[nodes[root].parent].name;  // not the scene root
    s.above = above;
    for (int i = root; i < N; ++i)
      if (in[i] && below(root, i)) s.joints.push_back(i);
    // Leaves without meshes below a joint are its End Sites (a BVH's joints end in those).
    for (int i = root + 1; i < N; ++i) {
      const aiNode* n = nodes[i].node;
      if (in[i] || nodes[i].helper || n->mNumChildren || n->mNumMeshes || !below(root, i)) continue;
      int p = nodes[i].parent;
      while (p >= 0 && nodes[p].helper) p = nodes[p].parent;
      if (p >= 0 && in[p]) s.end_sites.push_back(i);
    }
    skeletons.push_back(std::move(s));
  }
  SB_CHECK(!skeletons.empty(), "[scene] {}: take '{}' moves no node of the scene", path, take_names[ti]);
  for (const auto& s : skeletons)
    info.skeletons.push_back(
        fmt::format("{} ({} joints{})", s.name, s.joints.size(), s.above.empty() ? "" : ", under '" + s.above + "'"));
  size_t si = 0;
  if (!choice.skeleton.empty()) {
    si = skeletons.size();
    for (size_t k = 0; k < skeletons.size() && si == skeletons.size(); ++k)
      if (skeletons[k].name == choice.skeleton || strip_namespace(skeletons[k].name) == choice.skeleton ||
          (!skeletons[k].above.empty() && skeletons[k].above == choice.skeleton))
        si = k;
    std::string all;
    for (const auto& s : info.skeletons) all += (all.empty() ? "" : ", ") + s;
    SB_CHECK(si < skeletons.size(), "[scene] {}: no skeleton '{}' (--skeleton) in take '{}'; the file has {}", path,
             choice.skeleton, take_names[ti], all);
  } else {
    for (size_t k = 1; k < skeletons.size(); ++k)
      if (skeletons[k].joints.size() > skeletons[si].joints.size()) si = k;
  }
  const Skeleton& sk = skeletons[si];
  SB_CHECK(sk.joints.size() <= static_cast<size_t>(limits::kMaxSourceJoints), "[scene] {}: {} joints, at most {}", path,
           sk.joints.size(), limits::kMaxSourceJoints);
  info.skeleton = info.skeletons[si];

  // Frame times: the spacing of the densest channel's keys (median), from the first key to the last.
  std::vector<char> moves(N, 0);  // nodes whose transforms the skeleton's world transforms depend on
  for (int j : sk.joints)
    for (int a = j; a >= 0 && !moves[a]; a = nodes[a].parent) moves[a] = 1;
  double t0 = INFINITY, t1 = -INFINITY, spacing = 0;
  unsigned densest = 0;
  for (int i = 0; i < N; ++i) {
    const aiNodeAnim* ch = channel[i];
    if (!ch || !moves[i]) continue;
    for (int c = 0; c < 3; ++c) {
      const Keys ks = keys_of(ch, gltf_channel[i], c);
      const unsigned n = static_cast<unsigned>(ks.n);
      if (!n) continue;
      t0 = std::min(t0, ks.time(0));
      t1 = std::max(t1, ks.time(n - 1));
      if (n <= densest || n < 2) continue;
      std::vector<double> d;
      for (unsigned k = 1; k < n; ++k) d.push_back(ks.time(k) - ks.time(k - 1));
      std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
      if (d[d.size() / 2] > 0) densest = n, spacing = d[d.size() / 2];
    }
  }
  const double tps = anim->mTicksPerSecond > 0 && std::isfinite(anim->mTicksPerSecond) ? anim->mTicksPerSecond : 25.0;
  if (!std::isfinite(t0)) t0 = t1 = 0;  // no keys on the skeleton: its rest pose, one frame
  // Sparse keys (a few poses seconds apart) are sampled at 30 fps, keys closer than 1 ms at 1000 fps.
  double dt = spacing > 0 ? spacing / tps : 1.0 / 30;
  if (dt > 1.0 / 24) dt = 1.0 / 30;
  dt = std::max(dt, 1e-3);
  // Key times stored as float milliseconds (glTF) put 120 fps at 120.00005: a whole rate within 1e-5 is meant.
  if (std::abs(1 / dt - std::round(1 / dt)) < 1e-5 / dt) dt = 1 / std::round(1 / dt);
  const double frames_d = std::floor((t1 - t0) / tps / dt + 0.5) + 1;
  const int channels = 6 + 3 * static_cast<int>(sk.joints.size() - 1);
  SB_CHECK(std::isfinite(frames_d) && frames_d * channels * 8 <= static_cast<double>(kMaxValueBytes),
           "[scene] {}: take '{}' is {:.0f} frames of {} channels, more than a clip may hold", path, take_names[ti],
           frames_d, channels);
  const int F = static_cast<int>(frames_d);
  info.take = fmt::format("{} ({} frames at {:.4g} fps)", take_names[ti], F, 1.0 / dt);
  for (size_t k = 0; k < takes.size(); ++k) info.takes.push_back(take_names[k]);

  // World transforms per frame of the nodes that matter, in metres and +Y up; rest pose from the nodes.
  // Each animated node's keys become doubles once (rotations normalised once, not per frame), static
  // nodes keep their composed local transform, and transforms compose as 3x3 + translation (a 4x4
  // product's last row is constant).
  const int J = static_cast<int>(sk.joints.size());
  std::vector<Affine> G(N), local(N);
  std::vector<Eigen::Vector3d> P(J), rest_p(J);
  std::vector<Eigen::Matrix3d> O(J), rest_o(J);
  std::vector<std::array<Track, 3>> track(N);  // position, rotation, scale
  struct Times {
    std::vector<double> t;
    bool sorted = true;
  };
  std::map<std::tuple<const char*, size_t, size_t>, Times> time_cache;
  for (int i = 0; i < N; ++i) {
    local[i] = {nodes[i].local.block<3, 3>(0, 0), nodes[i].local.block<3, 1>(0, 3)};
    if (const aiNodeAnim* ch = channel[i]) {
      if (!moves[i]) continue;
      const GltfScene::Channel* gc = gltf_channel[i];
      for (int c = 0; c < 3; ++c) {
        const Keys ks = keys_of(ch, gc, c);
        const double* cache = nullptr;
        int cache_sorted = -1;
        if (ks.in) {  // samplers often share their input (Blender's: one per action)
          Times& v = time_cache[std::make_tuple(ks.in->p, ks.in->stride, ks.n)];
          if (v.t.empty()) {
            for (size_t k = 0; k < ks.n; ++k) v.t.push_back(ks.time(k));
            for (size_t k = 1; k < ks.n; ++k)
              if (!(v.t[k - 1] <= v.t[k])) v.sorted = false;
          }
          cache = v.t.data();
          cache_sorted = v.sorted ? 1 : 0;
        }
        track[i][static_cast<size_t>(c)].set(ks, gc, c, cache, cache_sorted);
      }
    }
  }
  const bool frame_identity = M.isIdentity() && metres == 1.0;
  // A node whose chain up to the scene root has unit scales only has a rotation (from normalised
  // quaternions) as its world 3x3, which rotation_part would only divide by 1 +- 1e-16.
  std::vector<char> rigid(N, 0);
  // `need`: the nodes whose world transforms are composed (every node that moves for the rest pose and the Euler
  // channels; with carried rotations, only the chains that the direct path below does not cover).
  std::vector<char> need = moves;
  const auto world = [&](double tick, std::vector<Eigen::Vector3d>& pos, std::vector<Eigen::Matrix3d>& rot, bool rest) {
    for (int i = 0; i < N; ++i) {
      if (!need[i]) continue;
      const Affine* L = &local[i];
      Affine animated;
      const int p = nodes[i].parent;
      const bool animated_node = !rest && channel[i];
      rigid[i] =
          (animated_node && !track[i][2].empty() ? track[i][2].unit : nodes[i].unit_scale) && (p < 0 || rigid[p]);
      if (animated_node) {
        const Eigen::Vector3d t = track[i][0].empty() ? nodes[i].t : track[i][0].vec(tick);
        const Eigen::Quaterniond q = track[i][1].empty() ? nodes[i].q : track[i][1].quat(tick);
        if (track[i][2].empty() ? nodes[i].unit_scale : track[i][2].unit)
          animated.A = q.toRotationMatrix();
        else
          animated.A = q.toRotationMatrix() * (track[i][2].empty() ? nodes[i].s : track[i][2].vec(tick)).asDiagonal();
        animated.t = t;
        L = &animated;
      }
      if (p >= 0) {
        G[i].A.noalias() = G[p].A * L->A;
        G[i].t.noalias() = G[p].A * L->t;
        G[i].t += G[p].t;
      } else {
        G[i] = *L;
      }
    }
    for (int k = 0; k < J; ++k) {
      if (!need[sk.joints[k]]) continue;
      const Affine& g = G[sk.joints[k]];
      const bool r = rigid[sk.joints[k]];
      if (frame_identity) {
        pos[k] = g.t;
        rot[k] = r ? g.A : rotation_part(g.A);
      } else {
        pos[k] = metres * (M * g.t);
        rot[k] = M * (r ? g.A : rotation_part(g.A));
      }
    }
  };
  world(0, rest_p, rest_o, true);

  BvhData b;
  b.path = path;
  std::vector<int> joint_of(N, -1);
  for (int k = 0; k < J; ++k) joint_of[sk.joints[k]] = k;
  for (int k = 0; k < J; ++k) {
    const int n = sk.joints[k];
    BvhJoint j;
    j.raw_name = joint_name(nodes[n].name, n);
    j.name = strip_namespace(j.raw_name);
    if (k > 0) {
      int p = nodes[n].parent;
      while (joint_of[p] < 0) p = nodes[p].parent;
      j.parent = joint_of[p];
      j.offset = rest_p[k] - rest_p[j.parent];
    } else {
      j.offset = rest_p[0];
      j.channels = {ChannelType::Xposition, ChannelType::Yposition, ChannelType::Zposition};
    }
    for (auto c : {ChannelType::Zrotation, ChannelType::Yrotation, ChannelType::Xrotation}) j.channels.push_back(c);
    j.scene_rest = Eigen::Quaterniond(rest_o[k]).normalized().toRotationMatrix();
    SB_CHECK(j.offset.allFinite() && j.offset.cwiseAbs().maxCoeff() <= limits::kMaxMagnitude,
             "[scene] {}: joint '{}' has an offset beyond {:g} m", path, j.raw_name, limits::kMaxMagnitude);
    b.skeleton.joints.push_back(std::move(j));
  }
  // Names must tell joints apart (families and --joints match them): later duplicates get a suffix.
  for (int k = 0; k < J; ++k)
    for (int m = 0, n = 2; m < k; ++m)
      if (b.skeleton.joints[m].name == b.skeleton.joints[k].name) {
        b.skeleton.joints[k].raw_name += "_" + std::to_string(n++);
        b.skeleton.joints[k].name = strip_namespace(b.skeleton.joints[k].raw_name);
        m = -1;
      }
  for (int e : sk.end_sites) {
    int p = nodes[e].parent;
    while (joint_of[p] < 0) p = nodes[p].parent;
    Eigen::Matrix4d ge = nodes[e].local;  // rest pose: G holds it here for the nodes that move
    int a = nodes[e].parent;
    for (; !moves[a]; a = nodes[a].parent) ge = nodes[a].local * ge;
    const Eigen::Vector3d ga = G[a].A * ge.block<3, 1>(0, 3) + G[a].t * ge(3, 3);
    const Eigen::Vector3d pe = metres * (M * ga);
    b.skeleton.joints[joint_of[p]].end_sites.push_back(pe - rest_p[joint_of[p]]);
  }
  b.skeleton.assign_columns();
  b.frames = b.header_frames = F;
  b.frame_time = dt;
  // Carried rotations (SceneChoice::euler_channels false: load_clip's path): each joint's local rotation
  // R_p^T R_k as a matrix instead of its ZYX angles. A joint whose node hangs from its parent joint's node
  // through static nodes only, with uniform scales along its chain from the scene root, each constant over the
  // take, has R_p^T R_k = rest_p L rest_k^T: O_p^T O_k is the chain's local rotation L (uniform scales commute
  // with rotations and rotation_part divides them out; the frame M is a signed permutation, M^T M = I), so its
  // rotation is the 4x4 map of its own key, with no world transform composed. When the scale above it is
  // the rest pose's (Blender's armature at x100 in its FBX keys and node alike), its bone stretch
  // P_k - P_p - R_p offset_k is metres c A S (t - t_rest), of length metres c |t - t_rest| (c that scale, A, S
  // rotations). Scales within kNearUnit of 1 count as 1 here (Blender's bone keys), so these rotations are the
  // keys' own where the Euler path decomposes matrices that are rotations only to 1e-6. The other joints (the
  // root, helpers with motion, non-uniform or animated scales) take the world transforms as the Euler path
  // does. tests/io/test_scene_reader.cpp compares the two paths, with the keys and with the BVH.
  const bool carry = !choice.euler_channels;
  struct Direct {
    bool on = false;
    int node = -1;
    // q -> pre q post (pre = rest_p S, post = rest_k^T as quaternions) is linear in q's coefficients: one 4x4
    // product per frame instead of two quaternion products.
    Eigen::Matrix4d map;
    Eigen::Matrix3d chain;  // S: the static nodes between the parent joint and this one, composed
    Eigen::Vector3d t_rest = Eigen::Vector3d::Zero();
    double stretch_scale = 1;  // metres c
    // Whether a frame's translation can stretch the bone at all: a linear or step track stays within its
    // keys' hull, so when no key is 1e-4 m off the rest (the check's floor) no frame is.
    bool check_stretch = true;
  };
  std::vector<Direct> direct(J);
  if (carry) {
    // The uniform scale of each node's world transform in the frames and in the rest pose (0: not uniform
    // or not constant somewhere along its chain).
    std::vector<double> frame_scale(N, 0), rest_scale(N, 0);
    for (int i = 0; i < N; ++i) {
      const int p = nodes[i].parent;
      const bool animated = channel[i] && moves[i];
      const double fs = animated && !track[i][2].empty() ? track[i][2].constant : nodes[i].uniform;
      const double rs = nodes[i].uniform;
      frame_scale[i] = p < 0 ? fs : fs * frame_scale[p];
      rest_scale[i] = p < 0 ? rs : rs * rest_scale[p];
    }
    std::fill(need.begin(), need.end(), 0);
    for (int k = 0; k < J; ++k) {
      const int n = sk.joints[k];
      Direct& d = direct[k];
      d.node = n;
      const int pj = b.skeleton.joints[k].parent;
      const int np = nodes[n].parent;
      if (pj >= 0 && frame_scale[n] > 0 && rest_scale[n] > 0 &&
          std::abs(frame_scale[np] - rest_scale[np]) <= kNearUnit * rest_scale[np]) {
        d.on = true;
        d.chain.setIdentity();
        for (int a = np; a != sk.joints[pj]; a = nodes[a].parent) {
          if (channel[a]) d.on = false;
          d.chain = nodes[a].q.toRotationMatrix() * d.chain;
        }
        d.stretch_scale = metres * frame_scale[np];
        const Track& tt = track[n][0];
        if (channel[n] && !tt.empty() && tt.interpolation != 'C') {
          double worst_key = 0;
          for (size_t q = 0; q < tt.n; ++q)
            worst_key = std::max(worst_key, (tt.raw(q).head<3>() - local[n].t).squaredNorm());
          d.check_stretch = d.stretch_scale * d.stretch_scale * worst_key >= 0.9999e-8;
        }
        if (d.on) {
          const Eigen::Quaterniond pre = Eigen::Quaterniond(rest_o[pj] * d.chain).normalized();
          const Eigen::Quaterniond post = Eigen::Quaterniond(rest_o[k]).normalized().conjugate();
          for (int c = 0; c < 4; ++c) {
            Eigen::Quaterniond e;
            e.coeffs() = Eigen::Vector4d::Unit(c);
            d.map.col(c) = (pre * e * post).coeffs();
          }
          d.t_rest = local[n].t;
        }
      }
      if (!d.on)
        for (int a = n; a >= 0 && !need[a]; a = nodes[a].parent) need[a] = 1;
    }
    b.rotations.resize(static_cast<size_t>(F) * J);  // Eigen's matrices are not initialised: nothing is written
  }
  // Each frame is made in a buffer and appended (every channel is written): the values are written once,
  // not zero-filled first.
  b.values.reserve(static_cast<size_t>(F) * b.skeleton.num_channels);
  std::vector<double> frame(static_cast<size_t>(b.skeleton.num_channels));
  std::vector<Eigen::Matrix3d> R(J);  // world rotation relative to the rest pose
  std::vector<Eigen::Matrix3d> rest_t(J);
  std::vector<double> offset_len(J);
  for (int k = 0; k < J; ++k) rest_t[k] = rest_o[k].transpose(), offset_len[k] = b.skeleton.joints[k].offset.norm();
  double worst = 0;
  int worst_joint = -1;
  // The motion places joints by their rest offsets: the worst stretch (squared error err2 of joint k) is
  // reported. (norm() is the square root of squaredNorm(): below 1e-8 * (1 - 1e-4) it is below 1e-4, no
  // root needed.)
  const auto note_stretch = [&](double err2, int k) {
    if (err2 < 0.9999e-8) return;
    const double err = std::sqrt(err2), len = offset_len[k];
    if (err > 1e-4 && err > 0.01 * len && err / std::max(len, 1e-9) > worst)
      worst = err / std::max(len, 1e-9), worst_joint = k;
  };
  const auto root_position = [&](const BvhJoint& j, double* out) {
    SB_CHECK(P[0].allFinite() && P[0].cwiseAbs().maxCoeff() <= limits::kMaxMagnitude,
             "[scene] {}: the root '{}' moves beyond {:g} m", path, j.raw_name, limits::kMaxMagnitude);
    for (int a = 0; a < 3; ++a) out[a] = P[0][a];
  };
  for (int t = 0; t < F; ++t) {
    const double tick = t0 + t * dt * tps;
    world(tick, P, O, false);
    double* f = frame.data();
    Eigen::Matrix3d* rot = carry ? b.rotations.data() + static_cast<size_t>(t) * J : nullptr;
    for (int k = 0; k < J; ++k) {
      const BvhJoint& j = b.skeleton.joints[k];
      int c = j.first_channel;
      if (carry) {
        const Direct& d = direct[k];
        if (d.on) {
          const int n = d.node;
          const bool animated = channel[n] != nullptr;
          const Eigen::Vector4d q =
              animated && !track[n][1].empty() ? track[n][1].quat_coeffs(tick) : nodes[n].q.coeffs();
          rotation_of(d.map * q, rot[k]);
          if (need[n]) R[k].noalias() = O[k] * rest_t[k];  // a joint below it takes the world path
          if (animated && !track[n][0].empty() && d.check_stretch)
            note_stretch(d.stretch_scale * d.stretch_scale * (track[n][0].vec(tick) - d.t_rest).squaredNorm(), k);
        } else {
          R[k].noalias() = O[k] * rest_t[k];
          // A scaled chain's matrices are rotations only to its scale's non-uniformity (rotation_part): the
          // nearest quaternion's matrix is carried (the Euler angles were a rotation too).
          const auto rotation = [](const Eigen::Matrix3d& m) {
            return Eigen::Quaterniond(m).normalized().toRotationMatrix();
          };
          if (j.parent < 0) {
            rot[k] = rotation(R[k]);
          } else {
            rot[k] = rotation(R[j.parent].transpose() * R[k]);
            note_stretch((P[k] - P[j.parent] - R[j.parent] * j.offset).squaredNorm(), k);
          }
        }
        if (j.parent < 0) {
          root_position(j, f + c);
          c += 3;
        }
        for (int a = 0; a < 3; ++a) f[c++] = NAN;
        continue;
      }
      R[k].noalias() = O[k] * rest_t[k];
      if (j.parent < 0) {
        root_position(j, f + c);
        c += 3;
        zyx_euler_of(R[k], f + c);
      } else {
        // Only the entries of R[p]^T R[k] that the ZYX angles read.
        zyx_euler_of_relative(R[j.parent], R[k], f + c);
        note_stretch((P[k] - P[j.parent] - R[j.parent] * j.offset).squaredNorm(), k);
      }
    }
    b.values.insert(b.values.end(), frame.begin(), frame.end());
  }
  if (worst_joint >= 0)
    b.warnings.push_back(fmt::format(
        "[scene] joint '{}' moves up to {:.3g}% of its bone away from its rest offset (the motion keeps rest offsets)",
        b.skeleton.joints[worst_joint].raw_name, 100 * worst));
  return b;
}

}  // namespace

}  // namespace sb::io
