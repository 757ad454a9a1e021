// The option table: every option SPEC.md names (`name = default | alt…`), plus the numbers it fixes that a
// user may want to change (Adam's constants, the foot-fix IK, evaluation sample counts), each declared once
// with its section, kind, typed field, default, allowed values, range and one-line meaning; then the
// presets of SPEC §8. Everything else is generated from these lines by including this file with the
// macros below defined (an X-macro list; no include guard on purpose):
//   model/config/options.h           OptionSection (one enumerator per SB_SECTION)
//   model/config/options_table.cpp   the text layer: OptionSpec (name, default text, choices, bounds, help) and the
//                             presets, from which parsing, suggestions, JSON, `skelblend options` and
//                             docs/options.md come
//   model/config/settings.h/.cpp     Settings, the typed fields the model reads, and the conversion from Options
//   model/config/option_defaults.h   the numeric defaults as constants, for structs below Settings (FootFixOptions,
//                             TopologyOptions)
// Checked by tests/model/test_options.cpp (the text layer, docs/options.md against its generator) and
// tests/model/test_settings.cpp (every choice reaches its value, the typed defaults equal the text ones).
//
// SB_SECTION(id, title): the options after it belong to section `title` (SPEC order).
// SB_OPTION(name, kind, Type, default, choices, range, help):
//   name     the option's name, and the name of its Settings field
//   kind     an OptionKind (model/config/options.h): how its text is validated
//   Type     the Settings field's type
//   default  the field's default; its text (the canonical form) is derived from it
//   choices  ({"text", value}, ...): the choice texts in the order they are listed, each with the value the
//            field takes for it; () for none. Two texts may mean one value (foot_fix: on = robust)
//   range    (min, max, min_open, max_open) for the numeric part, () for none (open ends may be left off)
//   help     one line
// SB_PRESET(name): a preset (the first one is the defaults); SB_PRESET_SETS(option, "value"): what the
// preset above it sets on top of the defaults, in the order `skelblend options` lists it.
#ifndef SB_SECTION
#define SB_SECTION(id, title)
#endif
#ifndef SB_OPTION
#define SB_OPTION(name, kind, Type, def, choices, range, help)
#endif
#ifndef SB_PRESET
#define SB_PRESET(name)
#endif
#ifndef SB_PRESET_SETS
#define SB_PRESET_SETS(option, value)
#endif

// clang-format off
SB_SECTION(motion, "§2 motion")
SB_OPTION(bvh_strict, Bool, bool, true, (), (),
          "a data-line count that differs from Frames: is an error (false: use the smaller, warn)")
SB_OPTION(up_axis, Choice, char, 'y', ({"y", 'y'}, {"z", 'z'}), (),
          "the files' up axis (z-up files are turned to +Y up)")
SB_OPTION(skeleton_family, ChoiceOrName, std::string, "auto", ({"auto", "auto"}, {"generic", "generic"}), (),
          "kept joints and contacts: best complete template (auto), a named one, or the generic rule")
SB_OPTION(joints, List, std::vector<std::string>, {}, (), (),
          "explicit kept joints, comma-separated (empty: the family's)")
SB_OPTION(contacts, List, std::vector<std::string>, {}, (), (),
          "explicit contact joints, comma-separated, in channel order (empty: the family's)")
SB_OPTION(contact_threshold, ChoiceOrReal, std::optional<double>, std::nullopt, ({"auto", std::nullopt}),
          (0, 10, true),
          "contact when a joint moves less than this (m/frame at 30 fps); auto: the family's")
SB_OPTION(contact_order, Choice, io::ContactOrder, io::ContactOrder::ganimator,
          ({"ganimator", io::ContactOrder::ganimator}, {"blend_code", io::ContactOrder::blend_code}), (),
          "order of the contact channels (blend_code: LeftToeBase, LeftToe_End, RightToeBase, ...)")
// unit_scale stays text: io resolves auto | ganimator | <factor> per clip. The bound is the model file's
// bound on any scale or offset.
SB_OPTION(unit_scale, ChoiceOrReal, std::string, "auto", ({"auto", "auto"}, {"ganimator", "ganimator"}),
          (0, io::limits::kMaxMagnitude, true),
          "metres per file unit: the family's if the hip height is plausible (auto), GANimator's "
          "(x0.01 if root offset y > 10, x0.14 for cmu31), or a factor")
SB_OPTION(fps_mode, Choice, io::FpsMode, io::FpsMode::automatic,
          ({"auto", io::FpsMode::automatic}, {"ganimator", io::FpsMode::ganimator}, {"native", io::FpsMode::native}),
          (),
          "to 30 fps: every n-th frame or resampled (auto), halved while faster than ~60 fps (ganimator), "
          "kept (native)")
