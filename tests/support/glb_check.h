// An independent check of a binary glTF 2.0 file against the glTF Validator's rules that apply to the
// files skelblend writes (node tree and animation data in float32 accessors, no meshes): the GLB header
// and chunk lengths and padding, buffer and view bounds, 4-byte alignment, accessor component types and
// sizes, min/max equal to the stored data, animation samplers (time accessor with min/max, strictly
// increasing, non-negative; output counts; unit quaternions) and the node tree (valid indices, one parent,
// no cycles). Written from the glTF 2.0 specification, sharing no code with io/gltf_writer.cpp; used by
// tests/io/test_gltf_writer.cpp and tests/tools/test_cli_gltf.cpp.
#pragma once
#include <cmath>
#include <cstdint>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "io/json.h"

namespace sb::test {

struct Glb {
  io::json::Value doc;
  std::string bin;
  std::vector<std::string> problems;  // empty: every rule holds
};

inline uint32_t le32(const std::string& s, size_t at) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[at + i]);
  return v;
}

// Accessor `a`'s floats (count x components); empty when it cannot be read (a problem says why).
inline std::vector<float> glb_floats(const Glb& g, size_t a) {
  const auto& acc = g.doc.at("accessors")[a];
  const auto& view = g.doc.at("bufferViews")[acc.at("bufferView").as_int()];
  const std::string type = acc.at("type").as_string();
  const size_t comps = type == "SCALAR" ? 1 : type == "VEC2" ? 2 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 0;
  if (!comps || acc.at("componentType").as_int() != 5126) return {};
  const size_t start = (view.find("byteOffset") ? view.at("byteOffset").as_int() : 0) +
                       (acc.find("byteOffset") ? acc.at("byteOffset").as_int() : 0);
  const size_t n = static_cast<size_t>(acc.at("count").as_int()) * comps;
  std::vector<float> out(n);
  if (start + 4 * n > g.bin.size()) return {};
  for (size_t i = 0; i < n; ++i) {
    const uint32_t bits = le32(g.bin, start + 4 * i);
    std::memcpy(&out[i], &bits, 4);
  }
  return out;
}

