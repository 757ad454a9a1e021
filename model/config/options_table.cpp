// The option table of SPEC.md (model/config/options.h): one entry per `name = default | alt…` the SPEC names,
// plus the settings it fixes as numbers that a user may reasonably want to change (Adam's constants, the
// foot-fix IK, evaluation sample counts), and the presets of SPEC §8. What each value means to the model
// is model/config/settings.cpp. Checked by tests/model/test_options.cpp.
#include <limits>
#include <map>

#include "base/check.h"
#include "io/limits.h"
#include "io/skeleton_family.h"
#include "model/config/option_values.h"
#include "model/config/options.h"

namespace sb::model {

namespace {

using namespace option_text;

constexpr double kInf = std::numeric_limits<double>::infinity();

OptionSpec choice(const char* name, const char* section, std::vector<std::string> choices, const char* help) {
  OptionSpec s;
  s.name = name;
  s.section = section;
  s.kind = OptionKind::Choice;
  s.default_value = choices.front();
  s.choices = std::move(choices);
  s.help = help;
  return s;
}
OptionSpec boolean(const char* name, const char* section, bool def, const char* help) {
  OptionSpec s;
  s.name = name;
  s.section = section;
  s.kind = OptionKind::Bool;
  s.default_value = def ? "true" : "false";
  s.help = help;
  return s;
}
OptionSpec integer(const char* name, const char* section, int64_t def, double lo, double hi, const char* help) {
  OptionSpec s;
  s.name = name;
  s.section = section;
  s.kind = OptionKind::Int;
  s.default_value = std::to_string(def);
  s.min = lo;
  s.max = hi;
  s.help = help;
  return s;
}
OptionSpec real(const char* name, const char* section, double def, double lo, double hi, bool lo_open, bool hi_open,
                const char* help) {
  OptionSpec s;
  s.name = name;
  s.section = section;
  s.kind = OptionKind::Real;
  s.default_value = format_real(def);
  s.min = lo;
  s.max = hi;
  s.min_open = lo_open;
  s.max_open = hi_open;
  s.help = help;
  return s;
}

std::vector<OptionSpec> build_specs() {
  const char* s2 = "§2 motion";
  const char* s3 = "§3 topology";
  const char* s5 = "§5 pyramid and noise";
  const char* s6 = "§6 conditioning";
  const char* s7 = "§7 losses";
  const char* s8 = "§8 training";
  const char* s9 = "§9 inference and export";
  const char* s10 = "§10 evaluation";
  const char* s11 = "§11 compute";
  std::vector<OptionSpec> v;

  // §2
  v.push_back(boolean("bvh_strict", s2, true,
                      "a data-line count that differs from Frames: is an error (false: use the smaller, warn)"));
  v.push_back(choice("up_axis", s2, {"y", "z"}, "the files' up axis (z-up files are turned to +Y up)"));
  {
    OptionSpec s = choice("skeleton_family", s2, {"auto", "generic"},
                          "kept joints and contacts: best complete template (auto), a named one, or the generic rule");
    s.kind = OptionKind::ChoiceOrName;
    for (const auto& f : io::families()) s.names.push_back(f.name);
    v.push_back(s);
  }
  {
    OptionSpec s = choice("joints", s2, {""}, "explicit kept joints, comma-separated (empty: the family's)");
    s.kind = OptionKind::List;
    s.choices.clear();
    v.push_back(s);
    s.name = "contacts";
    s.help = "explicit contact joints, comma-separated, in channel order (empty: the family's)";
    v.push_back(s);
  }
  {
    OptionSpec s = choice("contact_threshold", s2, {"auto"},
                          "contact when a joint moves less than this (m/frame at 30 fps); auto: the family's");
    s.kind = OptionKind::ChoiceOrReal;
    s.min = 0;
    s.min_open = true;
    s.max = 10;
    v.push_back(s);
  }
  v.push_back(choice("contact_order", s2, {"ganimator", "blend_code"},
                     "order of the contact channels (blend_code: LeftToeBase, LeftToe_End, RightToeBase, ...)"));
  {
    OptionSpec s = choice("unit_scale", s2, {"auto", "ganimator"},
                          "metres per file unit: the family's if the hip height is plausible (auto), GANimator's "
                          "(x0.01 if root offset y > 10, x0.14 for cmu31), or a factor");
    s.kind = OptionKind::ChoiceOrReal;
    s.min = 0;
    s.min_open = true;
    s.max = io::limits::kMaxMagnitude;  // the model file's bound on any scale or offset
    v.push_back(s);
  }
  v.push_back(choice(
      "fps_mode", s2, {"auto", "ganimator", "native"},
      "to 30 fps: every n-th frame or resampled (auto), halved while faster than ~60 fps (ganimator), kept (native)"));
  v.push_back(choice("rot6d", s2, {"rows", "columns"},
                     "6D rotation layout: first two rows (GANimator) or first two columns (the blending code)"));

  // §3
  v.push_back(integer("neighbour_dist", s3, 2, 1, 16, "a joint's neighbourhood: joints within this tree distance"));
  v.push_back(boolean("enforce_contact", s3, true,
                      "each contact entity joins its joint's neighbourhood and copies it (SPEC §3 step 2)"));

  // §5
  v.push_back(integer("stages", s5, 7, 1, 20, "pyramid stages S (fewer when a clip's pyramid is shorter)"));
  v.push_back(choice("pyramid", s5, {"ganimator", "blend_code"},
                     "level lengths: rate 4/3 with GANimator's rounding, or the blending code's rate 1.333"));
  v.push_back(choice("noise", s5, {"per_channel", "broadcast"},
                     "training noise: one draw per channel and frame, or one row shared by all channels"));
  v.push_back(
      choice("zstar", s5, {"normal", "uniform"}, "reconstruction noise z*: N(0,1), or U[0,1) as the blending code"));
  v.push_back(
      integer("group_size", s5, 2, 1, 20, "stages trained together per group (7 stages: [1,2] [3,4] [5,6] [7])"));

  // §6
  v.push_back(choice("idmap_resample", s6, {"direct", "cascade"},
                     "stage id maps resampled from full rate, or cascaded within group 1 (the blending code)"));
  v.push_back(choice("id_encoding", s6, {"auto", "scalar", "onehot"},
                     "id map encoding: scalar v = sum k*w_k, or one-hot per entity; auto: scalar for K <= 2"));
  v.push_back(choice("cond_type", s6, {"spade", "film"},
                     "modulation: SPADE-like conv stacks h*(1+gamma)+beta, or per-frame FiLM h*gamma+beta"));
  {
    OptionSpec s = choice("cond_stages", s6, {"group1", "all", "none"},
                          "conditioned stages: the first group, all, none (batched GANimator), or a list like 1,3");
    s.kind = OptionKind::ChoiceOrList;
    s.min = 1;
    s.max = 20;
    v.push_back(s);
  }
  v.push_back(choice("cond_norm", s6, {"none", "instance", "batch"},
                     "parameter-free normalisation of h before the modulation"));
  v.push_back(choice("cond_position", s6, {"after_residual", "before_block"},
                     "modulate the stage output after the residual add, or the block input x+z"));

  // §7
  v.push_back(choice("gp_alpha", s7, {"per_element", "per_step"},
                     "gradient-penalty mixing alpha: one per motion, or one per step"));
  v.push_back(choice("critic", s7, {"blend_code", "ganimator"},
                     "critic loss: full Wasserstein terms, or halved with a pool of past fakes (GANimator)"));
  v.push_back(integer("pool_size", s7, 50, 0, 100000, "fakes kept per stage by the ganimator critic's pool"));
  v.push_back(choice("contact_loss", s7, {"every_stage", "paper"},
                     "foot-contact loss: unsquared on every stage, or the paper's Eq. 3 on the last stage"));
  v.push_back(real("lambda_adv", s7, 1, 0, 1e6, false, false, "weight of the generator's adversarial loss"));
  v.push_back(real("lambda_rec", s7, 50, 0, 1e6, false, false, "weight of the L1 reconstruction loss"));
  v.push_back(real("lambda_con", s7, 5, 0, 1e6, false, false, "weight of the foot-contact loss"));
  v.push_back(real("lambda_gp", s7, 1, 0, 1e6, false, false, "weight of the gradient penalty"));
  v.push_back(choice("gp_path", s7, {"fused", "composite"},
                     "gradient penalty through the fused double backward, or the autograd composite (checking)"));

  // §8
  v.push_back(choice("batching", s8, {"per_motion", "crop_common", "loop_common", "sequential_steps"},
                     "K motions: own lengths in one step, cropped to the shortest, looped to the longest, "
                     "or one step each"));
  v.push_back(integer("iterations", s8, 15000, 0, 1e9, "iterations per stage group (--iters)"));
  v.push_back(
      integer("critic_steps", s8, 5, 1, 1000, "critic steps per iteration (then 1 generator, 1 reconstruction)"));
  v.push_back(real("lr", s8, 1e-4, 0, 1, true, false, "Adam learning rate (G and D)"));
  v.push_back(real("beta1", s8, 0.9, 0, 1, false, true, "Adam beta1"));
  v.push_back(real("beta2", s8, 0.999, 0, 1, false, true, "Adam beta2"));
  v.push_back(real("adam_eps", s8, 1e-8, 0, 1, true, false, "Adam epsilon"));
  v.push_back(integer("seed", s8, 1337, 0, kInf, "seed of every random draw (weights, noise, z*, alpha) (--seed)"));

  // §9
  v.push_back(choice("infer_noise", s9, {"stage1", "all_stages"},
                     "inference noise a_1(t)*n on stage 1 only, or a_s(t)*n on every stage"));
  v.push_back(choice("root_start", s9, {"dominant", "origin"},
                     "integrate the root from the begin position of the motion dominant at frame 0, or from 0"));
  v.push_back(choice("export_rig", s9, {"full", "kept"},
                     "write the full source hierarchy (dropped joints at rest), or only the model's joints"));
  v.push_back(choice("dropped_pose", s9, {"mean", "first", "zero"},
                     "rest pose of joints the model does not carry: source mean, first frame, or identity"));
  {
    OptionSpec s = choice("skeleton_from", s9, {"dominant"},
                          "whose offsets the export uses: the motion dominant at frame 0, or motion k");
    s.kind = OptionKind::ChoiceOrInt;
    s.min = 0;
    s.max = 1000000;
    v.push_back(s);
  }
  v.push_back(choice("export_units", s9, {"source", "metres"}, "BVH units: the source file's, or metres"));
  v.push_back(choice("foot_fix", s9, {"robust", "ganimator", "off", "on"},
                     "foot-contact fix on the exported BVH: robust (leg-only IK, never adds jerk), GANimator's "
                     "method, none; on = robust"));
  v.push_back(real("foot_fix_gate", s9, 2, 0, 100, true, false,
                   "robust: a labelled contact is pinned only while the foot moves slower than this x threshold"));
  v.push_back(real("foot_fix_enter", s9, 1, 0, 100, true, false,
                   "robust: a pinned run starts and ends where the foot moves slower than this x threshold"));
  v.push_back(real("foot_fix_max_drift", s9, 8, 0, 1000, true, false,
                   "robust: a pinned foot is re-planted once its raw position drifts this x threshold from the pin"));
  v.push_back(integer("foot_fix_min_run", s9, 3, 1, 1000, "robust: shortest contact run pinned (frames)"));
  v.push_back(integer("foot_fix_max_window", s9, 30, 4, 1000, "robust: longest ease into or out of a pin (frames)"));
  v.push_back(integer("foot_fix_iters", s9, 500, 0, 1000000, "ganimator: foot-fix IK Adam steps"));
  v.push_back(real("foot_fix_lr", s9, 1e-3, 0, 1, true, false, "ganimator: foot-fix IK Adam learning rate"));
  v.push_back(integer("foot_fix_window", s9, 5, 0, 1000,
                      "ganimator: frames blended towards a pinned contact on each side (L)"));

  // §10
  v.push_back(choice("eval_feats", s10, {"raw", "orthonormalised"},
                     "features for the patch metrics: raw 6D + contacts, or re-orthonormalised 6D"));
  v.push_back(choice("coverage", s10, {"gt2gen", "gen2gt"},
                     "headline coverage direction: GT windows found in the output (GANimator), or the reverse"));
  v.push_back(choice("l2_joints", s10, {"blend_code", "anatomical"},
                     "L2 velocity/acceleration joints: the blending code's (forearms, toe ends) or hands, toe bases"));
  v.push_back(integer("eval_samples", s10, 200, 1, 1000000, "generated samples per metric"));
  v.push_back(integer("eval_seed", s10, 0, 0, kInf, "seed of the evaluation samples"));

  // §11
  v.push_back(choice("tf32", s11, {"off", "on"}, "allow TF32 tensor-core math on the GPU (FP32 otherwise)"));
  return v;
}

}  // namespace

const std::vector<OptionSpec>& option_specs() {
  static const std::vector<OptionSpec> specs = build_specs();
  return specs;
}

const std::vector<std::string>& preset_names() {
  static const std::vector<std::string> names = {"paper", "quick", "ganimator"};
  return names;
}

const std::vector<std::pair<std::string, std::string>>& preset_overrides(const std::string& preset) {
  // SPEC §8: paper is the defaults (15000 iterations per group is the default of `iterations`).
  static const std::map<std::string, std::vector<std::pair<std::string, std::string>>> table = {
      {"paper", {}},
      {"quick", {{"iterations", "300"}}},
      {"ganimator",
       {{"iterations", "15000"},
        {"noise", "broadcast"},
        {"critic", "ganimator"},
        {"gp_alpha", "per_step"},
        {"cond_stages", "none"},
        {"batching", "sequential_steps"}}},
  };
  auto it = table.find(preset);
  if (it == table.end()) {
    std::string near = nearest_name(preset, preset_names());
    SB_FAIL("[options] unknown preset '{}': expected {}{}", preset, join(preset_names(), " | "),
            near.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", near));
  }
  return it->second;
}

}  // namespace sb::model
