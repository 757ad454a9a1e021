// `skelblend train`: trains the GAN pyramid on K clips and writes the model file, with a progress bar,
// a JSON-lines training log beside the model, atomic checkpoints after every stage group and every few
// minutes, Ctrl-C saving a resumable model, and --resume continuing bit-exactly.
// Outputs (docs/outputs.md): both MODEL and MODEL.log.jsonl are checked before any training (absent
// unless --force/--resume, regular files, not an input clip, creatable there), and the model is written
// once into a temp file at start-up, which proves every stored string and the directory before hours of
// work; each save is linked into place without replacing a file someone else created meanwhile. Ctrl-C,
// SIGTERM and SIGHUP save a resumable model; a second signal while saving only says that the save goes on.
// The log is never written through a link (io/log_file.h). Checked by tests/tools/test_cli_train.cpp,
// tests/tools/test_cli_outputs.cpp and tests/tools/test_cli_signals.cpp.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>

#include "io/atomic_file.h"
#include "io/json.h"
#include "io/log_file.h"
#include "io/run_journal.h"
#include "kernels/cuda_backend.h"
#include "model/file/model_file.h"
#include "model/train/training_memory.h"
#include "tools/cli.h"
#include "tools/clip_arg.h"
#include "tools/motion_flags.h"
#include "tools/progress.h"
#include "tools/signals.h"

namespace {

using namespace sb;
using namespace sb::model;

// Device and inode of the file at `p`, if any (to know a model file as the one this run wrote).
std::optional<std::pair<dev_t, ino_t>> file_id(const std::string& p) {
  struct stat st {};
  if (::lstat(p.c_str(), &st) != 0) return std::nullopt;
  return std::make_pair(st.st_dev, st.st_ino);
}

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
  // Every output is checked before anything is loaded or trained. The clips are inputs: never replaced.
  const std::string log_path = output + ".log.jsonl";
  std::vector<std::pair<std::string, std::string>> inputs;
  for (const auto& c : clip_args) inputs.push_back({c.path, "input clip"});
  const io::Replace first_mode = force || resume ? io::Replace::regular : io::Replace::never;
  if (resume) SB_CHECK(io::path_exists(output), "[train] --resume: {} does not exist", output);
  io::check_output_path(output, first_mode, inputs, "train");
  inputs.push_back({output, "model file"});
  io::check_output_path(log_path, first_mode, inputs, "train");
  if (resume) io::check_log_appendable(log_path, "train");
  if (resume) opt = model_options(output);
  std::vector<MotionData> motions = load_training_motions(clip_args, opt, mf.lenient);
  for (auto& m : motions)
    for (auto& w : m.clip.warnings) std::fprintf(stderr, "[train] %s: warning: %s\n", m.clip.path.c_str(), w.c_str());
  // The memory the run will need, against what this process may still use: refused now rather than in
  // the allocator hours later (on the CPU; a GPU run keeps its activations in device memory, checked
  // against the card's free memory below).
  {
    const MemoryEstimate need = estimate_training_memory(motions, Settings(opt));
    std::string bound;
    const uint64_t avail = available_memory(&bound);
    const auto mib = [](uint64_t b) { return static_cast<unsigned long long>((b + (1 << 20) - 1) >> 20); };
    if (!quiet)
      std::fprintf(stderr,
                   "[train] memory: about %llu MiB needed (estimate: %llu weights, %llu activations, %llu data), %llu "
                   "MiB available\n",
                   mib(need.total()), mib(need.weights), mib(need.activations), mib(need.data), mib(avail));
    SB_CHECK(dev == Device::CUDA || need.total() <= avail,
             "[train] {}: this run needs about {} MiB ({} MiB of weights and optimizer state, {} MiB of activations, "
             "{} MiB of training data) but {} MiB are available ({}); nothing was trained: train fewer or shorter "
             "clips, or fewer stages",
             output, mib(need.total()), mib(need.weights), mib(need.activations), mib(need.data), mib(avail), bound);
    if (dev == Device::CUDA) {
      const GpuMemoryEstimate gpu = estimate_gpu_training_memory(training_shape(motions, Settings(opt)));
      size_t free_bytes = 0, total_bytes = 0;
      cuda::memory_info(&free_bytes, &total_bytes);
      if (!quiet)
        std::fprintf(
            stderr,
            "[train] GPU memory: about %llu MiB needed (estimate: %llu weights and Adam state, %llu gradients, "
            "%llu activations, %llu data, %llu caching), %llu of %llu MiB free on %s\n",
            mib(gpu.total()), mib(gpu.weights), mib(gpu.gradients), mib(gpu.activations), mib(gpu.data),
            mib(gpu.caching), mib(free_bytes), mib(total_bytes), cuda::device_name().c_str());
      check_gpu_memory(gpu, free_bytes, cuda::device_name(), output);
    }
  }
  Trainer trainer(std::move(motions), opt, dev);
  if (resume) {
    restore_trainer(trainer, output);
    io::forget_input(output);  // the one input this run replaces: the model it resumes, by its checkpoints
    if (trainer.state().finished) {
      std::printf("%s is already fully trained\n", output.c_str());
      return 0;
    }
  }
  // The model as it stands, written once into a temp file and removed: proves before any training that
  // the file can be written there (space, permissions, name length) and that every string it stores is
  // storable (a non-UTF-8 clip or joint name would otherwise fail only at the first save). Its first
  // bytes identify stale temps of earlier killed runs of this output, which go now.
  {
    const std::string probe = io::temp_name(output);
    std::string header;
    std::vector<uint8_t> b;
    try {
      save_model(probe, trainer);
      b = io::read_file_bytes(probe, "train");
      header.assign(b.begin(), b.begin() + static_cast<long>(std::min<size_t>(b.size(), 16)));
    } catch (const sb::Error& e) {
      ::unlink(probe.c_str());
      SB_FAIL("[train] {}: the model cannot be written, nothing was trained: {}", output, e.message());
    }
    ::unlink(probe.c_str());
    // The reader's rules on the model about to be trained (every verb loads it through them): a model that
    // would not load is refused now, not after hours of training.
    try {
      (void)load_model_bytes(b.data(), b.size(), output);
    } catch (const sb::Error& e) {
      SB_FAIL("[train] {}: the model would not load, nothing was trained: {}", output, e.message());
    }
    ::unlink(probe.c_str());
    const int stale = io::remove_stale_temps(output, header);
    if (stale > 0 && !quiet)
      std::fprintf(stderr, "[train] removed %d temp file(s) of an earlier, killed run of %s\n", stale, output.c_str());
  }
  const auto groups = trainer.groups();
  const int64_t per_group = trainer.iterations_per_group();
  const std::vector<double> cost = group_costs(trainer);
  double total_cost = 0;
  for (double c : cost) total_cost += c * static_cast<double>(per_group);

