// The options a run uses, parsed once into enums and numbers (issue 11: typed options at the model
// boundary). Options (model/config/options.h) is the text layer: the table, validation, canonical values, what
// is printed and stored. Settings is what the model reads: the trainer, the training set, the sampler and
// the model-file reader take a Settings (an Options converts to one where they are called with it), so no
// code in model/ compares option text and a misspelt value name is a compile error, not a silent `false`.
// The one place that maps option text to these enums is model/config/settings.cpp. Checked by
// tests/model/test_settings.cpp (every choice of every option reaches its enum).
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "io/export.h"
#include "io/frame_rate.h"
#include "io/pyramid.h"
#include "io/rotations.h"
#include "io/skeleton_family.h"
#include "model/infer/foot_fix.h"
#include "model/net/gan.h"
#include "model/infer/idmap.h"
#include "model/eval/kinematic_metrics.h"
#include "model/config/options.h"
#include "model/net/topology.h"

namespace sb::model {

enum class TrainingNoise { per_channel, broadcast };                             // noise
enum class ZstarDraw { normal, uniform };                                        // zstar
enum class IdMapResample { direct, cascade };                                    // idmap_resample
enum class CondStages { group1, all, none, list };                               // cond_stages
enum class GpAlpha { per_element, per_step };                                    // gp_alpha
enum class CriticLoss { blend_code, ganimator };                                 // critic
enum class ContactLoss { every_stage, paper };                                   // contact_loss
enum class GpPath { fused, composite };                                          // gp_path
enum class Batching { per_motion, crop_common, loop_common, sequential_steps };  // batching
enum class InferNoise { stage1, all_stages };                                    // infer_noise
enum class RootStart { dominant, origin };                                       // root_start

struct Settings {
  Settings() : Settings(Options()) {}
  // Not explicit on purpose: a function that takes Settings may be called with an Options, which is
  // then parsed once for that call (the canonical text always parses; see model/config/settings.cpp).
  Settings(const Options& o);  // NOLINT(google-explicit-constructor)

  // §2 motion
  bool bvh_strict = true;
  char up_axis = 'y';
  std::string skeleton_family;  // a name io resolves (auto | generic | <family>)
  std::vector<std::string> joints, contacts;
  std::optional<double> contact_threshold;  // none: auto (the family's)
  io::ContactOrder contact_order = io::ContactOrder::ganimator;
  std::string unit_scale;  // io's own syntax: auto | ganimator | <factor>
  io::FpsMode fps_mode = io::FpsMode::automatic;
  io::Rot6d rot6d = io::Rot6d::rows;
  // §3 topology
  TopologyOptions topology;
  // §5 pyramid and noise
  int stages = 7;
  io::PyramidRate pyramid = io::PyramidRate::ganimator;
  TrainingNoise noise = TrainingNoise::per_channel;
  ZstarDraw zstar = ZstarDraw::normal;
  int group_size = 2;
  // §6 conditioning
  IdMapResample idmap_resample = IdMapResample::direct;
  IdEncoding id_encoding = IdEncoding::automatic;
  Modulation cond_type = Modulation::spade;
  CondStages cond_stages = CondStages::group1;
  std::vector<int64_t> cond_stage_list;  // cond_stages = list: 1-based, ascending
  kern::NormKind cond_norm = kern::NormKind::None;
  ModulationPosition cond_position = ModulationPosition::after_residual;
  // §7 losses
  GpAlpha gp_alpha = GpAlpha::per_element;
  CriticLoss critic = CriticLoss::blend_code;
  int64_t pool_size = 50;
  ContactLoss contact_loss = ContactLoss::every_stage;
  double lambda_adv = 1, lambda_rec = 50, lambda_con = 5, lambda_gp = 1;
  GpPath gp_path = GpPath::fused;
  // §8 training
  Batching batching = Batching::per_motion;
  int64_t iterations = 15000, critic_steps = 5;
  double lr = 1e-4, beta1 = 0.9, beta2 = 0.999, adam_eps = 1e-8;
  uint64_t seed = 1337;
  // §9 inference and export
  InferNoise infer_noise = InferNoise::stage1;
  RootStart root_start = RootStart::dominant;
  io::ExportRig export_rig = io::ExportRig::full;
  io::DroppedPose dropped_pose = io::DroppedPose::mean;
  std::optional<int> skeleton_from;  // none: the motion dominant at frame 0
  io::ExportUnits export_units = io::ExportUnits::source;
  bool foot_fix = true;          // foot_fix != off
  FootFixOptions foot_fix_with;  // foot_fix's method and the foot_fix_* numbers
  // §10 evaluation
  bool eval_orthonormalised = false;  // eval_feats
  bool coverage_gen2gt = false;       // coverage
  L2Joints l2_joints = L2Joints::blend_code;
  int64_t eval_samples = 200;
  uint64_t eval_seed = 0;
  // §11 compute
  bool tf32 = false;

  // Resolved views (SPEC §5, §6). The conditioned stages (1-based, ascending) for S stages: group1 = the
  // first group_size stages, all = 1..S, none = {}, a list = itself (an entry > S is an error naming it).
  std::vector<int64_t> conditioned_stages(int64_t S) const;
  // id_encoding with auto resolved for K motions: scalar for K <= 2, else onehot.
  IdEncoding id_encoding_for(int64_t K) const;
};

}  // namespace sb::model
