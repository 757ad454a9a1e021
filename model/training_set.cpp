// Loading and preparing the training motions (model/training_set.h).
#include "model/training_set.h"

#include <cmath>
#include <filesystem>

#include "io/contacts.h"
#include "io/features.h"
#include "io/pyramid.h"
#include "model/idmap.h"

namespace sb::model {

namespace {

double parse_time(const std::string& tok, const std::string& arg) {
  SB_CHECK(!tok.empty(), "[clip] {}: expected PATH@FROM:TO with times in frames (at 30 fps) or seconds ('2s')", arg);
  const bool seconds = tok.back() == 's';
  const std::string num = seconds ? tok.substr(0, tok.size() - 1) : tok;
  char* end = nullptr;
  const double v = std::strtod(num.c_str(), &end);
  SB_CHECK(!num.empty() && end && *end == '\0' && std::isfinite(v) && v >= 0,
           "[clip] {}: '{}' is not a time (frames at 30 fps, or seconds like '2s')", arg, tok);
  return seconds ? v : v / 30.0;
}

}  // namespace

ClipArg parse_clip_arg(const std::string& arg) {
  ClipArg c;
  const auto at = arg.rfind('@');
  c.path = at == std::string::npos ? arg : arg.substr(0, at);
  if (at != std::string::npos) {
    const std::string range = arg.substr(at + 1);
    const auto colon = range.find(':');
    SB_CHECK(colon != std::string::npos, "[clip] {}: expected PATH@FROM:TO (e.g. walk.bvh@2s:8s or walk.bvh@60:240)", arg);
    c.from_s = parse_time(range.substr(0, colon), arg);
    c.to_s = parse_time(range.substr(colon + 1), arg);
    SB_CHECK(*c.to_s > *c.from_s, "[clip] {}: the cut ends before it starts", arg);
    // The end is exclusive at the output's 30 fps (@60:240 is 180 frames): stop half a frame before it.
    *c.to_s -= 0.5 / 30.0;
  }
  c.name = std::filesystem::path(c.path).stem().string();
  return c;
}

io::LoadOptions load_options(const Options& opt, bool lenient) {
  io::LoadOptions lo;
  lo.read.strict = opt.flag("bvh_strict") && !lenient;
  lo.select.family = opt.str("skeleton_family");
  lo.select.joints = opt.name_list("joints");
  lo.select.contacts = opt.name_list("contacts");
  if (opt.str("contact_threshold") != "auto") lo.select.contact_threshold = opt.f64("contact_threshold");
  lo.select.contact_order = opt.str("contact_order") == "blend_code" ? io::ContactOrder::blend_code : io::ContactOrder::ganimator;
  lo.unit_scale = opt.str("unit_scale");
  lo.fps_mode = io::parse_fps_mode(opt.str("fps_mode"));
  lo.up_axis = opt.str("up_axis")[0];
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

std::vector<MotionData> load_training_motions(const std::vector<ClipArg>& clips, const Options& opt, bool lenient) {
  SB_CHECK(!clips.empty(), "[train] expected at least one BVH clip");
  std::vector<MotionData> out;
  std::vector<std::string> names;
  for (const auto& c : clips) {
    io::LoadOptions lo = load_options(opt, lenient);
    lo.from_s = c.from_s;
    lo.to_s = c.to_s;
    MotionData m;
    m.name = c.name;
    m.clip = io::load_clip(c.path, lo);
    // The pyramid's own check (io/pyramid) cannot say which clip of several is the short one.
    SB_CHECK(m.clip.motion.frames >= 15,
             "[train] {}: {} frame{} at 30 fps is too short to train on (at least 15: the coarsest pyramid level "
             "floor(T/5) must be >= 3)",
             c.path, m.clip.motion.frames, m.clip.motion.frames == 1 ? "" : "s");
    m.features = io::encode_features(m.clip.skeleton, m.clip.motion, io::contact_labels(m.clip.skeleton, m.clip.motion),
                                     opt.str("rot6d") == "columns" ? io::Rot6d::columns : io::Rot6d::rows);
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

KinematicSkeleton kinematic_skeleton(const io::Skeleton& sk, DType dtype) {
  KinematicSkeleton k;
  k.parents = sk.parents;
  k.contacts = sk.contacts;
  std::vector<double> o;
  for (auto& v : sk.offsets) o.insert(o.end(), {v.x(), v.y(), v.z()});
  k.offsets = from_vector(o, {sk.num_joints(), 3}, dtype);
  return k;
}

TrainingPyramid build_pyramid(const std::vector<MotionData>& motions, const Options& opt) {
  TrainingPyramid p;
  p.K = static_cast<int>(motions.size());
  p.C = motions[0].features.rows();
  const io::PyramidRate rate = opt.str("pyramid") == "blend_code" ? io::PyramidRate::blend_code : io::PyramidRate::ganimator;
  std::vector<int> T;
  for (auto& m : motions) T.push_back(m.frames());
  p.S = io::stage_count(T, static_cast<int>(opt.i64("stages")), rate);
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
    Tensor M = features_tensor(motions[k].features, DType::F64);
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
