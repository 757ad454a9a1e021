// load_clip: the one path from a BVH file to the model's Clip (SPEC §2, in order: read, trim, collapse a
// static root, select joints, units, frame rate). Offsets, not position channels, place non-root joints
// (GANimator's convention), with a warning when the file's translations disagree by > 1% of the bone.
// Checked by tests/io/test_bvh_files.cpp.
#include "io/clip.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"
#include "io/limits.h"
#include "io/units.h"

namespace sb::io {

namespace {

bool channels_constant(const BvhData& b, int j, bool rotations_only, double tol) {
  const BvhJoint& J = b.skeleton.joints[j];
  const double* f0 = b.frame(0);
  const bool carried = !b.rotations.empty();
  for (size_t k = 0; k < J.channels.size(); ++k) {
    if (rotations_only && !is_rotation(J.channels[k])) continue;
    if (carried && is_rotation(J.channels[k])) continue;  // NaN in `values`: the matrices are compared below
    const int c = J.first_channel + static_cast<int>(k);
    for (int t = 1; t < b.frames; ++t)
      if (std::abs(b.frame(t)[c] - f0[c]) > tol * (rotations_only ? 1.0 : std::max(1.0, std::abs(f0[c])))) return false;
  }
  if (!carried || !J.rotation_channel_count()) return true;
  // Carried rotations: the same test on the angles the channels would hold (fill_euler_channels'). A matrix
  // within 1e-12 of frame 0's, entry by entry, moves no angle by 1e-9 degrees away from the gimbal lock, far
  // below either tolerance, and costs no decomposition (a still joint's matrices differ from frame 0's by the
  // rounding of its parents' products).
  const size_t NJ = b.skeleton.joints.size();
  const EulerOrder order = J.rotation_order();
  const Eigen::Matrix3d& R0 = b.rotations[static_cast<size_t>(j)];
  Eigen::Vector3d e0(NAN, NAN, NAN);
  for (int t = 1; t < b.frames; ++t) {
    const Eigen::Matrix3d& R = b.rotations[t * NJ + static_cast<size_t>(j)];
    if ((R - R0).cwiseAbs().maxCoeff() <= 1e-12) continue;
    if (std::isnan(e0[0])) e0 = matrix_to_euler(R0, order);
    const Eigen::Vector3d e = matrix_to_euler(R, order);
    for (int a = 0; a < J.rotation_channel_count(); ++a)
      if (std::abs(e[a] - e0[a]) > tol * (rotations_only ? 1.0 : std::max(1.0, std::abs(e0[a])))) return false;
  }
  return true;
}

// Composite constant transform of the collapsed chain: world of the motion root's parent frame.
struct RootFrame {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
};

RootFrame collapsed_frame(const BvhData& b, const std::vector<int>& collapsed) {
  RootFrame f;
  for (int c : collapsed) {
    const BvhJoint& J = b.skeleton.joints[c];
    f.p = f.p + f.R * joint_local_translation(J, b.frame(0));
    f.R = f.R * b.local_rotation(0, c);
  }
  return f;
}

}  // namespace

SourceAnalysis analyse_source(const BvhData& b, const Eigen::Matrix3d& up) {
  SourceAnalysis a;
  const auto& js = b.skeleton.joints;
  const auto kids = b.skeleton.children();
  int r = 0;
  // A root whose channels never change and that has exactly one child joint is an extra static root.
  while (kids[r].size() == 1 && channels_constant(b, r, false, 1e-6)) {
    a.collapsed.push_back(r);
    r = kids[r][0];
  }
  a.motion_root = r;
  // Collapsed roots have one child each, so every remaining joint is below r and comes after it.
  const int n = static_cast<int>(js.size()) - r;
  JointView& v = a.view;
  for (int k = 0; k < n; ++k) {
    v.source.push_back(r + k);
    v.names.push_back(js[r + k].name);
    v.parents.push_back(k == 0 ? -1 : js[r + k].parent - r);
    v.constant_rotation.push_back(channels_constant(b, r + k, true, 1e-4));
  }
  // World heights (internal +Y up) with the motion convention: root from its channels, others by OFFSET.
  const RootFrame rf = collapsed_frame(b, a.collapsed);
  std::vector<double> hdiff(b.frames);
  std::vector<std::vector<double>> heights(n, std::vector<double>(b.frames));
  std::vector<Eigen::Matrix3d> G(n);
  std::vector<Eigen::Vector3d> P(n);
  for (int t = 0; t < b.frames; ++t) {
    const double* f = b.frame(t);
    G[0] = up * rf.R * b.local_rotation(t, r);
    P[0] = up * (rf.p + rf.R * joint_local_translation(js[r], f));
    double lo = P[0].y();
    for (int k = 1; k < n; ++k) {
      const int p = v.parents[k];
      G[k] = G[p] * b.local_rotation(t, r + k);
      P[k] = P[p] + G[p] * js[r + k].offset;
      lo = std::min(lo, P[k].y());
    }
    for (int k = 0; k < n; ++k) heights[k][t] = P[k].y();
    hdiff[t] = P[0].y() - lo;
  }
  a.h_file_units = median(hdiff);
  for (int k = 0; k < n; ++k) v.median_height.push_back(median(heights[k]));
  return a;
}

// stream_clip on `full`; with `owned` (== &full) the frames are trimmed in place instead of copied (no
// second copy of the file's numbers is ever held).
struct StreamedClipBuilder {
  static StreamedClip build(const BvhData& full, BvhData* owned, const LoadOptions& opt);
};

StreamedClip StreamedClipBuilder::build(const BvhData& full, BvhData* owned, const LoadOptions& opt) {
  StreamedClip out;
  Clip& clip = out.clip;
  clip.path = full.path;
  clip.warnings = full.warnings;

  // 1. Trim by time on the source time line.
  const FrameRange fr = trim_range(full.frames, full.frame_time, opt.from_s, opt.to_s, full.path);
  // An end past the clip is cut to its last frame; say so (a whole frame of slack: the CLI's exclusive
  // ends sit half a 30 fps frame before the named one).
  const double dur = (full.frames - 1) * full.frame_time;
  if (opt.to_s && *opt.to_s > dur + full.frame_time)
    clip.warnings.push_back(
        fmt::format("[clip] {}: the cut ends at {:.3f} s, past the clip's end ({} frames, {:.3f} s); "
                    "clamped to its last frame",
                    full.path, *opt.to_s, full.frames, full.frames * full.frame_time));
  const size_t C = full.skeleton.num_channels;
  // Carried rotations (a scene file's, io/bvh.h) are trimmed with the values.
  const size_t NR = full.rotations.empty() ? 0 : full.skeleton.joints.size();
  BvhData& b = out.source_;
  if (owned) {
    b = std::move(*owned);  // `full` is gone from here on
    b.values.erase(b.values.begin() + static_cast<long>((fr.last + 1) * C), b.values.end());
    b.values.erase(b.values.begin(), b.values.begin() + static_cast<long>(fr.first * C));
    if (NR) {
      b.rotations.erase(b.rotations.begin() + static_cast<long>((fr.last + 1) * NR), b.rotations.end());
      b.rotations.erase(b.rotations.begin(), b.rotations.begin() + static_cast<long>(fr.first * NR));
    }
  } else {
    b.path = full.path;
    b.skeleton = full.skeleton;
    b.frame_time = full.frame_time;
    b.values.assign(full.values.begin() + fr.first * C, full.values.begin() + (fr.last + 1) * C);
    if (NR) b.rotations.assign(full.rotations.begin() + fr.first * NR, full.rotations.begin() + (fr.last + 1) * NR);
  }
  b.frames = fr.last - fr.first + 1;
  b.header_frames = b.frames;

  // 2. Up axis and static-root collapse.
  Eigen::Matrix3d up = Eigen::Matrix3d::Identity();
  SB_CHECK(opt.up_axis == 'y' || opt.up_axis == 'z', "[clip] up axis must be y or z, got '{}'", opt.up_axis);
  if (opt.up_axis == 'z') up = axis_rotation(0, -3.14159265358979323846 / 2);  // (x, y, z) -> (x, z, -y)
  SourceAnalysis an = analyse_source(b, up);
  const auto& js = b.skeleton.joints;
  if (!an.collapsed.empty())
    clip.warnings.push_back(fmt::format(
        "[skeleton] {}: static root '{}'{} collapsed; '{}' is the root", b.path, js[an.collapsed[0]].name,
        an.collapsed.size() > 1 ? fmt::format(" and {} more", an.collapsed.size() - 1) : "", js[an.motion_root].name));

  // 3. Family and kept joints.
  const Selection sel = select_skeleton(an.view, opt.select, b.path);

  // 4. Units.
  const UnitDecision ud =
      decide_unit_scale(opt.unit_scale, sel.family, sel.family_scale, an.h_file_units, js[0].offset.y());
  if (!ud.warning.empty()) clip.warnings.push_back(ud.warning);
  const double s = ud.scale;
  clip.unit_scale = s;
  clip.unit_rule = ud.rule;
  clip.hip_height_m = an.h_file_units * s;

  // 5. Skeleton of kept joints.
  Skeleton& sk = clip.skeleton;
  sk.family = sel.family;
  sk.contact_threshold = sel.contact_threshold;
  sk.parents = sel.parents;
  sk.contacts = sel.contacts;
  const RootFrame rf = collapsed_frame(b, an.collapsed);
  const int J = static_cast<int>(sel.kept.size());
  for (int m = 0; m < J; ++m) {
    const int src = an.view.source[sel.kept[m]];
    sk.names.push_back(js[src].name);
    sk.source_index.push_back(src);
    sk.orders.push_back(js[src].rotation_order());
    if (m == 0)
      sk.offsets.push_back(s * (up * (rf.p + rf.R * js[src].offset)));
    else
      sk.offsets.push_back(s * js[src].offset);
    // The model stores offsets in metres within the shared bound (io/limits.h): refused here, not at load.
    const double mag = sk.offsets.back().cwiseAbs().maxCoeff();
    SB_CHECK(std::isfinite(mag) && mag <= limits::kMaxMagnitude,
             "[clip] {}:{}: joint '{}': its OFFSET is {:g} m after scaling by x{:g}, more than {:g} m", b.path,
             js[src].line, limits::printable(js[src].raw_name), mag, s, limits::kMaxMagnitude);
  }

  // Position channels on non-root joints are ignored; say so when they move the joint off its OFFSET.
  {
    int moved = 0;
    std::string first;
    for (int m = 1; m < J; ++m) {
      const BvhJoint& jj = js[sk.source_index[m]];
      if (!jj.has_position_channels()) continue;
      const double len = jj.offset.norm();
      double dev = 0;
      for (int t = 0; t < b.frames; ++t)
        dev = std::max(dev, (joint_local_translation(jj, b.frame(t)) - jj.offset).norm());
      if (dev > std::max(0.01 * len, 1e-5)) {
        if (!moved++) first = fmt::format("'{}' by up to {:.3g} (bone {:.3g})", jj.name, dev, len);
      }
    }
    if (moved)
      clip.warnings.push_back(
          fmt::format("[bvh] {}: {} joint(s) have translation channels deviating > 1% of the bone "
                      "length from their OFFSET (first: {}); OFFSETs are used",
                      b.path, moved, first));
  }

  // 6. How a source frame becomes the motion's (StreamedClip::source_frame).
  const int root = an.motion_root;
  out.up_ = up;
  out.root_rotation_ = rf.R;
  out.root_translation_ = rf.p;
  out.scale_ = s;
  out.root_ = root;

  // 7. What export needs: the full hierarchy and the rest pose of every source joint.
  SourceRig& rig = clip.rig;
  rig.bvh = b.skeleton;
  rig.unit_scale = s;
  rig.collapsed = an.collapsed;
  rig.motion_root = root;
  rig.up = up;
  const size_t NJ = js.size();
  rig.rest_first.resize(NJ);
  rig.rest_mean.resize(NJ);
  rig.rest_translation.resize(NJ);
  for (size_t j = 0; j < NJ; ++j) {
    const int jj = static_cast<int>(j);
    rig.rest_first[j] = b.local_rotation(0, jj);
    rig.rest_translation[j] = joint_local_translation(js[j], b.frame(0));
    Eigen::Matrix3d acc = Eigen::Matrix3d::Zero();
    for (int t = 0; t < b.frames; ++t) acc += b.local_rotation(t, jj);
    rig.rest_mean[j] = project_to_rotation(acc / b.frames);
  }

  // 8. Frame rate.
  out.plan_ = plan_frame_rate(b.frames, b.frame_time, opt.fps_mode);
  clip.motion.frame_time = out.plan_.frame_time;
  clip.source_frame_time = b.frame_time;
  clip.source_frames = b.frames;
  clip.fps_rule = out.plan_.rule;
  clip.family_notes = sel.notes;
  return out;
}

void StreamedClip::source_frame(int t, Eigen::Matrix3d* rot, Eigen::Vector3d* root) const {
  const auto& js = source_.skeleton.joints;
  const Skeleton& sk = clip.skeleton;
  const double* f = source_.frame(t);
  rot[0] = up_ * root_rotation_ * source_.local_rotation(t, root_);
  *root = scale_ * (up_ * (root_translation_ + root_rotation_ * joint_local_translation(js[root_], f)));
  for (int m = 1; m < sk.num_joints(); ++m) rot[m] = source_.local_rotation(t, sk.source_index[m]);
}

Motion StreamedClip::motion(int first, int count) const {
  SB_CHECK(first >= 0 && count >= 0 && first + count <= frames(), "[clip] frames {}..{} of a {}-frame motion", first,
           first + count, frames());
  SB_CHECK(!released_, "[clip] {}: the source frames were released", clip.path);
  const int J = clip.skeleton.num_joints();
  Motion o;
  o.frame_time = plan_.frame_time;
  o.frames = count;
  o.rotations.resize(static_cast<size_t>(count) * J);
  o.root_positions.resize(count);
  // An interpolated frame blends two source frames as apply_frame_plan does (the same arithmetic).
  std::vector<Eigen::Matrix3d> ra(J), rb(J);
  Eigen::Vector3d pa, pb;
  for (int i = 0; i < count; ++i) {
    const int m = first + i, a = plan_.i0[m], b = plan_.i1[m];
    const double w = plan_.w[m];
    if (w == 0.0) {
      source_frame(a, &o.rot(i, 0, J), &o.root_positions[i]);
    } else {
      source_frame(a, ra.data(), &pa);
      source_frame(b, rb.data(), &pb);
      for (int j = 0; j < J; ++j) o.rot(i, j, J) = slerp_shortest(ra[j], rb[j], w);
      o.root_positions[i] = (1 - w) * pa + w * pb;
    }
  }
  return o;
}

void StreamedClip::release() {
  std::vector<double>().swap(source_.values);
  std::vector<Eigen::Matrix3d>().swap(source_.rotations);
  released_ = true;
}

namespace {

Clip whole(StreamedClip&& sc) {
  Motion m = sc.motion(0, sc.frames());
  sc.release();
  Clip c = std::move(sc.clip);
  c.motion = std::move(m);
  return c;
}

// A scene file's numbers are metres (read_scene): with unit_scale = auto they are kept when they give a
// plausible hip height (0.3-3 m); otherwise the BVH rule decides. Returns the options to build with and
// sets `rule` to the unit rule's words when the file's metres are kept.
LoadOptions scene_options(const BvhData& bvh, const LoadOptions& opt, std::string* rule) {
  if (opt.unit_scale != "auto") return opt;
  Eigen::Matrix3d up = Eigen::Matrix3d::Identity();
  if (opt.up_axis == 'z') up = axis_rotation(0, -3.14159265358979323846 / 2);
  const double hip = analyse_source(bvh, up).h_file_units;  // metres
  if (!(hip >= 0.3 && hip <= 3.0)) return opt;
  LoadOptions metres = opt;
  metres.unit_scale = "1";
  *rule = fmt::format("the file's unit, metres (hip height {:.3f} m is plausible)", hip);
  return metres;
}

StreamedClip stream_scene(BvhData&& bvh, const LoadOptions& opt) {
  std::string rule;
  const LoadOptions o = scene_options(bvh, opt, &rule);
  StreamedClip sc = StreamedClipBuilder::build(bvh, &bvh, o);
  if (!rule.empty()) sc.clip.unit_rule = rule;
  return sc;
}

}  // namespace

StreamedClip stream_clip(const std::string& path, const LoadOptions& opt) {
  if (is_scene_path(path)) {
    SceneChoice rotations = opt.scene;  // the reader's matrices, not Euler channels (io/bvh.h)
    rotations.euler_channels = false;
    return stream_scene(read_scene(path, rotations), opt);
  }
  return stream_clip(read_bvh(path, opt.read), opt);
}

StreamedClip stream_clip(BvhData&& b, const LoadOptions& opt) { return StreamedClipBuilder::build(b, &b, opt); }

Clip load_clip(const std::string& path, const LoadOptions& opt) { return whole(stream_clip(path, opt)); }

Clip clip_from_scene(BvhData&& bvh, const LoadOptions& opt) { return whole(stream_scene(std::move(bvh), opt)); }

Clip clip_from_bvh(BvhData&& b, const LoadOptions& opt) { return whole(StreamedClipBuilder::build(b, &b, opt)); }

Clip clip_from_bvh(const BvhData& full, const LoadOptions& opt) {
  return whole(StreamedClipBuilder::build(full, nullptr, opt));
}

int Skeleton::index_of(const std::string& n) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == n) return static_cast<int>(i);
  return -1;
}

}  // namespace sb::io
