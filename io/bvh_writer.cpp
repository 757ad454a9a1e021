// BVH writer: the hierarchy with each joint's own channel list, offsets and End Sites (depth-first, as
// held), values with %.6f (SPEC §9). Checked by the read -> write -> read round trip of every shared file
// in tests/io/test_bvh_files.cpp.
#include <algorithm>
#include <cstdio>

#include "base/check.h"
#include "io/bvh.h"

namespace sb::io {

namespace {

void put_vec(std::string& o, const Eigen::Vector3d& v) {
  fmt::format_to(std::back_inserter(o), "{:.6f} {:.6f} {:.6f}", v[0], v[1], v[2]);
}

// Depth-first without recursion (a pathological deep hierarchy must not overflow the stack).
void write_hierarchy(std::string& o, const BvhSkeleton& sk) {
  const auto ch = sk.children();
  struct Item {
    int joint;
    bool close;
  };
  std::vector<int> depth(sk.joints.size(), 0);
  std::vector<Item> stack{{0, false}};
  while (!stack.empty()) {
    const Item it = stack.back();
    stack.pop_back();
    const BvhJoint& J = sk.joints[it.joint];
    const int d = depth[it.joint];
    const std::string ind(std::min(d, 32), '\t');  // capped: indentation carries no meaning
    if (it.close) {
      for (const auto& e : J.end_sites) {
        o += ind + "\tEnd Site\n" + ind + "\t{\n" + ind + "\t\tOFFSET ";
        put_vec(o, e);
        o += '\n' + ind + "\t}\n";
      }
      o += ind + "}\n";
      continue;
    }
    o += ind;
    o += (J.parent < 0 ? "ROOT " : "JOINT ");
    o += J.raw_name.empty() ? J.name : J.raw_name;
    o += '\n' + ind + "{\n" + ind + "\tOFFSET ";
    put_vec(o, J.offset);
    o += '\n';
    o += ind + "\tCHANNELS " + std::to_string(J.channels.size());
    for (ChannelType c : J.channels) (o += ' ') += channel_name(c);
    o += '\n';
    stack.push_back({it.joint, true});
    for (auto k = ch[it.joint].rbegin(); k != ch[it.joint].rend(); ++k) {
      depth[*k] = d + 1;
      stack.push_back({*k, false});
    }
  }
}

}  // namespace

std::string format_bvh_header(const BvhData& b) {
  const auto& sk = b.skeleton;
  SB_CHECK(!sk.joints.empty(), "[bvh] {}: nothing to write (no joints)", b.path);
  for (size_t i = 1; i < sk.joints.size(); ++i)
    SB_CHECK(sk.joints[i].parent >= 0 && sk.joints[i].parent < static_cast<int>(i),
             "[bvh] {}: joint '{}' is not in depth-first order", b.path, sk.joints[i].name);
  std::string o = "HIERARCHY\n";
  write_hierarchy(o, sk);
  o += "MOTION\n";
  fmt::format_to(std::back_inserter(o), "Frames: {}\nFrame Time: {:.7g}\n", b.frames, b.frame_time);
  return o;
}

void format_bvh_frames(std::string& o, const double* values, int frames, int channels) {
  for (int t = 0; t < frames; ++t) {
    const double* f = values + static_cast<size_t>(t) * channels;
    for (int c = 0; c < channels; ++c) {
      if (c) o += ' ';
      fmt::format_to(std::back_inserter(o), "{:.6f}", f[c]);
    }
    o += '\n';
  }
}

std::string format_bvh(const BvhData& b) {
  if (!b.rotations.empty()) {  // a scene file read for loading: its rotations as channels
    BvhData e = b;
    fill_euler_channels(e);
    return format_bvh(e);
  }
  const auto& sk = b.skeleton;
  std::string o = format_bvh_header(b);
  SB_CHECK(b.values.size() == static_cast<size_t>(b.frames) * sk.num_channels,
           "[bvh] {}: {} values for {} frames x {} channels", b.path, b.values.size(), b.frames, sk.num_channels);
  o.reserve(o.size() + b.values.size() * 11);
  format_bvh_frames(o, b.values.data(), b.frames, sk.num_channels);
  return o;
}

void write_bvh(const std::string& path, const BvhData& b) {
  const std::string text = format_bvh(b);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  SB_CHECK(f != nullptr, "[bvh] {}: cannot open for writing", path);
  const size_t n = std::fwrite(text.data(), 1, text.size(), f);
  const bool ok = (n == text.size()) & (std::fclose(f) == 0);
  SB_CHECK(ok, "[bvh] {}: write failed (disk full?)", path);
}

}  // namespace sb::io
