// The native glTF 2.0 reader (io/gltf_reader.h). Where it must agree with Assimp's glTF2 importer (5.2) it does
// what that importer does, so the scene reader gives the same BvhData either way: node names (the JSON name,
// else "nodes[i]"), node transforms in float composed as identity * T * R * S with Assimp's own matrix types (a
// "matrix" replaces T, R and S), a single root node as the scene's root (several under a node "ROOT"), key
// times as float seconds * 1000 (milliseconds), the value of each cubic-spline key (its tangents kept aside),
// and a node's own T, R or S as one key at time 0 when an animation moves the node but not that component.
#include "io/gltf_reader.h"

#include <assimp/anim.h>
#include <assimp/matrix4x4.h>
#include <assimp/mesh.h>
#include <assimp/quaternion.h>
#include <assimp/scene.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <map>
#include <string_view>
#include <tuple>

#include "base/check.h"
#include "base/text.h"
#include "io/input_file.h"
#include "io/json.h"
#include "io/limits.h"

namespace sb::io {

double GltfScene::Accessor::at(size_t i, size_t k) const {
  if (!p) return 0;
  const char* q = p + i * stride;
  switch (type) {
    case 5126: {
      float f;
      std::memcpy(&f, q + 4 * k, 4);
      return f;
    }
    case 5120:
      return std::max(static_cast<signed char>(q[k]) / 127.0, -1.0);
    case 5121:
      return static_cast<unsigned char>(q[k]) / 255.0;
    case 5122: {
      int16_t s;
      std::memcpy(&s, q + 2 * k, 2);
      return std::max(s / 32767.0, -1.0);
    }
    default: {
      uint16_t s;
      std::memcpy(&s, q + 2 * k, 2);
      return s / 65535.0;
    }
  }
}

GltfScene::GltfScene() = default;
GltfScene::~GltfScene() = default;
GltfScene::GltfScene(GltfScene&&) noexcept = default;
GltfScene& GltfScene::operator=(GltfScene&&) noexcept = default;

namespace {

using json::Value;

constexpr uint64_t kMaxBufferBytes = uint64_t{1} << 30;  // as the scene file itself
constexpr uint64_t kMaxZeroBytes = uint64_t{1} << 24;    // an accessor without data (zeros)
constexpr size_t kMaxNodes = static_cast<size_t>(limits::kMaxSourceJoints) * 4;
constexpr int kMaxTreeDepth = 4 * limits::kMaxDepth;  // nodes nested in nodes (helpers and armature included)

// Extensions that change nothing this reader reads (materials, textures, lights, compressed or quantized
// mesh attributes): a file that requires them still has plain nodes, skins and animations.
bool harmless_extension(const std::string& e) {
  return e.rfind("KHR_materials_", 0) == 0 || e.rfind("KHR_texture_", 0) == 0 || e == "KHR_draco_mesh_compression" ||
         e == "KHR_mesh_quantization" || e == "KHR_lights_punctual" || e == "EXT_texture_webp" ||
         e == "EXT_meshopt_compression_mesh_only" || e == "EXT_mesh_gpu_instancing";
}

uint32_t le32(const std::string& b, size_t at) {
  uint32_t v = 0;
  for (int k = 3; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<size_t>(k)]);
  return v;
}

struct Unsupported {
  std::string why;
};

class Reader {
 public:
  Reader(const std::string& path, const std::string& bytes, bool glb) : path_(path), bytes_(bytes), glb_(glb) {}

  GltfScene read();

