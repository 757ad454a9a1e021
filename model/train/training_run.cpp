// One training run: output checks, loading, memory check, trial save, log, checkpoints, resume and stop
// (model/train/training_run.h).
#include "model/train/training_run.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "io/atomic_file.h"
#include "io/json.h"
#include "io/log_file.h"
#include "io/run_journal.h"
#include "kernels/cuda_backend.h"
#include "model/file/model_file.h"
#include "model/train/training_memory.h"

namespace sb::model {

namespace {

// Device and inode of the file at `p`, if any (to know a model file as the one this run wrote).
std::optional<std::pair<dev_t, ino_t>> file_id(const std::string& p) {
  struct stat st {};
  if (::lstat(p.c_str(), &st) != 0) return std::nullopt;
  return std::make_pair(st.st_dev, st.st_ino);
}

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

unsigned long long mib(uint64_t b) { return static_cast<unsigned long long>((b + (1 << 20) - 1) >> 20); }

}  // namespace

ClipSource parse_clip_source(const std::string& arg) {
  ClipSource c;
  const auto at = arg.rfind('@');
  c.path = at == std::string::npos ? arg : arg.substr(0, at);
  if (at != std::string::npos) {
    const std::string range = arg.substr(at + 1);
    const auto colon = range.find(':');
    SB_CHECK(colon != std::string::npos, "[clip] {}: expected PATH@FROM:TO (e.g. walk.bvh@2s:8s or walk.bvh@60:240)",
             arg);
    c.from_s = parse_time(range.substr(0, colon), arg);
    c.to_s = parse_time(range.substr(colon + 1), arg);
    SB_CHECK(*c.to_s > *c.from_s, "[clip] {}: the cut ends before it starts", arg);
    // The end is exclusive at the output's 30 fps (@60:240 is 180 frames): stop half a frame before it.
    *c.to_s -= 0.5 / 30.0;
  }
  c.name = std::filesystem::path(c.path).stem().string();
  return c;
}

TrainingRun::TrainingRun(TrainingRunSpec spec, NoteFn on_note)
    : spec_(std::move(spec)), note_(std::move(on_note)), opt_(spec_.options), log_path_(spec_.output + ".log.jsonl") {
  const std::string& output = spec_.output;
  const bool resume = spec_.resume, force = spec_.force;
  SB_CHECK(!spec_.clips.empty(), "[train] expected at least one clip");
  SB_CHECK(!output.empty(), "[train] no model file given to write");
  SB_CHECK(std::isfinite(spec_.checkpoint_minutes) && spec_.checkpoint_minutes >= 0,
           "[train] the checkpoint interval must be >= 0 minutes, got {}", spec_.checkpoint_minutes);
  // Every output is checked before anything is loaded or trained. The clips are inputs: never replaced.
  std::vector<std::pair<std::string, std::string>> inputs;
  for (const auto& c : spec_.clips) inputs.push_back({c.path, "input clip"});
  const io::Replace first_mode = force || resume ? io::Replace::regular : io::Replace::never;
  if (resume) SB_CHECK(io::path_exists(output), "[train] --resume: {} does not exist", output);
  io::check_output_path(output, first_mode, inputs, "train");
  inputs.push_back({output, "model file"});
  io::check_output_path(log_path_, first_mode, inputs, "train");
  if (resume) io::check_log_appendable(log_path_, "train");
  if (resume) opt_ = model_options(output);
  std::vector<MotionData> motions = load_training_motions(spec_.clips, Settings(opt_), spec_.lenient);
  for (auto& m : motions)
    for (auto& w : m.clip.warnings) note(Note::warning, fmt::format("[train] {}: warning: {}", m.clip.path, w));
  // The memory the run will need, against what this process may still use: refused now rather than in
  // the allocator hours later (on the CPU; a GPU run keeps its activations in device memory, checked
  // against the card's free memory below).
  {
    const MemoryEstimate need = estimate_training_memory(motions, Settings(opt_));
    std::string bound;
    const uint64_t avail = available_memory(&bound);
    note(Note::info,
         fmt::format("[train] memory: about {} MiB needed (estimate: {} weights, {} activations, {} data), "
                     "{} MiB available",
                     mib(need.total()), mib(need.weights), mib(need.activations), mib(need.data), mib(avail)));
    SB_CHECK(spec_.device == Device::CUDA || need.total() <= avail,
             "[train] {}: this run needs about {} MiB ({} MiB of weights and optimizer state, {} MiB of activations, "
             "{} MiB of training data) but {} MiB are available ({}); nothing was trained: train fewer or shorter "
             "clips, or fewer stages",
             output, mib(need.total()), mib(need.weights), mib(need.activations), mib(need.data), mib(avail), bound);
    if (spec_.device == Device::CUDA) {
      TrainingShape shape = training_shape(motions, Settings(opt_));
      GpuMemoryEstimate gpu = estimate_gpu_training_memory(shape);
      size_t free_bytes = 0, total_bytes = 0;
      cuda::memory_info(&free_bytes, &total_bytes);
      if (shape.cuda_graphs && gpu.total() > free_bytes) {
        // A captured step keeps its own pool: where that does not fit but eager steps do, train eagerly
        // (the same bits, more host launches) rather than refuse.
        shape.cuda_graphs = false;
        const GpuMemoryEstimate eager = estimate_gpu_training_memory(shape);
        if (eager.total() <= free_bytes) {
          note(Note::info, fmt::format("[train] CUDA graphs off: with them the run needs about {} MiB of GPU memory, "
                                       "{} MiB are free; the steps run eagerly (the same results)",
                                       mib(gpu.total()), mib(free_bytes)));
          gpu = eager;
          graphs_fit_ = false;
        }
      }
      note(Note::info,
           fmt::format("[train] GPU memory: about {} MiB needed (estimate: {} weights and Adam state, {} gradients, "
                       "{} activations, {} data, {} caching), {} of {} MiB free on {}",
                       mib(gpu.total()), mib(gpu.weights), mib(gpu.gradients), mib(gpu.activations), mib(gpu.data),
                       mib(gpu.caching), mib(free_bytes), mib(total_bytes), cuda::device_name()));
      check_gpu_memory(gpu, free_bytes, cuda::device_name(), output);
    }
  }
  trainer_ = std::make_unique<Trainer>(std::move(motions), opt_, spec_.device);
  Trainer& trainer = *trainer_;
  if (!graphs_fit_) trainer.set_cuda_graphs(false);
  if (resume) {
    restore_trainer(trainer, output);
    io::forget_input(output);  // the one input this run replaces: the model it resumes, by its checkpoints
    if (trainer.state().finished) {
      already_trained_ = true;
      return;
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
    const int stale = io::remove_stale_temps(output, header);
    if (stale > 0)
      note(Note::info, fmt::format("[train] removed {} temp file(s) of an earlier, killed run of {}", stale, output));
  }
  {
    const auto& p = trainer.pyramid();
    note(Note::info,
         fmt::format("[train] {} motion(s), {} stages in {} groups, {} iterations per group, preset {}, seed {}, on {}",
                     p.K, p.S, trainer.groups().size(), trainer.iterations_per_group(), opt_.preset_name(),
                     opt_.i64("seed"), spec_.device == Device::CUDA ? cuda::device_name() : "the CPU"));
    for (int k = 0; k < p.K; ++k) {
      std::vector<int64_t> lv;
      for (int s = 0; s < p.S; ++s) lv.push_back(p.lengths[s][k]);
      note(Note::info, fmt::format("[train]   {}: {} frames, levels {}", trainer.motions()[k].name,
                                   trainer.motions()[k].frames(), fmt::join(lv, " ")));
    }
  }
  // Training log beside the model (appended on resume), never written through a link (io/log_file.h). A log
  // this run created goes again if the run fails before its first save: it would only block the rerun.
  log_ = io::open_log_file(log_path_,
                           resume  ? io::LogOpen::append
                           : force ? io::LogOpen::replace
                                   : io::LogOpen::create,
                           "train");
  if (!resume) remove_log_ = file_id(log_path_);
  if (resume || force) ours_ = file_id(output);
}

TrainingRun::~TrainingRun() {
  if (!log_) return;
  std::fclose(log_);
  if (remove_log_ && file_id(log_path_) == remove_log_) ::unlink(log_path_.c_str());
}

// Saving: into a temp file, then published. Without force the first save never replaces anything
// (link(2): a MODEL created by someone else during training is kept); later saves replace only the file
// this run wrote (or, on resume, the one it resumed), re-checked just before the rename. A save that
// cannot take its place keeps the model under MODEL.unsaved.PID instead of losing it.
void TrainingRun::save() {
  const std::string& output = spec_.output;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string tmp = io::temp_name(output);
  save_model(tmp, *trainer_);
  remove_log_.reset();  // a model of this run exists from here on (as MODEL, or kept beside it)
  const auto now_there = file_id(output);
  const io::Replace mode =
      spec_.force || (now_there && ours_ && *now_there == *ours_) ? io::Replace::regular : io::Replace::never;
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
  ours_ = file_id(output);
  last_save_ = std::chrono::steady_clock::now();
  unsaved_ = false;
  times_.saving += std::chrono::duration<double>(last_save_ - t0).count();
  ++times_.saves;
}

void TrainingRun::log_iteration(const Progress& p) {
  const auto& l = p.losses;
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
  std::fputs((io::json::dump(rec) + "\n").c_str(), log_);
  std::fflush(log_);  // whole lines as they come, for `tail -f` (an iteration costs far more)
}

TrainingRun::Outcome TrainingRun::run(const std::function<void(const RunProgress&)>& on_progress,
                                      const std::function<bool()>& stop) {
  if (already_trained_) return Outcome::already_trained;
  SB_CHECK(!ran_, "[train] {}: this training run has already run", spec_.output);
  ran_ = true;
  Trainer& trainer = *trainer_;
  const int64_t per_group = trainer.iterations_per_group();
  const std::vector<double> cost = group_costs(trainer);
  double total_cost = 0;
  for (double c : cost) total_cost += c * static_cast<double>(per_group);
  const auto t0 = std::chrono::steady_clock::now();
  times_.setup = std::chrono::duration<double>(t0 - created_).count();
  last_save_ = t0;
  double cost_done_start = 0;
  for (int g = 0; g < trainer.state().group; ++g) cost_done_start += cost[g] * static_cast<double>(per_group);
  cost_done_start +=
      cost[std::min<size_t>(trainer.state().group, cost.size() - 1)] * static_cast<double>(trainer.state().iteration);
  double cost_done = cost_done_start;
  int64_t its_done = 0;
  const auto stopping = [&] { return stop_flag_.load() || (stop && stop()); };
  try {
    trainer.train(
        [&](const Progress& p) {
          cost_done += cost[p.group];
          ++its_done;
          unsaved_ = true;
          const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          const double rate = (cost_done - cost_done_start) / std::max(el, 1e-9);
          RunProgress rp;
          rp.step = p;
          rp.done = its_done;
          rp.fraction = cost_done / std::max(total_cost, 1e-9);
          rp.eta_s = rate > 0 ? (total_cost - cost_done) / rate : -1;
          rp.iterations_per_s = static_cast<double>(its_done) / std::max(el, 1e-9);
          if (on_progress) on_progress(rp);
          log_iteration(p);
          if (spec_.checkpoint_minutes > 0 &&
              std::chrono::duration<double>(std::chrono::steady_clock::now() - last_save_).count() >
                  60.0 * spec_.checkpoint_minutes)
            save();
        },
        [&] {
          std::fflush(log_);
          save();
        },
        stopping);
  } catch (...) {
    std::fflush(log_);
    throw;
  }
  std::fflush(log_);
  if (std::ferror(log_))
    note(Note::warning, fmt::format("[train] warning: the training log {} could not be written completely", log_path_));
  const bool interrupted = stopping();
  // The last group's end has saved the finished model already; an interruption inside a group has not.
  if (unsaved_ || times_.saves == 0) save();
  times_.training = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  times_.captures = trainer.capture_seconds();
  times_.graphs = trainer.captures();
  return interrupted ? Outcome::interrupted : Outcome::trained;
}

}  // namespace sb::model