inline Glb check_glb(const std::string& f) {
  Glb g;
  auto bad = [&](std::string s) { g.problems.push_back(std::move(s)); };
  if (f.size() < 28 || le32(f, 0) != 0x46546C67 || le32(f, 4) != 2) {
    bad("not a GLB 2 header");
    return g;
  }
  if (le32(f, 8) != f.size()) bad(fmt::format("header length {} != file size {}", le32(f, 8), f.size()));
  const uint32_t jl = le32(f, 12);
  if (le32(f, 16) != 0x4E4F534A || 20 + static_cast<size_t>(jl) > f.size()) {
    bad("the first chunk is not a JSON chunk inside the file");
    return g;
  }
  if (jl % 4) bad("JSON chunk length not a multiple of 4");
  std::string js = f.substr(20, jl);
  while (!js.empty() && js.back() == ' ') js.pop_back();
  g.doc = io::json::parse(js);
  const size_t bo = 20 + jl;
  if (bo + 8 <= f.size()) {
    const uint32_t bl = le32(f, bo);
    if (le32(f, bo + 4) != 0x004E4942) bad("the second chunk is not BIN");
    if (bl % 4) bad("BIN chunk length not a multiple of 4");
    if (bo + 8 + bl != f.size()) bad("BIN chunk does not end the file");
    g.bin = f.substr(bo + 8, bl);
  }
  const auto& d = g.doc;
  if (!d.find("asset") || d.at("asset").at("version").as_string() != "2.0") bad("asset.version is not 2.0");
  // Buffers: one, its byteLength within the BIN chunk and at most 3 bytes short of it.
  const auto& bufs = d.at("buffers");
  if (bufs.size() != 1 || bufs[0].find("uri")) bad("a GLB's data is one buffer without a uri");
  const int64_t blen = bufs[0].at("byteLength").as_int();
  if (blen > static_cast<int64_t>(g.bin.size()) || static_cast<int64_t>(g.bin.size()) - blen > 3)
    bad(fmt::format("buffer byteLength {} vs BIN chunk {}", blen, g.bin.size()));
  const auto& views = d.at("bufferViews");
  for (size_t v = 0; v < views.size(); ++v) {
    const auto& w = views[v];
    const int64_t off = w.find("byteOffset") ? w.at("byteOffset").as_int() : 0, len = w.at("byteLength").as_int();
    if (w.at("buffer").as_int() != 0 || off < 0 || len < 1 || off + len > blen)
      bad(fmt::format("bufferView {} [{}, {}) outside the buffer", v, off, off + len));
    if (w.find("byteStride")) bad(fmt::format("bufferView {} has a byteStride (animation data must not)", v));
  }
  const auto& accs = d.at("accessors");
  std::set<size_t> used;
  for (size_t a = 0; a < accs.size(); ++a) {
    const auto& acc = accs[a];
    const std::string type = acc.at("type").as_string();
    const size_t comps = type == "SCALAR" ? 1 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 0;
    if (!comps) bad(fmt::format("accessor {} type {}", a, type));
    if (acc.at("componentType").as_int() != 5126) bad(fmt::format("accessor {} is not FLOAT", a));
    const int64_t count = acc.at("count").as_int();
    if (count < 1) bad(fmt::format("accessor {} count {}", a, count));
    const auto& w = views[acc.at("bufferView").as_int()];
    const int64_t aoff = acc.find("byteOffset") ? acc.at("byteOffset").as_int() : 0;
    const int64_t voff = w.find("byteOffset") ? w.at("byteOffset").as_int() : 0;
    if ((aoff + voff) % 4) bad(fmt::format("accessor {} not aligned to its 4-byte component", a));
    if (aoff + count * static_cast<int64_t>(comps) * 4 > w.at("byteLength").as_int())
      bad(fmt::format("accessor {} runs past its bufferView", a));
    const std::vector<float> data = glb_floats(g, a);
    if (data.empty() || !comps) continue;
    // min/max: present, the accessor's size, and exactly the stored data's.
    if (!acc.find("min") || !acc.find("max") || acc.at("min").size() != comps || acc.at("max").size() != comps) {
      bad(fmt::format("accessor {} lacks min/max of {} components", a, comps));
      continue;
    }
    for (size_t c = 0; c < comps; ++c) {
      float lo = INFINITY, hi = -INFINITY;
      for (size_t i = c; i < data.size(); i += comps) {
        if (!std::isfinite(data[i])) bad(fmt::format("accessor {} holds a non-finite value", a));
        lo = std::min(lo, data[i]), hi = std::max(hi, data[i]);
      }
      if (acc.at("min")[c].as_number() != lo || acc.at("max")[c].as_number() != hi)
        bad(fmt::format("accessor {} component {}: min/max {} {} but the data has {} {}", a, c,
                        acc.at("min")[c].as_number(), acc.at("max")[c].as_number(), lo, hi));
    }
  }
  // Nodes: valid children, one parent each, the scene's roots parentless, no cycles.
  const auto& nodes = d.at("nodes");
  std::vector<int> parent(nodes.size(), -1);
  for (size_t n = 0; n < nodes.size(); ++n)
    if (const auto* k = nodes[n].find("children"))
      for (size_t i = 0; i < k->size(); ++i) {
        const int64_t c = (*k)[i].as_int();
        if (c < 0 || c >= static_cast<int64_t>(nodes.size()) || c == static_cast<int64_t>(n) || parent[c] >= 0)
          bad(fmt::format("node {} child {} is invalid or has two parents", n, c));
        else
          parent[c] = static_cast<int>(n);
      }
  for (size_t n = 0; n < nodes.size(); ++n) {
    size_t steps = 0;
    for (int p = parent[n]; p >= 0 && steps <= nodes.size(); p = parent[p]) ++steps;
    if (steps > nodes.size()) bad(fmt::format("node {} is in a cycle", n));
  }
  const auto& roots = d.at("scenes")[d.at("scene").as_int()].at("nodes");
  for (size_t i = 0; i < roots.size(); ++i)
    if (parent[roots[i].as_int()] >= 0) bad("a scene root has a parent");
  // Animations.
  const auto& anims = d.at("animations");
  for (size_t k = 0; k < anims.size(); ++k) {
    const auto& an = anims[k];
    const auto& sm = an.at("samplers");
    std::set<std::pair<int64_t, std::string>> targets;
    for (size_t c = 0; c < an.at("channels").size(); ++c) {
      const auto& ch = an.at("channels")[c];
      const auto& s = sm[ch.at("sampler").as_int()];
      const std::string path = ch.at("target").at("path").as_string();
      const int64_t node = ch.at("target").at("node").as_int();
      if (node < 0 || node >= static_cast<int64_t>(nodes.size())) bad(fmt::format("channel {} node {}", c, node));
      if (!targets.insert({node, path}).second)
        bad(fmt::format("channel {}: node {} {} targeted twice", c, node, path));
      const auto& in = accs[s.at("input").as_int()];
      const auto& out = accs[s.at("output").as_int()];
      if (in.at("type").as_string() != "SCALAR" || !in.find("min") || !in.find("max"))
        bad(fmt::format("channel {}: the input is not a SCALAR with min/max", c));
      const std::vector<float> t = glb_floats(g, s.at("input").as_int());
      for (size_t i = 0; i < t.size(); ++i)
        if (t[i] < 0 || (i && !(t[i] > t[i - 1]))) bad(fmt::format("channel {}: times not increasing at {}", c, i));
      const std::string interp = s.find("interpolation") ? s.at("interpolation").as_string() : "LINEAR";
      if (interp != "LINEAR" && interp != "STEP") bad("interpolation " + interp);
      if (out.at("count").as_int() != in.at("count").as_int()) bad(fmt::format("channel {}: output count", c));
      const std::string want = path == "rotation" ? "VEC4" : path == "translation" || path == "scale" ? "VEC3" : "";
      if (out.at("type").as_string() != want) bad(fmt::format("channel {}: {} output of type {}", c, path, want));
      if (path == "rotation") {
        const std::vector<float> q = glb_floats(g, s.at("output").as_int());
        for (size_t i = 0; i + 3 < q.size(); i += 4) {
          const double n = std::sqrt(double(q[i]) * q[i] + double(q[i + 1]) * q[i + 1] + double(q[i + 2]) * q[i + 2] +
                                     double(q[i + 3]) * q[i + 3]);
          if (std::abs(n - 1) > 5e-6) bad(fmt::format("channel {}: quaternion {} has length {}", c, i / 4, n));
        }
      }
    }
  }
  for (size_t n = 0; n < nodes.size(); ++n)
    if (const auto* q = nodes[n].find("rotation")) {
      double s = 0;
      for (size_t i = 0; i < 4; ++i) s += (*q)[i].as_number() * (*q)[i].as_number();
      if (std::abs(std::sqrt(s) - 1) > 5e-6) bad(fmt::format("node {} rotation is not a unit quaternion", n));
    }
  return g;
}

}  // namespace sb::test
