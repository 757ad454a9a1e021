// Loading and preparing the training motions (model/train/training_set.h).
#include "model/train/training_set.h"

#include <cmath>

#include "io/contacts.h"
#include "io/features.h"
#include "io/limits.h"
#include "io/pyramid.h"
#include "model/infer/idmap.h"

namespace sb::model {

io::LoadOptions load_options(const Settings& st, bool lenient) {
  io::LoadOptions lo;
  lo.read.strict = st.bvh_strict && !lenient;
  lo.select.family = st.skeleton_family;
  lo.select.joints = st.joints;
  lo.select.contacts = st.contacts;
  if (st.contact_threshold) lo.select.contact_threshold = *st.contact_threshold;
  lo.select.contact_order = st.contact_order;
  lo.unit_scale = st.unit_scale;
  lo.fps_mode = st.fps_mode;
  lo.up_axis = st.up_axis;
  return lo;
}

void check_same_skeleton(const std::vector<MotionData>& motions) {
  const auto& a = motions[0].clip.skeleton;
  for (size_t k = 1; k < motions.size(); ++k) {
    const auto& b = motions[k].clip.skeleton;
    const int n = std::min(a.num_joints(), b.num_joints());
    for (int j = 0; j < n; ++j) {
      SB_CHECK(a.names[j] == b.names[j] && a.parents[j] == b.parents[j],
               "[train] {} and {} have different skeletons: kept joint {} is '{}' (parent {}) in the first and '{}' "
               "(parent {}) in the second",
               motions[0].clip.path, motions[k].clip.path, j, a.names[j], a.parents[j], b.names[j], b.parents[j]);
    }
    SB_CHECK(a.num_joints() == b.num_joints(), "[train] {} keeps {} joints but {} keeps {}; first extra joint '{}'",
             motions[0].clip.path, a.num_joints(), motions[k].clip.path, b.num_joints(),
             a.num_joints() > b.num_joints() ? a.names[n] : b.names[n]);
    SB_CHECK(a.contacts == b.contacts, "[train] {} and {} use different contact joints", motions[0].clip.path,
             motions[k].clip.path);
  }
}

std::vector<MotionData> load_training_motions(const std::vector<ClipSource>& clips, const Settings& st, bool lenient) {
  SB_CHECK(!clips.empty(), "[train] expected at least one BVH clip");
  // A model holds at most kMaxMotions clips (its file's reader refuses more): said before any clip is read.
  SB_CHECK(clips.size() <= static_cast<size_t>(io::limits::kMaxMotions),
           "[train] {} clips given; a model holds at most {} (nothing was loaded or trained)", clips.size(),
           io::limits::kMaxMotions);
  std::vector<MotionData> out;
  std::vector<std::string> names;
  for (const auto& c : clips) {
    io::LoadOptions lo = load_options(st, lenient);
    lo.from_s = c.from_s;
    lo.to_s = c.to_s;
    lo.scene = c.scene;
    MotionData m;
    m.name = c.name;
    m.clip = io::load_clip(c.path, lo);
    // What a model file can hold (io/limits.h; its reader checks the same bounds).
    SB_CHECK(m.clip.skeleton.num_joints() <= io::limits::kMaxKeptJoints,
             "[train] {}: keeps {} joints; a model holds at most {} (choose fewer with --joints)", c.path,
             m.clip.skeleton.num_joints(), io::limits::kMaxKeptJoints);
    SB_CHECK(m.clip.skeleton.num_contacts() <= io::limits::kMaxContacts,
             "[train] {}: has {} contact joints; a model holds at most {}", c.path, m.clip.skeleton.num_contacts(),
             io::limits::kMaxContacts);
    SB_CHECK(m.name.size() <= io::limits::kMaxClipNameBytes, "[train] {}: the clip name is {} bytes, at most {}",
             c.path, m.name.size(), io::limits::kMaxClipNameBytes);
    // The pyramid's own check (io/pyramid) cannot say which clip of several is the short one.
    SB_CHECK(m.clip.motion.frames >= 15,
             "[train] {}: {} frame{} at 30 fps is too short to train on (at least 15: the coarsest pyramid level "
             "floor(T/5) must be >= 3)",
             c.path, m.clip.motion.frames, m.clip.motion.frames == 1 ? "" : "s");
    m.features = io::encode_features(m.clip.skeleton, m.clip.motion, io::contact_labels(m.clip.skeleton, m.clip.motion),
                                     st.rot6d);
    m.begin = io::begin_position(m.clip.motion);
    names.push_back(m.name);
    out.push_back(std::move(m));
  }
  // Two cuts of one file get distinct names (walk, walk#2) so maps can address them.
  for (size_t i = 0; i < names.size(); ++i) {
    int dup = 1;
    for (size_t j = 0; j < i; ++j)
      if (out[j].name == names[i] || out[j].name.rfind(names[i] + "#", 0) == 0) ++dup;
    if (dup > 1) out[i].name = fmt::format("{}#{}", names[i], dup);
  }
  std::vector<std::string> final_names;
  for (auto& m : out) final_names.push_back(m.name);
  check_clip_names(final_names);
  check_same_skeleton(out);
  return out;
}

Tensor features_tensor(const Eigen::MatrixXd& f, DType dtype) {
  std::vector<double> v(static_cast<size_t>(f.size()));
  for (int64_t c = 0; c < f.rows(); ++c)
    for (int64_t t = 0; t < f.cols(); ++t) v[c * f.cols() + t] = f(c, t);
  return from_vector(v, {f.rows(), f.cols()}, dtype);
}

Eigen::MatrixXd tensor_features(const Tensor& t, int64_t C) {
  std::vector<double> v = t.to_vector();
  const int64_t T = static_cast<int64_t>(v.size()) / C;
  Eigen::MatrixXd f(C, T);
  for (int64_t c = 0; c < C; ++c)
    for (int64_t s = 0; s < T; ++s) f(c, s) = v[c * T + s];
  return f;
}

Eigen::MatrixXd tensor_features(const Tensor& t) {
  SB_CHECK(t.dim() == 2, "[model] expected a (C, T) tensor, got {}", t.describe());
  return tensor_features(t, t.size(0));
}

namespace {
void scale_root_velocity(Eigen::MatrixXd& f, double factor) {
  SB_CHECK(f.rows() >= 6 && f.rows() % 6 == 0, "[features] expected 6E rows, got {}", f.rows());
  if (factor == 1) return;
  f.row(f.rows() - 6) *= factor;
  f.row(f.rows() - 4) *= factor;
}
}  // namespace

Eigen::MatrixXd network_features(Eigen::MatrixXd physical, double factor) {
  scale_root_velocity(physical, factor);
  return physical;
}

Eigen::MatrixXd physical_features(Eigen::MatrixXd network, double factor) {
  scale_root_velocity(network, 1.0 / factor);
  return network;
}

Tensor root_velocity_factors(const Tensor& like, const Segs& segs, int64_t C, double factor) {
  SB_CHECK(C >= 6 && C % 6 == 0, "[features] expected 6E channels, got {}", C);
  std::vector<double> v;
  v.reserve(static_cast<size_t>(C * segs->total));
  // Ragged layout: motion j's (C, L_j) block after the blocks before it (engine/segments.h).
  for (int64_t j = 0; j < segs->count(); ++j)
    for (int64_t c = 0; c < C; ++c)
      v.insert(v.end(), static_cast<size_t>(segs->len[j]), c == C - 6 || c == C - 4 ? factor : 1.0);
  return from_vector(v, like.shape(), like.dtype()).to(like.device());
}

Tensor contact_label_rows(const Tensor& like, const Segs& segs, int64_t C, int J, int nc) {
  SB_CHECK(nc >= 0 && 6 * (static_cast<int64_t>(J) + nc) < C,
           "[features] {} joints and {} contacts do not fit {} channels", J, nc, C);
  std::vector<double> v;
  v.reserve(static_cast<size_t>(C * segs->total));
  auto is_label = [&](int64_t c) { return c >= 6 * J && c < 6 * (J + nc) && c % 6 == 0; };
  for (int64_t j = 0; j < segs->count(); ++j)
    for (int64_t c = 0; c < C; ++c) v.insert(v.end(), static_cast<size_t>(segs->len[j]), is_label(c) ? 1.0 : 0.0);
  return from_vector(v, like.shape(), like.dtype()).to(like.device());
}

Tensor without_label_gradient(const Tensor& F, const Tensor& keep) {
  SB_CHECK(F.shape() == keep.shape(), "[features] the label mask has {} elements, the features {}", keep.numel(),
           F.numel());
  Tensor held = F.detach();
  return ops::add(ops::mul(ops::sub(F, held), keep), held);
}

KinematicSkeleton kinematic_skeleton(const io::Skeleton& sk, DType dtype) {
  KinematicSkeleton k;
  k.parents = sk.parents;
  k.contacts = sk.contacts;
  std::vector<double> o;
  for (auto& v : sk.offsets) o.insert(o.end(), {v.x(), v.y(), v.z()});
  k.offsets = from_vector(o, {sk.num_joints(), 3}, dtype);
  return k;
}

TrainingPyramid build_pyramid(const std::vector<MotionData>& motions, const Settings& st) {
  TrainingPyramid p;
  p.K = static_cast<int>(motions.size());
  p.C = motions[0].features.rows();
  const io::PyramidRate rate = st.pyramid;
  std::vector<int> T;
  for (auto& m : motions) T.push_back(m.frames());
  p.S = io::stage_count(T, st.stages, rate);
  p.lengths.assign(p.S, std::vector<int64_t>(p.K));
  for (int k = 0; k < p.K; ++k) {
    std::vector<int> lv = io::training_levels(T[k], p.S, rate);
    for (int s = 0; s < p.S; ++s) p.lengths[s][k] = lv[s];
  }
  p.full = make_segments(std::vector<int64_t>(T.begin(), T.end()));
  p.segs.resize(p.S);
  p.real.assign(p.S, std::vector<Tensor>(p.K));
  p.amplitude.assign(p.S, std::vector<double>(p.K));
  for (int s = 0; s < p.S; ++s) p.segs[s] = make_segments(p.lengths[s]);
  NoGradGuard ng;
  for (int k = 0; k < p.K; ++k) {
    Tensor M = features_tensor(network_features(motions[k].features, st.root_velocity_scale), DType::F64);
    Tensor prev;
    for (int s = 0; s < p.S; ++s) {
      const int64_t L = p.lengths[s][k];
      Tensor Ms = ops::resample_linear(M, make_segments({T[k]}), make_segments({L}));
      Ms = ops::reshape(Ms, {p.C, L});
      // a_{k,1} = sqrt(mean(M_1^2)); a_{k,s} = sqrt(mean((M_s - resample(M_{s-1}, L_s))^2)), in double.
      Tensor diff = s == 0 ? Ms
                           : ops::sub(Ms, ops::reshape(ops::resample_linear(prev, make_segments({p.lengths[s - 1][k]}),
                                                                            make_segments({L})),
                                                       {p.C, L}));
      p.amplitude[s][k] = std::sqrt(ops::mean(ops::square(diff)).item());
      p.real[s][k] = Ms.to(DType::F32);
      prev = Ms;
    }
  }
  return p;
}

}  // namespace sb::model