SB_OPTION(rot6d, Choice, io::Rot6d, io::Rot6d::rows, ({"rows", io::Rot6d::rows}, {"columns", io::Rot6d::columns}),
          (),
          "6D rotation layout: first two rows (GANimator) or first two columns (the blending code)")

SB_SECTION(topology, "§3 topology")
SB_OPTION(neighbour_dist, Int, int, 2, (), (1, 16), "a joint's neighbourhood: joints within this tree distance")
SB_OPTION(enforce_contact, Bool, bool, true, (), (),
          "each contact entity joins its joint's neighbourhood and copies it (SPEC §3 step 2)")

SB_SECTION(pyramid, "§5 pyramid and noise")
SB_OPTION(stages, Int, int, 7, (), (1, 20), "pyramid stages S (fewer when a clip's pyramid is shorter)")
SB_OPTION(pyramid, Choice, io::PyramidRate, io::PyramidRate::ganimator,
          ({"ganimator", io::PyramidRate::ganimator}, {"blend_code", io::PyramidRate::blend_code}), (),
          "level lengths: rate 4/3 with GANimator's rounding, or the blending code's rate 1.333")
SB_OPTION(noise, Choice, TrainingNoise, TrainingNoise::per_channel,
          ({"per_channel", TrainingNoise::per_channel}, {"broadcast", TrainingNoise::broadcast}), (),
          "training noise: one draw per channel and frame, or one row shared by all channels")
SB_OPTION(zstar, Choice, ZstarDraw, ZstarDraw::normal, ({"normal", ZstarDraw::normal}, {"uniform", ZstarDraw::uniform}),
          (), "reconstruction noise z*: N(0,1), or U[0,1) as the blending code")
SB_OPTION(group_size, Int, int, 2, (), (1, 20),
          "stages trained together per group (7 stages: [1,2] [3,4] [5,6] [7])")

SB_SECTION(conditioning, "§6 conditioning")
SB_OPTION(idmap_resample, Choice, IdMapResample, IdMapResample::direct,
          ({"direct", IdMapResample::direct}, {"cascade", IdMapResample::cascade}), (),
          "stage id maps resampled from full rate, or cascaded within group 1 (the blending code)")
SB_OPTION(id_encoding, Choice, IdEncoding, IdEncoding::automatic,
          ({"auto", IdEncoding::automatic}, {"scalar", IdEncoding::scalar}, {"onehot", IdEncoding::onehot}), (),
          "id map encoding: scalar v = sum k*w_k, or one-hot per entity; auto: scalar for K <= 2")
SB_OPTION(cond_type, Choice, Modulation, Modulation::spade, ({"spade", Modulation::spade}, {"film", Modulation::film}),
          (), "modulation: SPADE-like conv stacks h*(1+gamma)+beta, or per-frame FiLM h*gamma+beta")
SB_OPTION(cond_stages, ChoiceOrList, StageSelection, CondStages::group1,
          ({"group1", CondStages::group1}, {"all", CondStages::all}, {"none", CondStages::none}), (1, 20),
          "conditioned stages: the first group, all, none (batched GANimator), or a list like 1,3")
SB_OPTION(cond_norm, Choice, kern::NormKind, kern::NormKind::None,
          ({"none", kern::NormKind::None}, {"instance", kern::NormKind::Instance}, {"batch", kern::NormKind::Batch}),
          (), "parameter-free normalisation of h before the modulation")
SB_OPTION(cond_position, Choice, ModulationPosition, ModulationPosition::after_residual,
          ({"after_residual", ModulationPosition::after_residual}, {"before_block", ModulationPosition::before_block}),
          (), "modulate the stage output after the residual add, or the block input x+z")

SB_SECTION(losses, "§7 losses")
SB_OPTION(gp_alpha, Choice, GpAlpha, GpAlpha::per_element,
          ({"per_element", GpAlpha::per_element}, {"per_step", GpAlpha::per_step}), (),
          "gradient-penalty mixing alpha: one per motion, or one per step")
SB_OPTION(critic, Choice, CriticLoss, CriticLoss::blend_code,
          ({"blend_code", CriticLoss::blend_code}, {"ganimator", CriticLoss::ganimator}), (),
          "critic loss: full Wasserstein terms, or halved with a pool of past fakes (GANimator)")
SB_OPTION(pool_size, Int, int64_t, 50, (), (0, 100000), "fakes kept per stage by the ganimator critic's pool")
SB_OPTION(contact_loss, Choice, ContactLoss, ContactLoss::every_stage,
          ({"every_stage", ContactLoss::every_stage}, {"paper", ContactLoss::paper}), (),
          "foot-contact loss: unsquared on every stage, or the paper's Eq. 3 on the last stage")
