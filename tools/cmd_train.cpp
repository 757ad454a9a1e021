// `skelblend train`: trains the GAN pyramid on K clips and writes the model file, with a progress bar,
// a JSON-lines training log beside the model, atomic checkpoints after every stage group and every few
// minutes, Ctrl-C saving a resumable model, and --resume continuing bit-exactly.
#include <csignal>
#include <cstdio>
#include <fstream>

#include "io/atomic_file.h"
#include "kernels/cuda_backend.h"
#include "model/json.h"
#include "model/model_file.h"
#include "tools/cli.h"
#include "tools/motion_flags.h"
#include "tools/progress.h"

namespace {

using namespace sb;
using namespace sb::model;

volatile std::sig_atomic_t g_interrupted = 0;
void on_sigint(int) { g_interrupted = 1; }

const char* kHelp =
    "usage: skelblend train CLIP.bvh[@FROM:TO] ... -o MODEL [options]\n"
    "\n"
    "Trains one model on K clips of one skeleton (K >= 1; each clip is one motion of the id map).\n"
    "A clip may be cut: walk.bvh@2s:8s or walk.bvh@60:240 (frames at 30 fps, end exclusive).\n"
    "\n"
    "  -o, --output MODEL   the model file to write (refused if it exists, unless --force or --resume)\n"
    "  --preset NAME        paper (default, 15000 iterations per group) | quick (300) | ganimator\n"
    "  --iters N            iterations per stage group (overrides the preset)\n"
    "  --seed N             seed of every random draw (default 1337)\n"
    "  --set NAME=VALUE     any option by its SPEC name (repeatable; see skelblend options)\n"
    "  --device D           auto | cpu | cuda (auto: cuda when this build and machine have it)\n"
    "  --resume             continue the interrupted training stored in MODEL\n"
    "  --force              overwrite MODEL\n"
    "  --quiet              no progress output\n"
    "  --checkpoint-minutes M   save MODEL every M minutes too (default 5; 0: only after each group)\n"
    "  motion flags: --lenient --family --joints --contacts --contact-threshold --contact-order --scale\n"
    "                --fps --up-axis (as for inspect)\n"
    "\n"
    "Writes MODEL and MODEL.log.jsonl (one JSON object per logged iteration). Ctrl-C saves MODEL and\n"
    "exits with code 130; run the same command with --resume to continue.\n";

// Motion flags become options (the model file records every value used).
void apply_motion_flags(const cli::MotionFlags& f, Options& o) {
  if (f.from || f.to) throw cli::UsageError("[train] cut clips with CLIP.bvh@FROM:TO instead of --from/--to");
  if (f.family != "auto") o.set("skeleton_family", f.family);
  if (!f.joints.empty()) o.set("joints", fmt::format("{}", fmt::join(cli::MotionFlags::split(f.joints), ",")));
  if (!f.contacts.empty()) o.set("contacts", fmt::format("{}", fmt::join(cli::MotionFlags::split(f.contacts), ",")));
  if (f.contact_threshold) o.set("contact_threshold", *f.contact_threshold);
  if (f.contact_order) o.set("contact_order", *f.contact_order);
  if (f.scale) o.set("unit_scale", *f.scale);
  if (f.fps) o.set("fps_mode", *f.fps == "30" ? "auto" : *f.fps);
  if (f.up_axis) o.set("up_axis", *f.up_axis);
}

// Relative cost of one iteration of each group: the chain runs every stage up to the group's last.
std::vector<double> group_costs(const Trainer& t) {
  std::vector<double> cost;
  const auto& p = t.pyramid();
  for (auto& g : t.groups()) {
    double c = 0;
    for (int s = 0; s <= g.back(); ++s)
      for (int k = 0; k < p.K; ++k) c += static_cast<double>(p.lengths[s][k]) * (s >= g.front() ? 4.0 : 1.0);
    cost.push_back(c);
  }
  return cost;
}

int run(const std::vector<std::string>& argv) {
  std::string output, preset = "paper", device = "auto";
  std::optional<std::string> iters, seed;
  std::vector<std::string> sets;
  bool resume = false, force = false, quiet = false;
  double checkpoint_minutes = 5;
  cli::MotionFlags mf;
  cli::Args args("train");
  args.option("output", &output).short_alias('o', "output").option("preset", &preset).option("iters", &iters)
      .option("seed", &seed).repeated("set", &sets).option("device", &device).flag("resume", &resume)
      .flag("force", &force).flag("quiet", &quiet).option("checkpoint-minutes", &checkpoint_minutes);
  mf.declare(args);
  std::vector<std::string> clips = args.parse(argv);
  if (args.help_requested) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  if (clips.empty()) throw cli::UsageError("[train] expected at least one BVH clip");
  if (output.empty()) throw cli::UsageError("[train] expected -o MODEL");
  if (device != "auto" && device != "cpu" && device != "cuda")
    throw cli::UsageError(fmt::format("[train] --device must be auto, cpu or cuda, got '{}'", device));
  if (device == "cuda" && !cuda::available())
    SB_FAIL("[train] --device cuda: {}; use --device cpu or auto",
            cuda::compiled() ? "this machine has no usable CUDA device" : "this skelblend was built without CUDA (no nvcc at build time)");
  const Device dev = (device == "cuda" || (device == "auto" && cuda::available())) ? Device::CUDA : Device::CPU;
  if (checkpoint_minutes < 0) throw cli::UsageError("[train] --checkpoint-minutes must be >= 0");

  std::vector<ClipArg> clip_args;
  for (auto& c : clips) clip_args.push_back(parse_clip_arg(c));

  Options opt;
  if (resume) {
    SB_CHECK(io::path_exists(output), "[train] --resume: {} does not exist", output);
    if (!sets.empty() || iters || seed || preset != "paper")
      throw cli::UsageError("[train] --resume continues with the options stored in the model; drop --set/--iters/--seed/--preset");
    opt = model_options(output);
  } else {
    cli::check_can_write(output, force);
    opt = Options::preset(preset);
    apply_motion_flags(mf, opt);
    if (iters) opt.set("iterations", *iters);
    if (seed) opt.set("seed", *seed);
    for (auto& s : sets) opt.assign(s);
  }
  std::vector<MotionData> motions = load_training_motions(clip_args, opt, mf.lenient);
  for (auto& m : motions)
    for (auto& w : m.clip.warnings) std::fprintf(stderr, "[train] %s: warning: %s\n", m.clip.path.c_str(), w.c_str());
  Trainer trainer(std::move(motions), opt, dev);
  if (resume) {
    restore_trainer(trainer, output);
    if (trainer.state().finished) {
      std::printf("%s is already fully trained\n", output.c_str());
      return 0;
    }
  }
  const auto groups = trainer.groups();
  const int64_t per_group = trainer.iterations_per_group();
  const std::vector<double> cost = group_costs(trainer);
  double total_cost = 0;
  for (double c : cost) total_cost += c * static_cast<double>(per_group);

  if (!quiet) {
    const auto& p = trainer.pyramid();
    std::fprintf(stderr, "[train] %d motion(s), %d stages in %zu groups, %lld iterations per group, preset %s, seed %lld, on %s\n",
                 p.K, p.S, groups.size(), static_cast<long long>(per_group), opt.preset_name().c_str(),
                 static_cast<long long>(opt.i64("seed")), dev == Device::CUDA ? cuda::device_name().c_str() : "the CPU");
    for (int k = 0; k < p.K; ++k) {
      std::vector<int64_t> lv;
      for (int s = 0; s < p.S; ++s) lv.push_back(p.lengths[s][k]);
      std::fprintf(stderr, "[train]   %s: %d frames, levels %s\n", trainer.motions()[k].name.c_str(),
                   trainer.motions()[k].frames(), fmt::format("{}", fmt::join(lv, " ")).c_str());
    }
  }
  // Training log beside the model (appended on resume).
  const std::string log_path = output + ".log.jsonl";
  std::ofstream log(log_path, resume ? std::ios::app : std::ios::trunc);
  SB_CHECK(log.good(), "[train] cannot write the training log {}", log_path);

  cli::ProgressBar bar(cli::ProgressBar::detect(quiet));
  auto t0 = std::chrono::steady_clock::now(), last_save = t0;
  double cost_done_start = 0;
  for (int g = 0; g < trainer.state().group; ++g) cost_done_start += cost[g] * static_cast<double>(per_group);
  cost_done_start += cost[std::min<size_t>(trainer.state().group, cost.size() - 1)] * static_cast<double>(trainer.state().iteration);
  double cost_done = cost_done_start;
  int64_t its_done = 0;

  g_interrupted = 0;
  auto prev = std::signal(SIGINT, on_sigint);
  auto save = [&] { save_model(output, trainer); last_save = std::chrono::steady_clock::now(); };
  try {
    trainer.train(
        [&](const Progress& p) {
          cost_done += cost[p.group];
          ++its_done;
          const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          const double rate = (cost_done - cost_done_start) / std::max(el, 1e-9);
          const double eta = rate > 0 ? (total_cost - cost_done) / rate : -1;
          const auto& l = p.losses;
          std::string text = fmt::format(
              "group {}/{} [{}] it {}/{} {:.2f} it/s | D {:.4f} gp {:.4f} adv {:.4f} con {:.4f} rec {:.4f}", p.group + 1,
              p.groups, fmt::join(p.stages, ","), p.iteration, p.iterations,
              static_cast<double>(its_done) / std::max(el, 1e-9), l.critic,
              l.gp, l.adversarial, l.contact, l.reconstruction);
          bar.update(text, cost_done / std::max(total_cost, 1e-9), eta, p.iteration == p.iterations);
          json::Value rec = json::Value::object();
          rec.set("group", static_cast<int64_t>(p.group + 1));
          json::Value st = json::Value::array();
          for (int s : p.stages) st.push(static_cast<int64_t>(s));
          rec.set("stages", st);
          rec.set("iteration", p.iteration);
          rec.set("critic", l.critic);
          rec.set("gp", l.gp);
          rec.set("adversarial", l.adversarial);
          rec.set("contact", l.contact);
          rec.set("reconstruction", l.reconstruction);
          log << json::dump(rec) << "\n";
          if (checkpoint_minutes > 0 &&
              std::chrono::duration<double>(std::chrono::steady_clock::now() - last_save).count() > 60.0 * checkpoint_minutes)
            save();
        },
        [&] {
          log.flush();
          save();
        },
        [&] { return g_interrupted != 0; });
  } catch (...) {
    std::signal(SIGINT, prev);
    log.flush();
    throw;
  }
  std::signal(SIGINT, prev);
  if (g_interrupted) {
    save();
    bar.finish("interrupted");
    std::fprintf(stderr, "[train] interrupted: saved %s at group %d iteration %lld; continue with the same command and --resume\n",
                 output.c_str(), trainer.state().group + 1, static_cast<long long>(trainer.state().iteration));
    return 130;
  }
  save();
  bar.finish("trained");
  std::printf("model: %s\nlog:   %s\n", output.c_str(), log_path.c_str());
  return 0;
}

sb::cli::VerbRegistrar reg{{"train", "train a model on BVH clips", kHelp, run}};

}  // namespace
