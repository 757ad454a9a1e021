// Options text -> typed Settings (model/config/settings.h): the one place where option values are compared as
// text. Each choice option is mapped through a table that must name every choice the option table
// (model/config/options_table.cpp) allows, so a choice added there without a meaning here is an error at the
// first parse, not a silent default (tests/model/test_settings.cpp parses every choice of every option).
#include "model/config/settings.h"

#include <algorithm>
#include <utility>

#include "base/check.h"

namespace sb::model {

namespace {

// The value of choice option `name` among `texts`, as the matching entry of `values`.
template <class E>
E pick(const Options& o, const char* name, std::initializer_list<const char*> texts, std::initializer_list<E> values) {
  SB_CHECK(texts.size() == values.size(), "[options] {}: {} texts for {} values", name, texts.size(), values.size());
  const std::string& v = o.str(name);
  auto e = values.begin();
  for (const char* text : texts) {
    if (v == text) return *e;
    ++e;
  }
  SB_FAIL("[options] {}={}: no meaning for this value in model/config/settings.cpp (expected {})", name, v,
          allowed_text(option_spec(name)));
}

}  // namespace

Settings::Settings(const Options& o) {
  bvh_strict = o.flag("bvh_strict");
  up_axis = o.str("up_axis")[0];
  skeleton_family = o.str("skeleton_family");
  joints = o.name_list("joints");
  contacts = o.name_list("contacts");
  if (o.str("contact_threshold") != "auto") contact_threshold = o.f64("contact_threshold");
  contact_order = pick(o, "contact_order", {"ganimator", "blend_code"},
                       {io::ContactOrder::ganimator, io::ContactOrder::blend_code});
  unit_scale = o.str("unit_scale");
  fps_mode = io::parse_fps_mode(o.str("fps_mode"));
  rot6d = pick(o, "rot6d", {"rows", "columns"}, {io::Rot6d::rows, io::Rot6d::columns});

  topology.neighbour_dist = static_cast<int>(o.i64("neighbour_dist"));
  topology.enforce_contact = o.flag("enforce_contact");

  stages = static_cast<int>(o.i64("stages"));
  pyramid = pick(o, "pyramid", {"ganimator", "blend_code"}, {io::PyramidRate::ganimator, io::PyramidRate::blend_code});
  noise = pick(o, "noise", {"per_channel", "broadcast"}, {TrainingNoise::per_channel, TrainingNoise::broadcast});
  zstar = pick(o, "zstar", {"normal", "uniform"}, {ZstarDraw::normal, ZstarDraw::uniform});
  group_size = static_cast<int>(o.i64("group_size"));

  idmap_resample = pick(o, "idmap_resample", {"direct", "cascade"}, {IdMapResample::direct, IdMapResample::cascade});
  id_encoding = parse_id_encoding(o.str("id_encoding"));
  cond_type = pick(o, "cond_type", {"spade", "film"}, {Modulation::spade, Modulation::film});
  const std::string& cs = o.str("cond_stages");
  if (cs == "group1")
    cond_stages = CondStages::group1;
  else if (cs == "all")
    cond_stages = CondStages::all;
  else if (cs == "none")
    cond_stages = CondStages::none;
  else {
    cond_stages = CondStages::list;
    cond_stage_list = o.int_list("cond_stages");
  }
  cond_norm = pick(o, "cond_norm", {"none", "instance", "batch"},
                   {kern::NormKind::None, kern::NormKind::Instance, kern::NormKind::Batch});
  cond_position = pick(o, "cond_position", {"after_residual", "before_block"},
                       {ModulationPosition::after_residual, ModulationPosition::before_block});

  gp_alpha = pick(o, "gp_alpha", {"per_element", "per_step"}, {GpAlpha::per_element, GpAlpha::per_step});
  critic = pick(o, "critic", {"blend_code", "ganimator"}, {CriticLoss::blend_code, CriticLoss::ganimator});
  pool_size = o.i64("pool_size");
  contact_loss = pick(o, "contact_loss", {"every_stage", "paper"}, {ContactLoss::every_stage, ContactLoss::paper});
  lambda_adv = o.f64("lambda_adv");
  lambda_rec = o.f64("lambda_rec");
  lambda_con = o.f64("lambda_con");
  lambda_gp = o.f64("lambda_gp");
  gp_path = pick(o, "gp_path", {"fused", "composite"}, {GpPath::fused, GpPath::composite});

  batching = pick(o, "batching", {"per_motion", "crop_common", "loop_common", "sequential_steps"},
                  {Batching::per_motion, Batching::crop_common, Batching::loop_common, Batching::sequential_steps});
  iterations = o.i64("iterations");
  critic_steps = o.i64("critic_steps");
  lr = o.f64("lr");
  beta1 = o.f64("beta1");
  beta2 = o.f64("beta2");
  adam_eps = o.f64("adam_eps");
  seed = static_cast<uint64_t>(o.i64("seed"));  // validated >= 0

  infer_noise = pick(o, "infer_noise", {"stage1", "all_stages"}, {InferNoise::stage1, InferNoise::all_stages});
  root_start = pick(o, "root_start", {"dominant", "origin"}, {RootStart::dominant, RootStart::origin});
  export_rig = io::parse_export_rig(o.str("export_rig"));
  dropped_pose = io::parse_dropped_pose(o.str("dropped_pose"));
  if (o.str("skeleton_from") != "dominant") skeleton_from = static_cast<int>(o.i64("skeleton_from"));
  export_units = io::parse_export_units(o.str("export_units"));
  // "on" is the value older model files and scripts carry: the default method.
  foot_fix = o.str("foot_fix") != "off";
  foot_fix_with.method =
      pick(o, "foot_fix", {"robust", "on", "ganimator", "off"},
           {FootFixMethod::robust, FootFixMethod::robust, FootFixMethod::ganimator, FootFixMethod::robust});
  foot_fix_with.gate = o.f64("foot_fix_gate");
  foot_fix_with.enter = o.f64("foot_fix_enter");
  foot_fix_with.max_drift = o.f64("foot_fix_max_drift");
  foot_fix_with.min_run = static_cast<int>(o.i64("foot_fix_min_run"));
  foot_fix_with.max_window = static_cast<int>(o.i64("foot_fix_max_window"));
  foot_fix_with.iterations = static_cast<int>(o.i64("foot_fix_iters"));
  foot_fix_with.lr = o.f64("foot_fix_lr");
  foot_fix_with.window = static_cast<int>(o.i64("foot_fix_window"));

  eval_orthonormalised = pick(o, "eval_feats", {"raw", "orthonormalised"}, {false, true});
  coverage_gen2gt = pick(o, "coverage", {"gt2gen", "gen2gt"}, {false, true});
  l2_joints = pick(o, "l2_joints", {"blend_code", "anatomical"}, {L2Joints::blend_code, L2Joints::anatomical});
  eval_samples = o.i64("eval_samples");
  eval_seed = static_cast<uint64_t>(o.i64("eval_seed"));

  tf32 = o.flag("tf32");
}

std::vector<int64_t> Settings::conditioned_stages(int64_t S) const {
  SB_CHECK(S >= 1, "[options] conditioned_stages needs S >= 1, got {}", S);
  std::vector<int64_t> out;
  switch (cond_stages) {
    case CondStages::none:
      return out;
    case CondStages::all:
    case CondStages::group1: {
      const int64_t last = cond_stages == CondStages::all ? S : std::min<int64_t>(S, group_size);
      for (int64_t s = 1; s <= last; ++s) out.push_back(s);
      return out;
    }
    case CondStages::list:
      break;
  }
  for (int64_t s : cond_stage_list)
    SB_CHECK(s <= S, "[options] cond_stages={}: stage {} does not exist (this model has {} stages)",
             fmt::join(cond_stage_list, ","), s, S);
  return cond_stage_list;
}

IdEncoding Settings::id_encoding_for(int64_t K) const {
  if (id_encoding != IdEncoding::automatic) return id_encoding;
  return K <= 2 ? IdEncoding::scalar : IdEncoding::onehot;
}

}  // namespace sb::model
