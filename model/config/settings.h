// The options a run uses as the model reads them: Settings has one typed field per option of the table
// (model/config/option_list.h), named like the option, of the type and with the default the table gives it, so a
// misspelt value name is a compile error, not a silent `false`, and no code in model/ compares option text.
// Options (model/config/options.h) is the text layer: validation, canonical values, what is printed and stored;
// `Settings(options)` converts it, explicitly, once where a run or a request starts (model/config/settings.cpp,
// generated from the table too). Structs the model hands to one part (the topology's and the foot fix's
// options, the network configuration of model/net/network_config.h) are views of these fields, not copies
// with defaults of their own. Checked by tests/model/test_settings.cpp (every choice of every option
// reaches its value, default Settings equal the converted default Options, the views equal their structs'
// defaults).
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
#include "kernels/modulate.h"
#include "model/config/options.h"
#include "model/eval/kinematic_metrics.h"
#include "model/infer/foot_fix.h"
#include "model/infer/idmap.h"
#include "model/net/topology.h"

namespace sb::model {

// The enums of the choice options that no lower layer defines (the table maps each choice to one).
enum class TrainingNoise { per_channel, broadcast };                             // noise
enum class ZstarDraw { normal, uniform };                                        // zstar
enum class IdMapResample { direct, cascade };                                    // idmap_resample
enum class Modulation { spade, film };                                           // cond_type
enum class ModulationPosition { after_residual, before_block };                  // cond_position
enum class GpAlpha { per_element, per_step };                                    // gp_alpha
enum class CriticLoss { blend_code, ganimator };                                 // critic
enum class ContactLoss { every_stage, paper };                                   // contact_loss
enum class GpPath { fused, composite };                                          // gp_path
enum class Batching { per_motion, crop_common, loop_common, sequential_steps };  // batching
enum class InferNoise { stage1, all_stages };                                    // infer_noise
enum class RootStart { dominant, origin };                                       // root_start
enum class EvalFeatures { raw, orthonormalised };                                // eval_feats
enum class CoverageDirection { gt2gen, gen2gt };                                 // coverage

// cond_stages: group1 | all | none, or a list of 1-based stages (ascending).
enum class CondStages { group1, all, none, list };
struct StageSelection {
  StageSelection(CondStages k, std::vector<int64_t> l = {}) : kind(k), list(std::move(l)) {}  // NOLINT
  CondStages kind;
  std::vector<int64_t> list;  // kind = list
  bool operator==(const StageSelection& o) const { return kind == o.kind && list == o.list; }
  bool operator!=(const StageSelection& o) const { return !(*this == o); }
};

struct Settings {
  Settings() = default;                 // the table's defaults
  explicit Settings(const Options& o);  // the canonical text always converts (model/config/settings.cpp)

#define SB_OPTION(name, kind, Type, def, choices, range, help) Type name = def;
#include "model/config/option_list.h"

  bool operator==(const Settings& o) const;
  bool operator!=(const Settings& o) const { return !(*this == o); }

  // Resolved views (SPEC §5, §6). The conditioned stages (1-based, ascending) for S stages: group1 = the
  // first group_size stages, all = 1..S, none = {}, a list = itself (an entry > S is an error naming it).
  std::vector<int64_t> conditioned_stages(int64_t S) const;
  // id_encoding with auto resolved for K motions: scalar for K <= 2, else onehot.
  IdEncoding id_encoding_for(int64_t K) const;
  // The topology's options (neighbour_dist, enforce_contact).
  TopologyOptions topology() const;
  // The foot fix's options: foot_fix's method (the default method when foot_fix = off) and the foot_fix_*
  // numbers; the rest of FootFixOptions keeps its own constants.
  FootFixOptions foot_fix_options() const;
};

}  // namespace sb::model