SB_OPTION(lambda_adv, Real, double, 1, (), (0, 1e6), "weight of the generator's adversarial loss")
SB_OPTION(lambda_rec, Real, double, 50, (), (0, 1e6), "weight of the L1 reconstruction loss")
SB_OPTION(lambda_con, Real, double, 5, (), (0, 1e6), "weight of the foot-contact loss")
SB_OPTION(contact_label_grad, Bool, bool, true, (), (),
          "the generator's foot-contact loss also pushes its contact channel (off: only the feet's motion, so the "
          "generator cannot lower a label to hide a sliding foot; the critic alone keeps the labels realistic)")
SB_OPTION(lambda_con_rec, Real, double, 0, (), (0, 1e6),
          "weight of the foot-contact loss on the reconstruction, weighted by the clip's own contact labels")
SB_OPTION(lambda_gp, Real, double, 1, (), (0, 1e6), "weight of the gradient penalty")
SB_OPTION(rec_root_weight, Real, double, 1, (), (0, 1e4),
          "weight of the root's velocity rows (dx, dz) in the L1 reconstruction loss, relative to every other entry "
          "(the critic sees the rows as they are)")
SB_OPTION(root_velocity_scale, Real, double, 1, (), (1e-3, 1e4),
          "factor on the root's velocity rows (dx, dz) where the networks see them: the L1 loss and the critic weigh "
          "root drift this much more; outputs divide it out")
SB_OPTION(gp_path, Choice, GpPath, GpPath::fused, ({"fused", GpPath::fused}, {"composite", GpPath::composite}), (),
          "gradient penalty through the fused double backward, or the autograd composite (checking)")

SB_SECTION(training, "§8 training")
SB_OPTION(batching, Choice, Batching, Batching::per_motion,
          ({"per_motion", Batching::per_motion}, {"crop_common", Batching::crop_common},
           {"loop_common", Batching::loop_common}, {"sequential_steps", Batching::sequential_steps}), (),
          "K motions: own lengths in one step, cropped to the shortest, looped to the longest, or one step each")
SB_OPTION(iterations, Int, int64_t, 15000, (), (0, 1e9), "iterations per stage group (--iters)")
SB_OPTION(critic_steps, Int, int64_t, 5, (), (1, 1000),
          "critic steps per iteration (then 1 generator, 1 reconstruction)")
SB_OPTION(lr, Real, double, 1e-4, (), (0, 1, true), "Adam learning rate (G and D)")
SB_OPTION(beta1, Real, double, 0.9, (), (0, 1, false, true), "Adam beta1")
SB_OPTION(beta2, Real, double, 0.999, (), (0, 1, false, true), "Adam beta2")
SB_OPTION(adam_eps, Real, double, 1e-8, (), (0, 1, true), "Adam epsilon")
SB_OPTION(seed, Int, uint64_t, 1337, (), (0), "seed of every random draw (weights, noise, z*, alpha) (--seed)")

// The section the API and the inference verbs let a user change on a trained model (api/session.cpp).
SB_SECTION(inference, "§9 inference and export")
SB_OPTION(infer_noise, Choice, InferNoise, InferNoise::stage1,
          ({"stage1", InferNoise::stage1}, {"all_stages", InferNoise::all_stages}), (),
          "inference noise a_1(t)*n on stage 1 only, or a_s(t)*n on every stage")
SB_OPTION(root_start, Choice, RootStart, RootStart::dominant,
          ({"dominant", RootStart::dominant}, {"origin", RootStart::origin}), (),
          "integrate the root from the begin position of the motion dominant at frame 0, or from 0")
SB_OPTION(export_rig, Choice, io::ExportRig, io::ExportRig::full,
          ({"full", io::ExportRig::full}, {"kept", io::ExportRig::kept}), (),
          "write the full source hierarchy (dropped joints at rest), or only the model's joints")
SB_OPTION(dropped_pose, Choice, io::DroppedPose, io::DroppedPose::mean,
          ({"mean", io::DroppedPose::mean}, {"first", io::DroppedPose::first}, {"zero", io::DroppedPose::zero}), (),
          "rest pose of joints the model does not carry: source mean, first frame, or identity")
SB_OPTION(skeleton_from, ChoiceOrInt, std::optional<int>, std::nullopt, ({"dominant", std::nullopt}), (0, 1000000),
          "whose offsets the export uses: the motion dominant at frame 0, or motion k")
