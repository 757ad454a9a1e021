// `skelblend train`: trains the GAN pyramid on K clips and writes the model file, with a progress bar,
// a JSON-lines training log beside the model, atomic checkpoints after every stage group and every few
// minutes, Ctrl-C saving a resumable model, and --resume continuing bit-exactly. The run itself (output
// checks, trial save, log, checkpoints, resume, stopping) is model/train/training_run.h, which the embedding
// API trains through too; this file is its command line: flags, the progress bar, messages and signals.
// Outputs (docs/outputs.md): both MODEL and MODEL.log.jsonl are checked before any training (absent
// unless --force/--resume, regular files, not an input clip, creatable there), and the model is written
// once into a temp file at start-up, which proves every stored string and the directory before hours of
// work; each save is linked into place without replacing a file someone else created meanwhile. Ctrl-C,
// SIGTERM and SIGHUP save a resumable model; a second signal while saving only says that the save goes on.
// The log is never written through a link (io/log_file.h). Checked by tests/tools/test_cli_train.cpp,
// tests/tools/test_cli_outputs.cpp and tests/tools/test_cli_signals.cpp.
#include <chrono>
#include <cstdio>
#include <limits>
#include <optional>

#include "io/run_journal.h"
#include "kernels/cuda_backend.h"
#include "model/train/training_run.h"
#include "tools/cli.h"
#include "tools/clip_arg.h"
#include "tools/motion_flags.h"
#include "tools/progress.h"
#include "tools/signals.h"

