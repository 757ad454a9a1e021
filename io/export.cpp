// BVH export of SPEC §9. Full rig: the source hierarchy as read, dropped joints at their rest pose; a
// collapsed static root comes back static, the motion root below it carrying 6 channels (the one
// departure from "other joints: 3 rotation channels", needed for the file to read back the same). Kept rig: only the
// model's joints, depth-first with children by model index. Checked by tests/io/test_features.cpp.
#include "io/export.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"

namespace sb::io {

ExportRig parse_export_rig(const std::string& s) {
  if (s == "full") return ExportRig::full;
  if (s == "kept") return ExportRig::kept;
  SB_FAIL("[export] rig must be full or kept, got '{}'", s);
}
DroppedPose parse_dropped_pose(const std::string& s) {
  if (s == "mean") return DroppedPose::mean;
  if (s == "first") return DroppedPose::first;
  if (s == "zero") return DroppedPose::zero;
  SB_FAIL("[export] dropped pose must be mean, first or zero, got '{}'", s);
}
ExportUnits parse_export_units(const std::string& s) {
  if (s == "source") return ExportUnits::source;
  if (s == "metres" || s == "meters") return ExportUnits::metres;
  SB_FAIL("[export] units must be source or metres, got '{}'", s);
}

namespace {

std::vector<ChannelType> rotation_channels(const EulerOrder& o) {
  std::vector<ChannelType> c;
  for (int a : o.axes) c.push_back(static_cast<ChannelType>(3 + a));
  return c;
}

void put_rotation(double* f, const Eigen::Matrix3d& R, const EulerOrder& o) {
  const Eigen::Vector3d e = matrix_to_euler(R, o);
  f[0] = e[0], f[1] = e[1], f[2] = e[2];
}

// What the BVH reader accepts (io/bvh_reader.cpp): a frame time in [1e-4 s, 1 s] and finite numbers of at
// most 1e9 in magnitude. A motion from a crafted or diverged model could break either; exporting it
// would write a file that skelblend itself rejects, so it is an error here instead.
bool readable(double v) { return std::isfinite(v) && std::abs(v) <= 1e9; }

void check_readable_header(const BvhData& b, const std::string& path) {
  SB_CHECK(std::isfinite(b.frame_time) && b.frame_time >= 1e-4 && b.frame_time <= 1.0,
           "[export] {}: frame time {} s is outside [1e-4 s, 1 s]; nothing was written", path, b.frame_time);
  const auto ok = readable;
  for (const auto& j : b.skeleton.joints) {
    SB_CHECK(ok(j.offset.x()) && ok(j.offset.y()) && ok(j.offset.z()),
             "[export] {}: joint '{}' has a non-finite or huge offset; nothing was written", path, j.raw_name);
    for (const auto& e : j.end_sites)
      SB_CHECK(ok(e.x()) && ok(e.y()) && ok(e.z()),
               "[export] {}: an End Site of joint '{}' is non-finite or huge; nothing was written", path, j.raw_name);
  }
}

// `n` values of frames from `first` on (frame-major, `nch` per frame).
void check_readable_values(const double* v, size_t n, int nch, int64_t first, const std::string& path) {
  const size_t base = static_cast<size_t>(first) * static_cast<size_t>(nch);
  for (size_t i = 0; i < n; ++i)
    SB_CHECK(
        readable(v[i]),
        "[export] {}: frame {} channel {} is {} (not a finite number within ±1e9): the model's output is unusable; "
        "nothing was written",
        path, nch ? (base + i) / nch : 0, nch ? (base + i) % nch : 0, v[i]);
}

}  // namespace

BvhExporter::BvhExporter(const Skeleton& sk, const SourceRig& rig, const ExportOptions& opt, double frame_time,
                         int frames, const std::string& path)
    : sk_(sk), rig_(rig), opt_(opt), path_(path) {
  const int J = sk.num_joints();
  // The indices below come from a model file: load_model checks them, and export refuses them on its own
  // too, since an index out of range here would write outside a buffer.
  const int N = static_cast<int>(rig.bvh.joints.size());
  SB_CHECK(sk.parents.size() == static_cast<size_t>(J) && sk.source_index.size() == static_cast<size_t>(J) &&
               sk.orders.size() == static_cast<size_t>(J) && sk.offsets.size() == static_cast<size_t>(J),
           "[export] {}: the skeleton's arrays do not match its {} joints", path, J);
  for (int j = 0; j < J; ++j) {
    SB_CHECK(j == 0 ? sk.parents[0] == -1 : sk.parents[j] >= 0 && sk.parents[j] < j,
             "[export] {}: joint {} has parent {}; parents must be lower indices, the root's -1", path, j,
             sk.parents[j]);
    SB_CHECK(sk.source_index[j] >= 0 && sk.source_index[j] < N, "[export] {}: source_index[{}] = {} is outside 0..{}",
             path, j, sk.source_index[j], N - 1);
  }
  SB_CHECK(rig.motion_root >= 0 && rig.motion_root < N && rig.rest_first.size() == static_cast<size_t>(N) &&
               rig.rest_mean.size() == static_cast<size_t>(N) && rig.rest_translation.size() == static_cast<size_t>(N),
           "[export] {}: the source rig's motion root or rest poses do not match its {} joints", path, N);
  for (int c : rig.collapsed)
    SB_CHECK(c >= 0 && c < N, "[export] {}: collapsed root {} is outside 0..{}", path, c, N - 1);
  const double s = rig.unit_scale;
  su_ = opt.units == ExportUnits::source ? 1.0 / s : 1.0;  // metres -> output units
  fu_ = opt.units == ExportUnits::source ? 1.0 : s;        // file units -> output units
  upT_ = rig.up.transpose();
  const double su = su_, fu = fu_;
  const Eigen::Matrix3d upT = upT_;
  const auto& src = rig.bvh.joints;

  BvhData& out = header_;
  out.path = path;
  out.frame_time = frame_time;
  out.frames = frames;
  out.header_frames = frames;
  BvhSkeleton& ob = out.skeleton;

  if (opt.rig == ExportRig::kept) {
    // Depth-first order over the model's joints, children by model index.
    std::vector<std::vector<int>> kids(J);
    for (int j = 1; j < J; ++j) kids[sk.parents[j]].push_back(j);
    std::vector<int>& order = order_;
    std::vector<int> stack{0};
    while (!stack.empty()) {
      const int j = stack.back();
      stack.pop_back();
      order.push_back(j);
      for (auto it = kids[j].rbegin(); it != kids[j].rend(); ++it) stack.push_back(*it);
    }
    std::vector<int> out_of(J);
    for (int i = 0; i < J; ++i) out_of[order[i]] = i;
    for (int i = 0; i < J; ++i) {
      const int j = order[i];
      const BvhJoint& sj = src[sk.source_index[j]];
      BvhJoint o;
      o.raw_name = sj.raw_name;
      o.name = sj.name;
      o.scene_rest = sj.scene_rest;
      o.parent = j == 0 ? -1 : out_of[sk.parents[j]];
      o.offset = j == 0 ? Eigen::Vector3d(upT * sk.offsets[0] * su) : Eigen::Vector3d(sk.offsets[j] * su);
      if (j == 0) o.channels = {ChannelType::Xposition, ChannelType::Yposition, ChannelType::Zposition};
      for (ChannelType c : rotation_channels(sk.orders[j])) o.channels.push_back(c);
      for (const auto& e : sj.end_sites) o.end_sites.push_back(e * fu);
      if (o.end_sites.empty() && kids[j].empty()) o.end_sites.push_back(Eigen::Vector3d::Zero());
      ob.joints.push_back(std::move(o));
    }
    ob.assign_columns();
    check_readable_header(out, path);
    return;
  }

  // Full source hierarchy.
  model_of_.assign(N, -1);
  for (int j = 0; j < J; ++j) model_of_[sk.source_index[j]] = j;
  SB_CHECK(model_of_[rig.motion_root] == 0, "[export] {}: the model's root is not the source rig's motion root", path);
  for (int i = 0; i < N; ++i) {
    const BvhJoint& sj = src[i];
    BvhJoint o;
    o.raw_name = sj.raw_name;
    o.name = sj.name;
    o.scene_rest = sj.scene_rest;
    o.parent = sj.parent;
    const int mj = model_of_[i];
    o.offset = (mj > 0) ? Eigen::Vector3d(sk.offsets[mj] * su) : Eigen::Vector3d(sj.offset * fu);
    if (i == 0) o.channels = {ChannelType::Xposition, ChannelType::Yposition, ChannelType::Zposition};
    for (ChannelType c : rotation_channels(sj.rotation_order())) o.channels.push_back(c);
    for (const auto& e : sj.end_sites) o.end_sites.push_back(e * fu);
    ob.joints.push_back(std::move(o));
  }
  ob.assign_columns();
  // A collapsed static root stays static: the chain above the motion root keeps its constant channels
  // and the motion root gets 6 channels (its position in the chain's frame), so the file reads back the
  // same way and drives the user's rig as the source did.
  chain_ = !rig.collapsed.empty();
  if (chain_) {
    auto& mr = ob.joints[rig.motion_root].channels;
    mr.insert(mr.begin(), {ChannelType::Xposition, ChannelType::Yposition, ChannelType::Zposition});
    ob.assign_columns();
  }
  for (int c : rig.collapsed) {
    pc_ += Rc_ * rig.rest_translation[c];
    Rc_ = Rc_ * rig.rest_first[c];
  }
  rest_.assign(N, Eigen::Matrix3d::Identity());
  for (int i = 0; i < N; ++i) {
    if (opt.dropped_pose == DroppedPose::mean)
      rest_[i] = rig.rest_mean[i];
    else if (opt.dropped_pose == DroppedPose::first)
      rest_[i] = rig.rest_first[i];
  }
  for (int c : rig.collapsed) rest_[c] = rig.rest_first[c];  // collapsed roots are constant by definition
  check_readable_header(out, path);
}

void BvhExporter::frames(const Motion& m, int from, int count, int64_t first, double* values) const {
  const Skeleton& sk = sk_;
  const SourceRig& rig = rig_;
  const int J = sk.num_joints();
  SB_CHECK(
      from >= 0 && count >= 0 && from + count <= m.frames && m.rotations.size() == static_cast<size_t>(m.frames) * J,
      "[export] {}: motion has no frames or wrong size", path_);
  const BvhSkeleton& ob = header_.skeleton;
  const size_t nch = static_cast<size_t>(ob.num_channels);
  const double su = su_, fu = fu_;
  const Eigen::Matrix3d upT = upT_;
  if (opt_.rig == ExportRig::kept) {
    for (int i0 = 0; i0 < count; ++i0) {
      const int t = from + i0;
      double* f = values + static_cast<size_t>(i0) * nch;
      const Eigen::Vector3d p = upT * m.root_positions[t] * su;
      f[0] = p.x(), f[1] = p.y(), f[2] = p.z();
      put_rotation(f + 3, upT * m.rot(t, 0, J), sk.orders[0]);
      for (int i = 1; i < J; ++i)
        put_rotation(f + ob.joints[i].first_channel, m.rot(t, order_[i], J), sk.orders[order_[i]]);
    }
  } else {
    const auto& src = rig.bvh.joints;
    const int N = static_cast<int>(src.size());
    const bool chain = chain_;
    for (int i0 = 0; i0 < count; ++i0) {
      const int t = from + i0;
      double* f = values + static_cast<size_t>(i0) * nch;
      const Eigen::Vector3d pw = upT * m.root_positions[t] * su;  // motion root, output units, file frame
      const Eigen::Vector3d p0 = chain ? Eigen::Vector3d(rig.rest_translation[0] * fu) : pw;
      f[0] = p0.x(), f[1] = p0.y(), f[2] = p0.z();
      if (chain) {
        const Eigen::Vector3d pl = Rc_.transpose() * (pw - pc_ * fu);
        double* g = f + ob.joints[rig.motion_root].first_channel;
        g[0] = pl.x(), g[1] = pl.y(), g[2] = pl.z();
      }
      const Eigen::Matrix3d G = upT * m.rot(t, 0, J);
      for (int i = 0; i < N; ++i) {
        const int rc = ob.joints[i].first_channel + ((i == 0 || (chain && i == rig.motion_root)) ? 3 : 0);
        const EulerOrder o = src[i].rotation_order();
        const int mj = model_of_[i];
        if (i == rig.motion_root)
          put_rotation(f + rc, Rc_.transpose() * G, o);
        else if (mj > 0)
          put_rotation(f + rc, m.rot(t, mj, J), o);
        else
          put_rotation(f + rc, rest_[i], o);
      }
    }
  }
  check_readable_values(values, static_cast<size_t>(count) * nch, static_cast<int>(nch), first, path_);
}

BvhData export_bvh(const Skeleton& sk, const SourceRig& rig, const Motion& m, const ExportOptions& opt,
                   const std::string& path) {
  const int J = sk.num_joints();
  SB_CHECK(m.frames >= 1 && m.rotations.size() == static_cast<size_t>(m.frames) * J,
           "[export] {}: motion has no frames or wrong size", path);
  const BvhExporter ex(sk, rig, opt, m.frame_time, m.frames, path);
  BvhData out = ex.header();
  out.values.resize(static_cast<size_t>(m.frames) * out.skeleton.num_channels);
  ex.frames(m, 0, m.frames, 0, out.values.data());
  return out;
}

}  // namespace sb::io
