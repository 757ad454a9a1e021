// `skelblend eval`: the SPEC §10 metrics (docs/evaluation.md) of a model's output, raw (the generator's)
// and delivered (foot-fixed as `blend` writes it), side by side — variations of each motion (2·T_k frames against
// motion k) or, with --map, blends scored part by part against the clip each part plays — or of any BVH against its
// source clips (`--motion OUT.bvh
// --against A.bvh B.bvh --map SPEC`, e.g. a crossfade), with the same code. Writes the JSON report, a
// table on stdout and optionally an SVG plot of per-joint L2 velocity/acceleration with the transition
// windows shaded. Checked by tests/tools/test_cli_eval.cpp.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <optional>

#include "api/output.h"
#include "api/session.h"
#include "base/text.h"
#include "io/atomic_file.h"
#include "io/contacts.h"
#include "io/features.h"
#include "model/config/settings.h"
#include "model/eval/evaluation_report.h"
#include "model/file/model_file.h"
#include "model/infer/sampler.h"
#include "tools/cli.h"
#include "tools/clip_arg.h"
#include "tools/motion_flags.h"
#include "tools/svg_plot.h"

namespace {

using namespace sb;

constexpr size_t kBatch = 32;  // samples scored together (in parallel over samples), at most
// Memory and time: every (sample, part) pair holds a prefix-sum table of (part frames + 1) x (clip frames
// + 1) doubles while it is scored, so the batch shrinks for long outputs to keep those tables of one batch
// within kTableBytes; the samples themselves are bounded like the eval_samples option.
constexpr double kTableBytes = 512.0 * 1024 * 1024;
constexpr int64_t kMaxSamples = 1000000;

size_t batch_size(int64_t frames, const std::vector<model::EvalSource>& sources) {
  int64_t longest = 1;
  for (const auto& s : sources) longest = std::max<int64_t>(longest, s.motion.frames);
  const double per_sample = 8.0 * static_cast<double>(frames + 1) * static_cast<double>(longest + 1);
  return static_cast<size_t>(std::clamp(kTableBytes / per_sample, 1.0, static_cast<double>(kBatch)));
}

using text::base_name;

// A loaded BVH as an evaluation source: FK contact labels in its contact blocks.
model::EvalSource source_from_clip(const io::Clip& c, const std::string& name) {
  model::EvalSource s;
  s.name = name;
  s.skeleton = c.skeleton;
  s.motion = c.motion;
  s.features = io::encode_features(c.skeleton, c.motion, io::contact_labels(c.skeleton, c.motion));
  return s;
}

// The generator's features with the 6D of every (frame, joint) whose rotation the foot fix changed
// re-encoded from the fixed rotation, so the patch metrics of raw and delivered differ only where the fix
// did something (re-encoding every frame would also orthonormalise the generator's raw 6D). A root the fix
// moved (the robust method's glide) changes the root-velocity rows by its change of step.
Eigen::MatrixXd delivered_features(const Eigen::MatrixXd& raw, const io::Motion& before, const io::Motion& after,
                                   int joints, io::Rot6d layout) {
  Eigen::MatrixXd f = raw;
  for (int t = 0; t < after.frames; ++t)
    for (int j = 0; j < joints; ++j)
      if (after.rot(t, j, joints) != before.rot(t, j, joints))
        f.block<6, 1>(6 * j, t) = io::matrix_to_6d(after.rot(t, j, joints), layout);
  const Eigen::Index r = f.rows() - 6;  // [dx, y, dz, 0, 0, 0]
  for (int t = 0; t < after.frames; ++t) {
    // dx_0 stands for dx_1 (io/features.h): it takes frame 1's change.
    const int s = std::max(1, t);
    if (s >= after.frames) break;
    const Eigen::Vector3d change = (after.root_positions[s] - after.root_positions[s - 1]) -
                                   (before.root_positions[s] - before.root_positions[s - 1]);
    f(r, t) += change.x();
    f(r + 1, t) += after.root_positions[t].y() - before.root_positions[t].y();
    f(r + 2, t) += change.z();
  }
  return f;
}

std::string plot_svg(const model::EvalAccum& acc, const std::string& title) {
  std::vector<cli::PlotShade> shades;
  for (size_t i = 0; i < acc.plot_windows.size(); ++i) {
    const auto& sw = acc.plot_switches[i];
    shades.push_back({static_cast<double>(acc.plot_windows[i].begin), static_cast<double>(acc.plot_windows[i].end),
                      sw.from < 0 ? std::string("centre window") : fmt::format("switch at frame {:.1f}", sw.at)});
  }
  const std::vector<cli::PlotPanel> panels{
      {"L2 velocity |s(t+1) - s(t)| per joint (mean over samples)", "mm/frame", acc.plot_velocity, 1000.0},
      {"L2 acceleration per joint (mean over samples)", "mm/frame", acc.plot_acceleration, 1000.0}};
  return cli::svg_plot(title, acc.l2_joint_names, panels, shades, acc.frame_time);
}

int run_eval(const std::vector<std::string>& argv) {
  cli::Args a("eval");
  cli::MotionFlags mf;
  std::optional<std::string> map_arg, json_out, plot_out, motion, l2_rule, feats, foot_fix;
  std::vector<std::string> against, sets;
  int64_t samples = -1, seed = -1;
  bool force = false;
  mf.declare(a);
  a.option("map", &map_arg)
      .option("samples", &samples)
      .option("seed", &seed)
      .option("json", &json_out)
      .option("plot", &plot_out)
      .option("motion", &motion)
      .repeated("against", &against)
      .option("l2-joints", &l2_rule)
      .option("eval-feats", &feats)
      .option("foot-fix", &foot_fix)
      .repeated("set", &sets)
      .flag("force", &force)
      .check("samples", cli::integer_in(1, kMaxSamples))
      .check("seed", cli::integer_in(0, INT64_MAX))
      .check("l2-joints", cli::option_value("l2_joints"))
      .check("eval-feats", cli::one_of({"raw", "orthonormalised"}))
      .check("foot-fix", cli::one_of({"robust", "ganimator", "off"}));
  const auto pos = a.parse(argv);
  if (a.help_requested) {
    std::printf("%s", cli::verbs().at("eval").help.c_str());
    return cli::kExitOk;
  }
  if (!json_out) throw cli::UsageError("[eval] needs --json OUT.json (the report)");
  // Every output checked before any work; the model and the clips are inputs, never replaced.
  const io::Replace mode = force ? io::Replace::regular : io::Replace::never;
  std::vector<std::pair<std::string, std::string>> inputs;
  for (const auto& p : pos) inputs.push_back({cli::parse_clip_arg(p).path, "input"});
  for (const auto& p : against) inputs.push_back({cli::parse_clip_arg(p).path, "input clip"});
  if (motion) inputs.push_back({*motion, "scored motion"});
  if (map_arg) inputs.push_back({*map_arg, "map file"});
  io::check_output_path(*json_out, mode, inputs, "eval");
  if (plot_out) {
    if (*plot_out == *json_out) throw cli::UsageError("[eval] --plot and --json name the same file");
    io::check_output_path(*plot_out, mode, inputs, "eval");
  }

  const auto t0 = std::chrono::steady_clock::now();
  model::EvalHeader hd;
  model::EvalAccum acc, acc_fixed;
  bool delivered = false;  // a delivered (smoothed and foot-fixed) report beside the raw one
  bool smoothed = false;   // the delivered output's switches smoothed (transition_smooth)
  std::string fix_method;  // its method
  std::vector<model::EvalSource> sources;
  std::string title;

  if (motion) {
    // ---- any BVH against its sources -----------------------------------------------------------
    std::vector<std::string> src_paths = against;
    src_paths.insert(src_paths.end(), pos.begin(), pos.end());
    if (src_paths.empty()) throw cli::UsageError("[eval] --motion needs its source clips: --against A.bvh [B.bvh ...]");
    if (samples > 1) throw cli::UsageError("[eval] --samples applies to a MODEL; --motion scores one file");
    if (!sets.empty() || foot_fix)
      throw cli::UsageError("[eval] --set and --foot-fix apply to a MODEL; --motion scores the file as it is");
    const io::LoadOptions lo = mf.options();
    const cli::NamedClip outc = cli::load_clip_arg(*motion, lo);
    const io::Clip& out = outc.clip;
    std::vector<std::string> names;
    for (const auto& p : src_paths) {
      const cli::NamedClip nc = cli::load_clip_arg(p, lo);
      const io::Clip& c = nc.clip;
      SB_CHECK(c.skeleton.names == out.skeleton.names && c.skeleton.parents == out.skeleton.parents,
               "[eval] {} has another skeleton than {} ({} {} joints vs {} {}): a motion is scored only against clips "
               "of its own skeleton",
               p, *motion, c.skeleton.family, c.skeleton.num_joints(), out.skeleton.family, out.skeleton.num_joints());
      names.push_back(nc.name);
      sources.push_back(source_from_clip(c, nc.name));
    }
    model::EvalPlan plan;
    plan.skeleton = out.skeleton;
    plan.frame_time = out.motion.frame_time;
    plan.l2_rule = model::parse_l2_joints(l2_rule.value_or("blend_code"));
    plan.orthonormalise = feats.value_or("raw") == "orthonormalised";
    model::MapContext ctx;
    ctx.motions = static_cast<int64_t>(sources.size());
    bool distinct = true;
    for (size_t i = 0; i < names.size(); ++i)
      for (size_t j = 0; j < i; ++j) distinct = distinct && names[i] != names[j];
    if (distinct && model::clip_name_problem(names[0]).empty()) ctx.names = names;
    if (map_arg) {
      const model::IdMap map = model::read_map_argument(*map_arg, ctx);
      SB_CHECK(map.frames == out.motion.frames, "[eval] --map covers {} frames, {} has {} (at 30 fps)", map.frames,
               *motion, out.motion.frames);
      model::plan_from_map(plan, map);
      hd.map = map.from_weights() ? std::string("weights") : map.to_string();
    } else {
      if (sources.size() != 1)
        throw cli::UsageError("[eval] --motion against several clips needs --map SPEC (which frames play which clip)");
      plan.frames = out.motion.frames;
      plan.parts = {{0, 0, out.motion.frames}};
    }
    model::Evaluator ev(plan, sources);
    model::EvalSource self = source_from_clip(out, outc.name);
    ev.add({model::EvalOutput{self.features, out.motion}});
    acc = ev.finish();
    hd.samples = 1;
    title = base_name(*motion) + " against " + fmt::format("{}", fmt::join(names, ", "));
  } else {
    // ---- a model's raw generator output --------------------------------------------------------
    if (pos.size() != 1)
      throw cli::UsageError("[eval] expects exactly one MODEL file (or --motion OUT.bvh --against ...)");
    if (!against.empty()) throw cli::UsageError("[eval] --against needs --motion OUT.bvh");
    const std::string& model_path = pos[0];
    // Loaded as blend loads it, with the same inference and export settings (--set, then --foot-fix).
    if (foot_fix) sets.push_back("foot_fix=" + *foot_fix);
    std::shared_ptr<const api::OpenedModel> om;
    try {
      om = api::open_model("eval", model_path, sets, Device::CPU);
    } catch (const api::SettingError& e) {
      throw cli::UsageError(e.message());
    }
    model::Model m = om->model;
    const model::Settings st(m.options);
    // What blend writes differs from the raw output when the fix or (for a blend) the smoothing runs.
    delivered = st.foot_fix.has_value() || (st.transition_smooth && map_arg.has_value());
    fix_method = !st.foot_fix                                                   ? "off"
                 : st.foot_fix_options().method == model::FootFixMethod::robust ? "robust"
                                                                                : "ganimator";
    smoothed = st.transition_smooth && map_arg.has_value();
    const int64_t n = samples > 0 ? samples : st.eval_samples;
    const uint64_t sd = seed >= 0 ? static_cast<uint64_t>(seed) : st.eval_seed;
    for (int k = 0; k < m.K(); ++k) {
      const model::TrainedMotion& tm = m.motions[k];
      model::EvalSource s;
      s.name = tm.name;
      s.skeleton = tm.skeleton;
      s.features = tm.features;
      s.motion = io::decode_features(tm.skeleton, tm.features, tm.begin, tm.frame_time, st.rot6d).motion;
      sources.push_back(std::move(s));
    }
    std::vector<model::IdMap> maps;
    if (map_arg) {
      maps.push_back(model::read_map_argument(*map_arg, model::map_context(m)));
      hd.map = maps[0].from_weights() ? std::string("weights") : maps[0].to_string();
    } else {
      for (int k = 0; k < m.K(); ++k) maps.push_back(model::constant_map(k, 2 * m.motions[k].frames(), m.K()));
    }
    bool first = true;
    for (const model::IdMap& map : maps) {
      model::EvalPlan plan;
      const int k0 = map.dominant(0);
      model::plan_from_map(plan, map);
      if (!map_arg) plan.switches.clear();  // variations: the code's centre window
      const int skel = st.skeleton_from.value_or(k0);
      plan.skeleton = m.motions[skel].skeleton;
      plan.frame_time = m.motions[skel].frame_time;
      plan.l2_rule = l2_rule ? model::parse_l2_joints(*l2_rule) : st.l2_joints;
      plan.orthonormalise = feats ? *feats == "orthonormalised" : st.eval_feats == model::EvalFeatures::orthonormalised;
      model::Evaluator ev(plan, sources);
      std::optional<model::Evaluator> ev_fixed;
      if (delivered) ev_fixed.emplace(plan, sources);
      std::vector<model::SampleResult> batch;
      // As blend smooths them: the map's switches (none for variations).
      const std::vector<double> switch_points = map_arg ? map.switch_points() : std::vector<double>{};
      auto score = [&] {
        std::vector<model::EvalOutput> raw(batch.size()), fixed(delivered ? batch.size() : 0);
        // The foot fix of each sample as `blend` applies it; the robust method keeps no shared state, so
        // the samples are fixed in parallel (GANimator's Adam IK sets the thread count itself: serial).
        const bool parallel = st.foot_fix_options().method == model::FootFixMethod::robust;
        std::vector<std::exception_ptr> failed(batch.size());
#pragma omp parallel for schedule(static) if (parallel)
        for (int64_t i = 0; i < static_cast<int64_t>(batch.size()); ++i) try {
            api::BuiltOutput b = delivered ? api::build_output(m, batch[i], switch_points) : api::BuiltOutput{};
            if (!delivered) b.decoded = model::decode_output(m, batch[i]);
            const io::Motion& before = b.decoded.decoded.motion;
            if (delivered)
              fixed[i] = {delivered_features(batch[i].features, before, b.final_motion,
                                             b.motion_of(m).skeleton.num_joints(), st.rot6d),
                          b.final_motion};
            raw[i] = {batch[i].features, before};
          } catch (...) {
            failed[i] = std::current_exception();  // rethrown below, outside the parallel region
          }
        for (const auto& e : failed)
          if (e) std::rethrow_exception(e);
        ev.add(raw);
        if (delivered) ev_fixed->add(fixed);
        batch.clear();
      };
      for (int64_t i = 0; i < n; ++i) {
        batch.push_back(model::sample(m, map, sd + static_cast<uint64_t>(i)));
        if (batch.size() == batch_size(map.frames, sources) || i + 1 == n) score();
      }
      if (first) {
        acc = ev.finish();
        if (delivered) acc_fixed = ev_fixed->finish();
      } else {
        acc.merge(ev.finish());
        if (delivered) acc_fixed.merge(ev_fixed->finish());
      }
      first = false;
    }
    for (int k = 0; k < m.K(); ++k) {
      const model::SampleResult r = model::reconstruct(m, k);
      const Eigen::MatrixXd& M = m.motions[k].features;
      SB_CHECK(r.features.rows() == M.rows() && r.features.cols() == M.cols(),
               "[eval] reconstruction of {} has {}x{} values, the motion {}x{}", m.motions[k].name, r.features.rows(),
               r.features.cols(), M.rows(), M.cols());
      hd.reconstruction_error.push_back({m.motions[k].name, (r.features - M).array().square().mean() * 1e5});
      if (m.motions[k].skeleton.num_contacts() > 0) {
        // Both decoded as an output is (decode_output), on the skeleton that decoding picks.
        auto skating = [&](const Eigen::MatrixXd& f) {
          model::SampleResult s;
          s.features = f;
          s.dominant = k;
          const model::DecodedOutput d = model::decode_output(m, s);
          return model::feature_skating(m.motions[d.skeleton_motion].skeleton, d.decoded.motion, f);
        };
        hd.reconstruction_skating.push_back({m.motions[k].name, skating(r.features), skating(M)});
      }
    }
    hd.model = base_name(model_path);
    hd.preset = m.options.preset_name();
    hd.samples = n;
    hd.seed = sd;
    title = base_name(model_path) + (map_arg ? " blend " + hd.map : std::string(" variations of ") + m.motions[0].name);
  }
  hd.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  io::json::Value report = model::report_json(acc, hd);
  if (delivered) {
    // The same keys for the delivered output (no header fields), and which fix made it.
    io::json::Value d = model::report_json(acc_fixed, hd);
    io::json::Value o = io::json::Value::object();
    o.set("foot_fix", fix_method);
    o.set("transition_smooth", smoothed);
    for (const char* k : {"coverage_gt2gen", "coverage_gen2gt", "global_diversity", "local_diversity", "pose_distance",
                          "pace", "l2_velocity", "l2_acceleration", "peak_jerk", "foot_skating", "parts"})
      o.set(k, d.at(k));
    report.set("delivered", o);
  } else {
    report.set("delivered", io::json::Value());
  }
  const std::string text = io::json::dump(report, 2) + "\n";
  io::OutputSet set("eval", mode);  // the report and its plot land together or not at all
  set.stage(*json_out, text);
  if (plot_out) set.stage(*plot_out, plot_svg(acc, title));
  set.commit();
  if (delivered) {
    std::printf("raw generator output:\n%s", model::report_table(acc, hd).c_str());
    std::printf("delivered (smoothed and foot-fixed, as blend writes it):\n%s",
                model::report_table(acc_fixed, hd).c_str());
  } else {
    std::printf("%s", model::report_table(acc, hd).c_str());
  }
  std::printf("[eval] wrote %s\n", json_out->c_str());
  if (plot_out) std::printf("[eval] wrote %s\n", plot_out->c_str());
  return cli::kExitOk;
}

const std::string kHelp =
    std::string(
        "usage: skelblend eval MODEL [--map SPEC] [--samples N] [--seed N] --json OUT.json [--plot OUT.svg]\n"
        "       skelblend eval --motion OUT.bvh --against A.bvh [B.bvh ...] [--map SPEC] --json OUT.json\n\n"
        "The SPEC section 10 metrics (docs/evaluation.md): coverage both ways, global and local diversity,\n"
        "reconstruction error, L2 velocity/acceleration around each switch, peak jerk, foot skating, and the\n"
        "nearest-pose distance in body heights with pose coverage. A model is scored twice, on its raw\n"
        "generator output and on the delivered output (foot-fixed as blend writes it; key \"delivered\"):\n"
        "without --map, N variations of 2*T_k frames of each motion k against motion k; with --map, N\n"
        "blends, each part that plays one clip against that clip. --motion scores one BVH (e.g. a crossfade\n"
        "or a blend's OUT.bvh) against its sources the same way.\n"
        "Exit 0 on success, 1 on an error, 2 on a usage error.\n\n"
        "  --map SPEC              an id map (as for blend); with --motion, indices or clip file stems\n"
        "  --samples N             generated samples, 1..1000000 (default: the model's eval_samples, 200);\n"
        "                          time grows with samples x output frames x clip frames, memory stays\n"
        "                          within about 512 MB of patch tables (fewer samples at once when long)\n"
        "  --seed N                seed of the first sample, sample i uses N + i (default eval_seed, 0)\n"
        "  --json OUT.json         the report (keys in docs/evaluation.md)\n"
        "  --plot OUT.svg          per-joint L2 velocity and acceleration, transition windows shaded\n"
        "  --l2-joints R           blend_code | anatomical (default: the model's l2_joints)\n"
        "  --eval-feats F          raw | orthonormalised (default: the model's eval_feats)\n"
        "  --foot-fix M            robust | ganimator | off: the fix of the delivered output (default: the\n"
        "                          model's foot_fix; with off, a blend is still smoothed unless\n"
        "                          --set transition_smooth=false)\n"
        "  --set NAME=VALUE        an inference/export option, as for blend (repeatable; foot_fix_gate, ...)\n"
        "  --force                 overwrite existing report or plot files\n"
        "  --motion OUT.bvh        score this BVH instead of a model; sources after --against\n"
        "                          (clips may be cut as for train: CLIP.bvh@FROM:TO)\n"
        "  (with --motion, the clip loading flags:)\n") +
    cli::MotionFlags::help;

static cli::VerbRegistrar reg{
    {"eval", "score a model or a BVH with the SPEC section 10 metrics (JSON, table, SVG)", kHelp, run_eval}};

}  // namespace