  if (!quiet) {
    const auto& p = trainer.pyramid();
    std::fprintf(
        stderr,
        "[train] %d motion(s), %d stages in %zu groups, %lld iterations per group, preset %s, seed %lld, on %s\n", p.K,
        p.S, groups.size(), static_cast<long long>(per_group), opt.preset_name().c_str(),
        static_cast<long long>(opt.i64("seed")), dev == Device::CUDA ? cuda::device_name().c_str() : "the CPU");
    for (int k = 0; k < p.K; ++k) {
      std::vector<int64_t> lv;
      for (int s = 0; s < p.S; ++s) lv.push_back(p.lengths[s][k]);
      std::fprintf(stderr, "[train]   %s: %d frames, levels %s\n", trainer.motions()[k].name.c_str(),
                   trainer.motions()[k].frames(), fmt::format("{}", fmt::join(lv, " ")).c_str());
    }
  }
  // Training log beside the model (appended on resume), never written through a link (io/log_file.h). A log
  // this run created goes again if the run fails before its first save: it would only block the rerun.
  std::FILE* log = io::open_log_file(log_path,
                                     resume  ? io::LogOpen::append
                                     : force ? io::LogOpen::replace
                                             : io::LogOpen::create,
                                     "train");
  struct LogCloser {
    std::FILE* f;
    std::string path;
    std::optional<std::pair<dev_t, ino_t>> remove;  // the log this run created, while no model is saved
    ~LogCloser() {
      std::fclose(f);
      if (remove && file_id(path) == remove) ::unlink(path.c_str());
    }
  } log_closer{log, log_path, resume ? std::nullopt : file_id(log_path)};

  cli::ProgressBar bar(cli::ProgressBar::detect(quiet));
  auto t0 = std::chrono::steady_clock::now(), last_save = t0;
  double cost_done_start = 0;
  for (int g = 0; g < trainer.state().group; ++g) cost_done_start += cost[g] * static_cast<double>(per_group);
  cost_done_start +=
      cost[std::min<size_t>(trainer.state().group, cost.size() - 1)] * static_cast<double>(trainer.state().iteration);
  double cost_done = cost_done_start;
  int64_t its_done = 0;