 private:
  // ---- JSON access with the file and the field in every message ----
  [[noreturn]] void fail(const std::string& what) const { SB_FAIL("[scene] {}: {}", path_, what); }
  const Value* member(const Value& o, const char* key) const { return o.is_object() ? o.find(key) : nullptr; }
  const Value& array_of(const char* key) const {
    static const Value empty = Value::array();
    const Value* a = member(doc_, key);
    if (!a) return empty;
    if (!a->is_array()) fail(fmt::format("'{}' is not an array", key));
    return *a;
  }
  // A non-negative integer below `bound` (an index into something of that size, or a count).
  size_t index(const Value& v, size_t bound, const std::string& what) const {
    if (!v.is_integer() || v.as_int() < 0 || static_cast<uint64_t>(v.as_int()) >= bound)
      fail(fmt::format("{} is {}, not an index below {}", what, v.is_number() ? v.number_text() : "not a number",
                       bound));
    return static_cast<size_t>(v.as_int());
  }
  uint64_t count(const Value* v, uint64_t dflt, uint64_t bound, const std::string& what) const {
    if (!v) return dflt;
    if (!v->is_integer() || v->as_int() < 0 || static_cast<uint64_t>(v->as_int()) > bound)
      fail(fmt::format("{} is {}, not a whole number up to {}", what,
                       v->is_number() ? v->number_text() : "not a number", bound));
    return static_cast<uint64_t>(v->as_int());
  }
  // `n` numbers (a node's translation, rotation, scale or matrix) as Assimp stores them: float.
  bool floats(const Value& node, const char* key, float* out, size_t n, const std::string& who) const {
    const Value* a = member(node, key);
    if (!a) return false;
    if (!a->is_array() || a->size() != n) fail(fmt::format("{}: '{}' is not an array of {} numbers", who, key, n));
    for (size_t k = 0; k < n; ++k) {
      const Value& x = (*a)[k];
      if (!x.is_number() || !std::isfinite(x.as_number()))
        fail(fmt::format("{}: '{}' holds a value that is not a finite number", who, key));
      out[k] = static_cast<float>(x.as_number());
    }
    return true;
  }

  void container();
  std::string_view buffer(size_t b);
  // An accessor's elements, checked to lie inside its buffer view and buffer; `rotation` allows the
  // normalized integer types glTF allows for rotation outputs.
  using Elements = GltfScene::Accessor;
  Elements accessor(size_t a, const char* type, bool rotation, const std::string& who);
  std::pair<const char*, uint64_t> view_bytes(const Value& bv, uint64_t offset, uint64_t elem, uint64_t n, bool strided,
                                              const std::string& who);
  aiNode* nodes();
  void animations(GltfScene& out);