namespace {

using namespace sb;
using namespace sb::model;

const char* kHelp =
    "usage: skelblend train CLIP.bvh[@FROM:TO] ... -o MODEL [options]\n"
    "\n"
    "Trains one model on K clips of one skeleton (K >= 1; each clip is one motion of the id map).\n"
    "A clip may be cut: walk.bvh@2s:8s or walk.bvh@60:240 (frames at 30 fps, end exclusive).\n"
    "\n"
    "  -o, --output MODEL   the model file to write (refused if it or MODEL.log.jsonl exists, unless\n"
    "                       --force or --resume; never one of the clips)\n"
    "  --preset NAME        paper (default, 15000 iterations per group) | quick (300) | ganimator\n"
    "  --iters N            iterations per stage group (overrides the preset)\n"
    "  --seed N             seed of every random draw, 0..9223372036854775807 (default 1337)\n"
    "  --set NAME=VALUE     any option by its SPEC name (repeatable; see skelblend options)\n"
    "  --device D           auto | cpu | cuda (auto: cuda when this build and machine have it)\n"
    "  --resume             continue the interrupted training stored in MODEL\n"
    "  --force              overwrite MODEL and MODEL.log.jsonl\n"
    "  --quiet              no progress output\n"
    "  --checkpoint-minutes M   save MODEL every M minutes too (default 5; 0: only after each group)\n"
    "  motion flags: --lenient --family --joints --contacts --contact-threshold --contact-order --scale\n"
    "                --fps --up-axis --skeleton --take (as for inspect)\n"
    "\n"
    "Writes MODEL and MODEL.log.jsonl (one JSON object per logged iteration). Ctrl-C, SIGTERM or SIGHUP\n"
    "stops after the current iteration, saves MODEL and exits with 128 + the signal's number (130 for\n"
    "Ctrl-C, 143 for SIGTERM, 129 for SIGHUP); run the same command with --resume to continue. Exit 0 on\n"
    "success, 1 on an error, 2 on a usage error (a bad flag or option value).\n";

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

int run(const std::vector<std::string>& argv) {
  const auto verb_start = std::chrono::steady_clock::now();
  std::string output, preset = "paper", device = "auto";
  std::optional<std::string> iters;
  std::optional<uint64_t> seed;
  std::vector<std::string> sets;
  std::optional<std::string> seed_arg;
  bool resume = false, force = false, quiet = false;
  double checkpoint_minutes = 5;
  cli::MotionFlags mf;
  cli::Args args("train");
  args.option("output", &output)
      .short_alias('o', "output")
      .option("preset", &preset)
      .option("iters", &iters)
      .option("seed", &seed_arg)
      .repeated("set", &sets)
      .option("device", &device)
      .flag("resume", &resume)
      .flag("force", &force)
      .flag("quiet", &quiet)
      .option("checkpoint-minutes", &checkpoint_minutes)
      .check("preset", cli::one_of(preset_names()))
      .check("iters", cli::option_value("iterations"))
      .check("set", cli::option_assignment())
      .check("device", cli::one_of({"auto", "cpu", "cuda"}))
      .check("checkpoint-minutes", cli::number_in(0, 1e9));
  mf.declare(args);
  std::vector<std::string> clips = args.parse(argv);
  if (seed_arg) {
    // The model file stores the seed as a signed 64-bit integer (docs/options.md): 0..2^63-1.
    seed = cli::parse_uint64("train", "seed", *seed_arg);
    if (*seed > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
      throw cli::UsageError(fmt::format("[train] --seed {}: a training seed must be 0..{}", *seed_arg,
                                        std::numeric_limits<int64_t>::max()));
  }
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
            cuda::compiled() ? "this machine has no usable CUDA device"
                             : "this skelblend was built without CUDA (no nvcc at build time)");
  const Device dev = (device == "cuda" || (device == "auto" && cuda::available())) ? Device::CUDA : Device::CPU;
  if (checkpoint_minutes < 0) throw cli::UsageError("[train] --checkpoint-minutes must be >= 0");

  std::vector<ClipSource> clip_args;
  for (auto& c : clips) {
    clip_args.push_back(sb::cli::parse_clip_arg(c));
    clip_args.back().scene = {mf.skeleton, mf.take};
  }
  // Ctrl-C, SIGTERM and SIGHUP from here on save a resumable model (during loading: as soon as training
  // starts), and the exit code is 128 + the first one's number. Later signals cannot stop that save (a
  // half-written model is worth nothing), they only say so (tools/signals.h). Checkpoints are kept whatever
  // happens later: trained work is never undone with the run (io/run_journal.h).
  const cli::StopOnSignal stop(
      "stopping after the current iteration to save a resumable model",
      "\n[train] saving the model; Ctrl-C again does not stop the save (nor SIGTERM or SIGHUP), please wait\n");
  io::stop_journal();

  Options opt;
  if (resume) {
    if (!sets.empty() || iters || seed || preset != "paper")
      throw cli::UsageError(
          "[train] --resume continues with the options stored in the model; drop --set/--iters/--seed/--preset");
  } else {
    // A value the option table refuses is a usage error, as a bad flag is (exit 2).
    cli::as_usage_error([&] {
      opt = Options::preset(preset);
      apply_motion_flags(mf, opt);
      if (iters) opt.set("iterations", *iters);
      if (seed) opt.set("seed", std::to_string(*seed));
      for (auto& s : sets) opt.assign(s);
    });
  }
  // The run's own messages on stderr: warnings always, the rest unless --quiet.
  TrainingRunSpec spec;
  spec.clips = std::move(clip_args);
  spec.output = output;
  spec.options = std::move(opt);
  spec.resume = resume;
  spec.force = force;
  spec.lenient = mf.lenient;
  spec.device = dev;
  spec.checkpoint_minutes = checkpoint_minutes;
  const double start_up = std::chrono::duration<double>(std::chrono::steady_clock::now() - verb_start).count();
  TrainingRun training(std::move(spec), [&](TrainingRun::Note kind, const std::string& text) {
    if (kind == TrainingRun::Note::warning || !quiet) std::fprintf(stderr, "%s\n", text.c_str());
  });
  cli::ProgressBar bar(cli::ProgressBar::detect(quiet));
  const TrainingRun::Outcome outcome = training.run(
      [&](const RunProgress& rp) {
        const Progress& p = rp.step;
        const auto& l = p.losses;
        std::string text =
            fmt::format("group {}/{} [{}] it {}/{} {:.2f} it/s | D {:.4f} gp {:.4f} adv {:.4f} con {:.4f} rec {:.4f}",
                        p.group + 1, p.groups, fmt::join(p.stages, ","), p.iteration, p.iterations, rp.iterations_per_s,
                        l.critic, l.gp, l.adversarial, l.contact, l.reconstruction);
        bar.update(text, rp.fraction, rp.eta_s, p.iteration == p.iterations);
      },
      [&] { return stop.requested(); });
  if (outcome == TrainingRun::Outcome::already_trained) {
    std::printf("%s is already fully trained\n", output.c_str());
    return 0;
  }
  if (outcome == TrainingRun::Outcome::interrupted) {
    bar.finish("interrupted");
    std::fprintf(
        stderr,
        "[train] interrupted: saved %s at group %d iteration %lld; continue with the same command and --resume\n",
        output.c_str(), training.trainer().state().group + 1,
        static_cast<long long>(training.trainer().state().iteration));
    return cli::exit_code_for_signal(stop.signal());
  }
  bar.finish("trained");
  if (!quiet) {
    // Where the wall time went: what a user timing the first blend sees beside the iterations.
    const sb::model::RunTimes& t = training.times();
    const double its = t.training - t.captures - t.saving;
    std::string graphs =
        t.graphs ? fmt::format(", {} CUDA graph capture{} {:.2f} s", t.graphs, t.graphs == 1 ? "" : "s", t.captures)
                 : std::string();
    std::fprintf(stderr,
                 "[train] time: %.2f s = start-up %.2f s (arguments, device), set-up %.2f s (clips, checks), "
                 "iterations %.2f s%s, %d save%s %.2f s\n",
                 start_up + t.setup + t.training, start_up, t.setup, its, graphs.c_str(), t.saves,
                 t.saves == 1 ? "" : "s", t.saving);
  }
  std::printf("model: %s\nlog:   %s\n", output.c_str(), training.log_path().c_str());
  return 0;
}

sb::cli::VerbRegistrar reg{{"train", "train a model on BVH clips", kHelp, run}};

}  // namespace