SB_OPTION(export_units, Choice, io::ExportUnits, io::ExportUnits::source,
          ({"source", io::ExportUnits::source}, {"metres", io::ExportUnits::metres}), (),
          "BVH units: the source file's, or metres")
// "on" is the value older model files and scripts carry: the default method. Off is no method.
SB_OPTION(foot_fix, Choice, std::optional<FootFixMethod>, FootFixMethod::robust,
          ({"robust", FootFixMethod::robust}, {"ganimator", FootFixMethod::ganimator}, {"off", std::nullopt},
           {"on", FootFixMethod::robust}), (),
          "foot-contact fix on the exported BVH: robust (leg-only IK, never adds jerk), GANimator's method, none; "
          "on = robust")
SB_OPTION(transition_smooth, Bool, bool, true, (), (),
          "smooth the frames around a switch whose peak jerk exceeds the training clips' 99th percentile")
SB_OPTION(transition_margin, Real, double, 0.02, (), (0, 1),
          "the transition smoothing's largest mean change of the smoothed frames' joint positions, in body heights")
SB_OPTION(foot_fix_glide, Bool, bool, true, (), (),
          "robust: first move the root so that the feet labelled planted stop drifting (false: root as generated)")
SB_OPTION(foot_fix_gate, Real, double, 3, (), (0, 100, true),
          "robust: a labelled contact is pinned only while the foot moves slower than this x threshold")
SB_OPTION(foot_fix_enter, Real, double, 1, (), (0, 100, true),
          "robust: a pinned run starts and ends where the foot moves slower than this x threshold")
SB_OPTION(foot_fix_max_drift, Real, double, 8, (), (0, 1000, true),
          "robust: a pinned foot is re-planted once its raw position drifts this x threshold from the pin")
SB_OPTION(foot_fix_min_run, Int, int, 3, (), (1, 1000), "robust: shortest contact run pinned (frames)")
SB_OPTION(foot_fix_max_window, Int, int, 30, (), (4, 1000), "robust: longest ease into or out of a pin (frames)")
SB_OPTION(foot_fix_iters, Int, int, 500, (), (0, 1000000), "ganimator: foot-fix IK Adam steps")
SB_OPTION(foot_fix_lr, Real, double, 1e-3, (), (0, 1, true), "ganimator: foot-fix IK Adam learning rate")
SB_OPTION(foot_fix_window, Int, int, 5, (), (0, 1000),
          "ganimator: frames blended towards a pinned contact on each side (L)")

SB_SECTION(evaluation, "§10 evaluation")
SB_OPTION(eval_feats, Choice, EvalFeatures, EvalFeatures::raw,
          ({"raw", EvalFeatures::raw}, {"orthonormalised", EvalFeatures::orthonormalised}), (),
          "features for the patch metrics: raw 6D + contacts, or re-orthonormalised 6D")
SB_OPTION(coverage, Choice, CoverageDirection, CoverageDirection::gt2gen,
          ({"gt2gen", CoverageDirection::gt2gen}, {"gen2gt", CoverageDirection::gen2gt}), (),
          "headline coverage direction: GT windows found in the output (GANimator), or the reverse")
SB_OPTION(l2_joints, Choice, L2Joints, L2Joints::blend_code,
          ({"blend_code", L2Joints::blend_code}, {"anatomical", L2Joints::anatomical}), (),
          "L2 velocity/acceleration joints: the blending code's (forearms, toe ends) or hands, toe bases")
SB_OPTION(eval_samples, Int, int64_t, 200, (), (1, 1000000), "generated samples per metric")
SB_OPTION(eval_seed, Int, uint64_t, 0, (), (0), "seed of the evaluation samples")

SB_SECTION(compute, "§11 compute")
SB_OPTION(tf32, Choice, bool, false, ({"off", false}, {"on", true}), (),
          "allow TF32 tensor-core math on the GPU (no kernel has a TF32 path yet: on and off both compute in FP32)")

// SPEC §8: paper is the defaults (15000 iterations per group is the default of `iterations`).
SB_PRESET(paper)
SB_PRESET(quick)
SB_PRESET_SETS(iterations, "300")
SB_PRESET(ganimator)
SB_PRESET_SETS(iterations, "15000")
SB_PRESET_SETS(noise, "broadcast")
SB_PRESET_SETS(critic, "ganimator")
SB_PRESET_SETS(gp_alpha, "per_step")
SB_PRESET_SETS(cond_stages, "none")
SB_PRESET_SETS(batching, "sequential_steps")
// clang-format on

#undef SB_SECTION
#undef SB_OPTION
#undef SB_PRESET
#undef SB_PRESET_SETS