  const std::string& path_;
  const std::string& bytes_;
  bool glb_;
  Value doc_;
  std::string_view bin_;  // the BIN chunk, inside bytes_ (not copied)
  bool has_bin_ = false;
  std::vector<std::string_view> buffers_;
  std::deque<std::string> owned_;  // buffers read from files or data: URIs (a deque: views stay valid)
  std::vector<char> loaded_;
  std::vector<std::string> names_;  // node names as Assimp gives them
  struct NodeTrs {
    bool t = false, r = false, s = false;
    float tv[3], rv[4], sv[3];
  };
  std::vector<NodeTrs> trs_;
  std::vector<aiMesh*> meshes_;
};

void Reader::container() {
  std::string json_text;
  if (glb_) {
    if (bytes_.size() < 12 || bytes_.compare(0, 4, "glTF") != 0)
      fail("not a binary glTF (GLB): it does not start with the 'glTF' header");
    if (le32(bytes_, 4) != 2) fail(fmt::format("GLB version {}, only 2 is read", le32(bytes_, 4)));
    const uint64_t total = le32(bytes_, 8);
    if (total > bytes_.size() || total < 20)
      fail(fmt::format("the GLB header says {} bytes, the file has {}", total, bytes_.size()));
    uint64_t at = 12;
    bool first = true;
    while (at + 8 <= total) {
      const uint64_t n = le32(bytes_, at);
      const uint32_t type = le32(bytes_, at + 4);
      if (n > total - at - 8)
        fail(fmt::format("GLB chunk at byte {} is {} bytes long, past the end of the file ({} bytes)", at, n, total));
      if (first) {
        if (type != 0x4E4F534Au) fail("the first GLB chunk is not its JSON chunk");
        json_text = bytes_.substr(at + 8, n);
      } else if (type == 0x004E4942u && !has_bin_) {
        bin_ = std::string_view(bytes_).substr(at + 8, n);
        has_bin_ = true;
      }
      first = false;
      at += 8 + n;
    }
    if (first) fail("the GLB has no JSON chunk");
  }
  try {
    doc_ = json::parse(glb_ ? json_text : bytes_);
  } catch (const sb::Error& e) {
    fail(fmt::format("its JSON cannot be read: {}", e.message()));
  }
  if (!doc_.is_object()) fail("its JSON is not an object");
  const Value* asset = member(doc_, "asset");
  const Value* version = asset ? member(*asset, "version") : nullptr;
  if (!version || !version->is_string()) fail("no asset.version: not a glTF file");
  if (version->as_string().rfind("2.", 0) != 0)
    fail(fmt::format("glTF version {}, only 2.x is read", version->as_string()));
  for (const Value& e : array_of("extensionsRequired").as_array())
    if (!e.is_string() || !harmless_extension(e.as_string()))
      throw Unsupported{"it requires the extension " + (e.is_string() ? e.as_string() : std::string("?"))};
  const size_t nb = array_of("buffers").size();
  buffers_.assign(nb, {});
  loaded_.assign(nb, 0);
}

std::string_view Reader::buffer(size_t b) {
  if (loaded_[b]) return buffers_[b];
  const Value& buf = array_of("buffers")[b];
  const std::string who = fmt::format("buffer {}", b);
  const uint64_t length = count(member(buf, "byteLength"), 0, kMaxBufferBytes, who + " byteLength");
  const Value* uri = member(buf, "uri");
  std::string data;
  std::string_view view;
  if (!uri) {
    if (!glb_ || b != 0 || !has_bin_) fail(fmt::format("{} has no uri and is not a GLB's BIN chunk", who));
    view = bin_;
  } else {
    if (!uri->is_string()) fail(who + ": its uri is not a string");
    const std::string& u = uri->as_string();
    if (u.rfind("data:", 0) == 0) {
      const size_t comma = u.find(',');
      if (comma == std::string::npos || u.rfind(";base64", comma) == std::string::npos ||
          u.rfind(";base64", comma) + 7 != comma || !text::base64_decode(u, comma + 1, data))
        fail(who + ": its data: URI is not base64 data");
    } else if (u.find("://") != std::string::npos) {
      fail(fmt::format("{} is at '{}', which is not a file beside it", who, u));
    } else {
      const auto slash = path_.find_last_of('/');
      const std::string dir = slash == std::string::npos ? std::string() : path_.substr(0, slash + 1);
      std::string file = !u.empty() && u[0] == '/' ? u : dir + u;
      const std::string decoded = text::percent_decoded(u);
      if (decoded != u) {
        const std::string alt = !decoded.empty() && decoded[0] == '/' ? decoded : dir + decoded;
        try {
          InputFile probe(file, kMaxBufferBytes, "scene", "a glTF buffer");
        } catch (const sb::Error&) {
          file = alt;
        }
      }
      try {
        data = read_input_file(file, kMaxBufferBytes, "scene", "a glTF buffer");
      } catch (const sb::Error& e) {
        std::string why = e.message();  // "[scene] FILE: cannot open: No such file or directory"
        if (why.rfind("[scene] ", 0) == 0) why = why.substr(8);
        fail(fmt::format("buffer {} is the file '{}', which cannot be read: {}", b, u, why));
      }
    }
  }
  if (uri) {
    owned_.push_back(std::move(data));
    view = owned_.back();
  }
  if (view.size() < length)
    fail(fmt::format("{} holds {} bytes, fewer than its byteLength {}", who, view.size(), length));
  buffers_[b] = view;
  loaded_[b] = 1;
  return buffers_[b];
}

// `n` elements of `elem` bytes from byte `offset` of buffer view `v` (its byteStride, if any, applies when
// `strided`), checked to lie inside the view and the view inside its buffer.
std::pair<const char*, uint64_t> Reader::view_bytes(const Value& bv, uint64_t offset, uint64_t elem, uint64_t n,
                                                    bool strided, const std::string& who) {
  const Value& views = array_of("bufferViews");
  const size_t v = index(bv, views.size(), who + " bufferView");
  const Value& view = views[v];
  const std::string vw = fmt::format("{}: bufferView {}", who, v);
  if (member(view, "extensions") && member(*member(view, "extensions"), "EXT_meshopt_compression"))
    throw Unsupported{vw + " is meshopt-compressed"};
  const Value* vb = member(view, "buffer");
  if (!vb) fail(vw + " names no buffer");
  const size_t b = index(*vb, buffers_.size(), vw + " buffer");
  const uint64_t voff = count(member(view, "byteOffset"), 0, kMaxBufferBytes, vw + " byteOffset");
  const uint64_t vlen = count(member(view, "byteLength"), 0, kMaxBufferBytes, vw + " byteLength");
  const uint64_t stride_decl = strided ? count(member(view, "byteStride"), 0, 252, vw + " byteStride") : 0;
  const std::string_view data = buffer(b);
  if (voff + vlen > data.size())
    fail(fmt::format("{} (bytes {} to {}) lies beyond buffer {} ({} bytes)", vw, voff, voff + vlen, b, data.size()));
  const uint64_t stride = stride_decl ? stride_decl : elem;
  if (stride < elem) fail(fmt::format("{} byteStride {} is less than an element ({} bytes)", vw, stride, elem));
  if (offset + stride * (n - 1) + elem > vlen)
    fail(fmt::format("{} ({} elements of {} bytes from byte {}, stride {}) runs past its bufferView ({} bytes)", who, n,
                     elem, offset, stride, vlen));
  return {data.data() + voff + offset, stride};
}

Reader::Elements Reader::accessor(size_t a, const char* type, bool rotation, const std::string& who) {
  const Value& acc = array_of("accessors")[a];
  const std::string me = fmt::format("{}: accessor {}", who, a);
  if (!acc.is_object()) fail(me + " is not an object");
  const Value* t = member(acc, "type");
  if (!t || !t->is_string() || t->as_string() != type)
    fail(fmt::format("{} is of type {}, not {}", me, t && t->is_string() ? t->as_string() : "?", type));
  const size_t comps = std::string(type) == "SCALAR" ? 1 : std::string(type) == "VEC3" ? 3 : 4;
  const Value* ct = member(acc, "componentType");
  const int64_t c = ct && ct->is_integer() ? ct->as_int() : -1;
  const Value* nz = member(acc, "normalized");
  const bool normalized = nz && nz->is_bool() && nz->as_bool();
  size_t size;
  if (c == 5126)
    size = 4;
  else if (rotation && normalized && (c == 5120 || c == 5121))
    size = 1;
  else if (rotation && normalized && (c == 5122 || c == 5123))
    size = 2;
  else
    fail(fmt::format("{} has componentType {}{}, not float{}", me, ct ? ct->number_text() : "?",
                     normalized ? " (normalized)" : "", rotation ? " or a normalized integer type" : ""));
  Elements out;
  out.type = c;
  const size_t elem = size * comps;
  const Value* bv = member(acc, "bufferView");
  const Value* sparse = member(acc, "sparse");
  // Elements with no data behind them (zeros) are bounded as if they had some.
  const size_t n = out.n = count(member(acc, "count"), 0, (bv ? kMaxBufferBytes : kMaxZeroBytes) / elem, me + " count");
  if (n == 0) fail(me + " has no elements (count 0)");
  const uint64_t aoff = count(member(acc, "byteOffset"), 0, kMaxBufferBytes, me + " byteOffset");
  if (bv) std::tie(out.p, out.stride) = view_bytes(*bv, aoff, elem, n, true, me);
  if (!sparse) return out;
  // Sparse (glTF 2.0 §3.6.2.3): the dense elements (or zeros), then `count` of them replaced by index.
  const std::string sw = me + " sparse";
  const uint64_t ns = count(member(*sparse, "count"), 0, n, sw + " count");
  const Value* ix = member(*sparse, "indices");
  const Value* vs = member(*sparse, "values");
  if (ns == 0 || !ix || !vs || !member(*ix, "bufferView") || !member(*vs, "bufferView"))
    fail(sw + " lacks a count, its indices or its values");
  const Value* ict = member(*ix, "componentType");
  const int64_t ic = ict && ict->is_integer() ? ict->as_int() : -1;
  if (ic != 5121 && ic != 5123 && ic != 5125) fail(sw + " indices are not unsigned integers");
  const uint64_t isz = ic == 5121 ? 1 : ic == 5123 ? 2 : 4;
  const auto [ip, istride] = view_bytes(
      *member(*ix, "bufferView"), count(member(*ix, "byteOffset"), 0, kMaxBufferBytes, sw + " indices byteOffset"), isz,
      ns, false, sw + " indices");
  const auto [vp, vstride] = view_bytes(*member(*vs, "bufferView"),
                                        count(member(*vs, "byteOffset"), 0, kMaxBufferBytes, sw + " values byteOffset"),
                                        elem, ns, false, sw + " values");
  owned_.emplace_back(n * elem, '\0');
  std::string& dense = owned_.back();
  if (out.p)
    for (size_t i = 0; i < n; ++i) std::memcpy(&dense[i * elem], out.p + i * out.stride, elem);
  for (size_t k = 0; k < ns; ++k) {
    uint32_t i = 0;
    if (isz == 1)
      i = static_cast<unsigned char>(ip[k]);
    else if (isz == 2)
      i = static_cast<uint16_t>(static_cast<unsigned char>(ip[2 * k]) | static_cast<unsigned char>(ip[2 * k + 1]) << 8);
    else
      i = le32(std::string(ip + 4 * k, 4), 0);
    if (i >= n) fail(fmt::format("{} index {} is {}, past the {} elements", sw, k, i, n));
    std::memcpy(&dense[i * elem], vp + k * vstride, elem);
  }
  out.p = dense.data();
  out.stride = elem;
  return out;
}

aiNode* Reader::nodes() {
  const Value& ns = array_of("nodes");
  const Value& scenes = array_of("scenes");
  const Value* sv = member(doc_, "scene");
  const size_t si = sv ? index(*sv, std::max<size_t>(scenes.size(), 1), "'scene'") : 0;
  if (si >= scenes.size()) fail("it has no scene ('scenes' is empty)");
  const Value* roots = member(scenes[si], "nodes");
  if (roots && !roots->is_array()) fail(fmt::format("scene {}: 'nodes' is not an array", si));
  if (ns.size() > kMaxNodes) fail(fmt::format("more than {} nodes", kMaxNodes));
  names_.resize(ns.size());
  trs_.resize(ns.size());
  for (size_t i = 0; i < ns.size(); ++i) {
    const Value* nm = member(ns[i], "name");
    names_[i] = nm && nm->is_string() && !nm->as_string().empty() ? nm->as_string() : fmt::format("nodes[{}]", i);
  }
  const Value& meshes = array_of("meshes");
  const Value& skins = array_of("skins");
  std::vector<char> placed(ns.size(), 0);
  size_t made = 0;
  // Depth first with an explicit stack: a deep chain must not exhaust the call stack.
  const auto make = [&](size_t i, aiNode* parent) {
    const Value& n = ns[i];
    const std::string who = fmt::format("node {} ('{}')", i, names_[i]);
    if (!n.is_object()) fail(who + " is not an object");
    if (placed[i]) fail(who + " appears twice in the scene's node tree (a node has one parent)");
    placed[i] = 1;
    if (++made > kMaxNodes) fail(fmt::format("more than {} nodes", kMaxNodes));
    std::unique_ptr<aiNode> holder(new aiNode(names_[i]));  // freed if a check below fails
    aiNode* an = holder.get();
    an->mParent = parent;
    float m[16];
    NodeTrs& trs = trs_[i];
    if (floats(n, "matrix", m, 16, who)) {  // column-major
      an->mTransformation = aiMatrix4x4(m[0], m[4], m[8], m[12], m[1], m[5], m[9], m[13], m[2], m[6], m[10], m[14],
                                        m[3], m[7], m[11], m[15]);
    } else {
      aiMatrix4x4 M;
      if ((trs.t = floats(n, "translation", trs.tv, 3, who))) {
        aiMatrix4x4 T;
        aiMatrix4x4::Translation(aiVector3D(trs.tv[0], trs.tv[1], trs.tv[2]), T);
        M = M * T;
      }
      if ((trs.r = floats(n, "rotation", trs.rv, 4, who))) {
        const aiQuaternion q(trs.rv[3], trs.rv[0], trs.rv[1], trs.rv[2]);
        M = M * aiMatrix4x4(q.GetMatrix());
      }
      if ((trs.s = floats(n, "scale", trs.sv, 3, who))) {
        aiMatrix4x4 S;
        aiMatrix4x4::Scaling(aiVector3D(trs.sv[0], trs.sv[1], trs.sv[2]), S);
        M = M * S;
      }
      an->mTransformation = M;
    }
    if (const Value* mesh = member(n, "mesh")) {
      const size_t mi = index(*mesh, meshes.size(), who + " mesh");
      const Value* prims = member(meshes[mi], "primitives");
      const size_t np = prims && prims->is_array() ? prims->size() : 0;
      an->mNumMeshes = static_cast<unsigned>(np);
      an->mMeshes = np ? new unsigned[np]() : nullptr;
      if (const Value* skin = np ? member(n, "skin") : nullptr) {
        const size_t ki = index(*skin, skins.size(), who + " skin");
        const Value* joints = member(skins[ki], "joints");
        if (!joints || !joints->is_array()) fail(fmt::format("skin {} has no 'joints' array", ki));
        auto* am = new aiMesh;
        meshes_.push_back(am);
        am->mNumBones = static_cast<unsigned>(joints->size());
        am->mBones = new aiBone*[am->mNumBones]();
        for (size_t k = 0; k < joints->size(); ++k) {
          const size_t j = index((*joints)[k], ns.size(), fmt::format("skin {} joint {}", ki, k));
          am->mBones[k] = new aiBone;
          am->mBones[k]->mName = names_[j];  // assigned as Assimp does (a name over 1023 bytes: empty)
        }
      }
    }
    const Value* kids = member(n, "children");
    if (kids && !kids->is_array()) fail(who + ": 'children' is not an array");
    if (kids && kids->size()) {
      an->mNumChildren = static_cast<unsigned>(kids->size());
      an->mChildren = new aiNode*[an->mNumChildren]();
    }
    return holder.release();
  };
  struct Item {
    size_t node;
    aiNode* parent;
    aiNode** slot;
    int depth;
  };
  aiNode* root = nullptr;
  std::vector<Item> stack;
  const size_t nr = roots ? roots->size() : 0;
  if (nr != 1) {
    root = new aiNode("ROOT");
    if (nr) {
      root->mNumChildren = static_cast<unsigned>(nr);
      root->mChildren = new aiNode*[nr]();
    }
  }
  try {
    for (size_t r = nr; r-- > 0;)
      stack.push_back({index((*roots)[r], ns.size(), fmt::format("scene {} node", si)), root,
                       nr == 1 ? &root : &root->mChildren[r], 1});
    while (!stack.empty()) {
      const Item it = stack.back();
      stack.pop_back();
      // Deeper trees are no rig, and aiNode's destructor recurses once per level.
      if (it.depth > kMaxTreeDepth) fail(fmt::format("its node tree is deeper than {} nodes", kMaxTreeDepth));
      aiNode* an = make(it.node, it.parent);
      *it.slot = an;
      const Value* kids = member(ns[it.node], "children");
      for (size_t c = an->mNumChildren; c-- > 0;)
        stack.push_back(
            {index((*kids)[c], ns.size(), fmt::format("node {} child", it.node)), an, &an->mChildren[c], it.depth + 1});
    }
  } catch (...) {
    // Children not yet made are null; aiNode's destructor skips them.
    delete root;
    throw;
  }
  return root;
}

void Reader::animations(GltfScene& out) {
  const Value& anims = array_of("animations");
  const Value& ns = array_of("nodes");
  aiScene* sc = out.scene.get();
  sc->mNumAnimations = static_cast<unsigned>(anims.size());
  if (anims.size()) sc->mAnimations = new aiAnimation*[anims.size()]();
  out.channels.resize(anims.size());
  for (size_t a = 0; a < anims.size(); ++a) {
    const Value& an = anims[a];
    const std::string who = fmt::format("animation {}", a);
    auto* A = sc->mAnimations[a] = new aiAnimation;
    const Value* nm = member(an, "name");
    if (nm && nm->is_string()) A->mName = nm->as_string();
    A->mTicksPerSecond = 1000.0;
    const Value* chans = member(an, "channels");
    const Value* samplers = member(an, "samplers");
    if (!chans || !chans->is_array() || !samplers || !samplers->is_array())
      fail(who + " has no 'channels' and 'samplers' arrays");
    // Per node, the sampler of its translation, rotation and scale (a later channel wins, as in Assimp).
    std::map<size_t, std::array<long, 3>> by_node;
    for (size_t c = 0; c < chans->size(); ++c) {
      const Value& ch = (*chans)[c];
      const std::string cw = fmt::format("{} channel {}", who, c);
      const Value* target = member(ch, "target");
      const Value* s = member(ch, "sampler");
      if (!target || !s) fail(cw + " has no target or sampler");
      const size_t si = index(*s, samplers->size(), cw + " sampler");
      const Value* node = member(*target, "node");
      const Value* p = member(*target, "path");
      if (!node) continue;  // the target is in an extension: nothing this reader moves
      const size_t ni = index(*node, ns.size(), cw + " node");
      if (!p || !p->is_string()) fail(cw + " has no target path");
      const std::string& ps = p->as_string();
      const int k = ps == "translation" ? 0 : ps == "rotation" ? 1 : ps == "scale" ? 2 : -1;
      if (k < 0) continue;  // morph weights or an extension's path
      by_node.try_emplace(ni, std::array<long, 3>{-1, -1, -1}).first->second[static_cast<size_t>(k)] =
          static_cast<long>(si);
    }
    A->mNumChannels = static_cast<unsigned>(by_node.size());
    if (by_node.size()) A->mChannels = new aiNodeAnim*[by_node.size()]();
    out.channels[a].resize(by_node.size());
    size_t c = 0;
    double duration = 0;
    for (const auto& [ni, smp] : by_node) {
      auto* ch = A->mChannels[c] = new aiNodeAnim;
      GltfScene::Channel& info = out.channels[a][c];
      ++c;
      ch->mNodeName = names_[ni];
      const NodeTrs& trs = trs_[ni];
      for (size_t k = 0; k < 3; ++k) {
        const int comps = k == 1 ? 4 : 3;
        if (smp[k] < 0) {  // the node's own value as one key at 0, when it has one
          if (k == 0 && trs.t) {
            ch->mNumPositionKeys = 1;
            ch->mPositionKeys = new aiVectorKey[1];
            ch->mPositionKeys[0] = aiVectorKey(0.0, aiVector3D(trs.tv[0], trs.tv[1], trs.tv[2]));
          } else if (k == 1 && trs.r) {
            ch->mNumRotationKeys = 1;
            ch->mRotationKeys = new aiQuatKey[1];
            ch->mRotationKeys[0] = aiQuatKey(0.0, aiQuaternion(trs.rv[3], trs.rv[0], trs.rv[1], trs.rv[2]));
          } else if (k == 2 && trs.s) {
            ch->mNumScalingKeys = 1;
            ch->mScalingKeys = new aiVectorKey[1];
            ch->mScalingKeys[0] = aiVectorKey(0.0, aiVector3D(trs.sv[0], trs.sv[1], trs.sv[2]));
          }
          continue;
        }
        const std::string sw = fmt::format("{} sampler {}", who, smp[k]);
        const Value& S = (*samplers)[static_cast<size_t>(smp[k])];
        const Value* in = member(S, "input");
        const Value* ou = member(S, "output");
        if (!in || !ou) fail(sw + " has no input or output");
        const Value* ip = member(S, "interpolation");
        const std::string interp = ip && ip->is_string() ? ip->as_string() : "LINEAR";
        if (interp != "LINEAR" && interp != "STEP" && interp != "CUBICSPLINE")
          fail(fmt::format("{} has interpolation '{}' (LINEAR, STEP or CUBICSPLINE)", sw, interp));
        const bool cubic = interp == "CUBICSPLINE";
        info.interpolation[k] = cubic ? 'C' : interp == "STEP" ? 'S' : 'L';
        const Elements times =
            accessor(index(*in, array_of("accessors").size(), sw + " input"), "SCALAR", false, sw + " input");
        const Elements vals = accessor(index(*ou, array_of("accessors").size(), sw + " output"),
                                       k == 1 ? "VEC4" : "VEC3", k == 1, sw + " output");
        const size_t nt = times.n, nv = vals.n;
        if (nv < nt * (cubic ? 3 : 1))
          fail(fmt::format("{} has {} key times but {} values ({} needed)", sw, nt, nv, nt * (cubic ? 3 : 1)));
        for (size_t i = 0; i < nt; ++i) {
          const float ti = times.f(i, 0), before = i > 0 ? times.f(i - 1, 0) : -INFINITY;
          if (!std::isfinite(ti) || !(ti > before))
            fail(fmt::format("{}: key times do not increase (key {} at {} s after {} s)", sw, i, ti, before));
        }
        const auto ms = [&](size_t i) { return static_cast<double>(times.f(i, 0) * 1000.f); };
        if (cubic) {
          const size_t m = static_cast<size_t>(comps);
          info.tangents[k].resize(nt * 2 * m);
          for (size_t i = 0; i < nt; ++i)
            for (size_t x = 0; x < m; ++x) {
              info.tangents[k][(2 * i) * m + x] = vals.at(3 * i, x);
              info.tangents[k][(2 * i + 1) * m + x] = vals.at(3 * i + 2, x);
            }
        }
        // The keys stay in the accessors (the scene reader reads them there, GltfScene::Channel).
        info.times[k] = times;
        info.times[k].n = nt;
        info.values[k] = vals;
        duration = std::max(duration, ms(nt - 1));
      }
    }
    A->mDuration = duration;
  }
}

GltfScene Reader::read() {
  container();
  GltfScene out;
  out.scene.reset(new aiScene);
  aiScene* sc = out.scene.get();
  try {
    sc->mRootNode = nodes();
  } catch (...) {
    for (aiMesh* m : meshes_) delete m;
    throw;
  }
  sc->mNumMeshes = static_cast<unsigned>(meshes_.size());
  if (!meshes_.empty()) {
    sc->mMeshes = new aiMesh*[meshes_.size()];
    std::copy(meshes_.begin(), meshes_.end(), sc->mMeshes);
  }
  animations(out);
  out.owned = std::move(owned_);  // (a deque's move keeps its strings, and the views into them, in place)
  return out;
}

}  // namespace

GltfScene read_gltf_scene(const std::string& path, const std::string& bytes, bool glb, std::string* unsupported) {
  try {
    return Reader(path, bytes, glb).read();
  } catch (const Unsupported& u) {
    if (unsupported) *unsupported = u.why;
    return {};
  }
}

}  // namespace sb::io