  // Saving: into a temp file, then published. Without --force the first save never replaces anything
  // (link(2): a MODEL created by someone else during training is kept); later saves replace only the file
  // this run wrote (or, on --resume, the one it resumed), re-checked just before the rename. A save that
  // cannot take its place keeps the model under MODEL.unsaved.PID instead of losing it.
  std::optional<std::pair<dev_t, ino_t>> ours;
  if (resume || force) ours = file_id(output);
  auto save = [&] {
    const std::string tmp = io::temp_name(output);
    save_model(tmp, trainer);
    log_closer.remove.reset();  // a model of this run exists from here on (as MODEL, or kept beside it)
    const auto now_there = file_id(output);
    const io::Replace mode =
        force || (now_there && ours && *now_there == *ours) ? io::Replace::regular : io::Replace::never;
    try {
      io::publish(tmp, output, mode, "train");
    } catch (const sb::Error& e) {
      const std::string kept = output + ".unsaved." + std::to_string(static_cast<long>(::getpid()));
      try {
        io::publish(tmp, kept, io::Replace::never, "train");
      } catch (const sb::Error&) {
        SB_FAIL("{}; the model is kept in {}", e.message(), tmp);
      }
      SB_FAIL("{}; the model is saved as {} instead", e.message(), kept);
    }
    ours = file_id(output);
    last_save = std::chrono::steady_clock::now();
  };
  try {
    trainer.train(
        [&](const Progress& p) {
          cost_done += cost[p.group];
          ++its_done;
          const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          const double rate = (cost_done - cost_done_start) / std::max(el, 1e-9);
          const double eta = rate > 0 ? (total_cost - cost_done) / rate : -1;
          const auto& l = p.losses;
          std::string text =
              fmt::format("group {}/{} [{}] it {}/{} {:.2f} it/s | D {:.4f} gp {:.4f} adv {:.4f} con {:.4f} rec {:.4f}",
                          p.group + 1, p.groups, fmt::join(p.stages, ","), p.iteration, p.iterations,
                          static_cast<double>(its_done) / std::max(el, 1e-9), l.critic, l.gp, l.adversarial, l.contact,
                          l.reconstruction);
          bar.update(text, cost_done / std::max(total_cost, 1e-9), eta, p.iteration == p.iterations);
          io::json::Value rec = io::json::Value::object();
          rec.set("group", static_cast<int64_t>(p.group + 1));
          io::json::Value st = io::json::Value::array();
          for (int s : p.stages) st.push(static_cast<int64_t>(s));
          rec.set("stages", st);
          rec.set("iteration", p.iteration);
          rec.set("critic", l.critic);
          rec.set("gp", l.gp);
          rec.set("adversarial", l.adversarial);
          rec.set("contact", l.contact);
          rec.set("reconstruction", l.reconstruction);
          std::fputs((io::json::dump(rec) + "\n").c_str(), log);
          std::fflush(log);  // whole lines as they come, for `tail -f` (an iteration costs far more)
          if (checkpoint_minutes > 0 &&
              std::chrono::duration<double>(std::chrono::steady_clock::now() - last_save).count() >
                  60.0 * checkpoint_minutes)
            save();
        },
        [&] {
          std::fflush(log);
          save();
        },
        [&] { return stop.requested(); });
  } catch (...) {
    std::fflush(log);
    throw;
  }
  std::fflush(log);
  if (std::ferror(log))
    std::fprintf(stderr, "[train] warning: the training log %s could not be written completely\n", log_path.c_str());
  if (stop.requested()) {
    save();
    bar.finish("interrupted");
    std::fprintf(
        stderr,
        "[train] interrupted: saved %s at group %d iteration %lld; continue with the same command and --resume\n",
        output.c_str(), trainer.state().group + 1, static_cast<long long>(trainer.state().iteration));
    return cli::exit_code_for_signal(stop.signal());
  }
  save();
  bar.finish("trained");
  std::printf("model: %s\nlog:   %s\n", output.c_str(), log_path.c_str());
  return 0;
}

sb::cli::VerbRegistrar reg{{"train", "train a model on BVH clips", kHelp, run}};

}  // namespace
