// One training run as a library object: the policy around the Trainer that `skelblend train` and the
// embedding API (api/session.h, include/skelblend/) share. A TrainingRun checks every output before any
// work (MODEL and MODEL.log.jsonl absent unless force/resume, regular files, no input clip, creatable
// there), loads the clips, refuses a run that would not fit in memory, writes the model once into a temp
// file (proving the directory and every stored string, and that the model would load) and removes stale
// temps of killed runs of the same output, opens the JSON-lines log beside the model (appended on resume,
// never written through a link: io/log_file.h), then trains with atomic checkpoints (temp file + link or
// rename, io/atomic_file.h) after every stage group and every few minutes, and stops after the current
// iteration when asked (a flag set from any thread, or a polled callback: the CLI's signal thread sets
// it), saving a model that resume continues bit-exactly. Progress goes to a callback (group, stages,
// iteration, losses, fraction done, ETA); messages a user should see go to another (the CLI prints them).
// Errors are sb::Error tagged "[train]". Checked by tests/tools/test_cli_train.cpp,
// tests/tools/test_cli_outputs.cpp, tests/tools/test_cli_signals.cpp (through the CLI) and
// tests/api/test_api_train.cpp (through the API, against the CLI's bytes).
#pragma once
#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "model/config/options.h"
#include "model/train/trainer.h"
#include "model/train/training_set.h"

namespace sb::model {

// The command line's clip syntax: PATH or PATH@A:B with A, B in frames at 30 fps or seconds ("2s"); the
// cut is [A, B): walk.bvh@60:240 and walk.bvh@2s:8s are both the 180 frames 60..239. The clip's name is
// the file's stem. Errors are "[clip] ARG: ...". (tools/clip_arg.h gives it to the CLI's verbs.)
ClipSource parse_clip_source(const std::string& arg);

struct TrainingRunSpec {
  std::vector<ClipSource> clips;
  std::string output;             // the model file; its log is output + ".log.jsonl"
  Options options;                // a new run's options (on resume the model's own are used)
  bool resume = false;            // continue the interrupted training stored in `output`
  bool force = false;             // replace `output` and its log
  bool lenient = false;           // clip reading (io::LoadOptions)
  Device device = Device::CPU;    // where the trainer runs (the caller checks that it is available)
  double checkpoint_minutes = 5;  // a checkpoint every this many minutes too (0: only after each group)
};

// One finished iteration, as the progress callback sees it.
struct RunProgress {
  Progress step;                // group, stages, iteration within the group, losses
  int64_t done = 0;             // iterations finished by this run (not counting those before a resume)
  double fraction = 0;          // of the whole training, by cost (a later group's iteration costs more)
  double eta_s = -1;            // seconds left at this run's rate (< 0: unknown)
  double iterations_per_s = 0;  // this run's iterations per second of wall time
};

// Where a run's wall time went (the CLI prints it after training), in seconds.
struct RunTimes {
  double setup = 0;     // from the run's creation to its first iteration: output checks, loading, memory checks,
                        // the trial save, the device's start-up
  double training = 0;  // run(): the iterations, the graph captures and the saves among them
  double captures = 0;  // of `training`: host time recording CUDA graphs (Trainer::capture_seconds)
  double saving = 0;    // of `training`: writing the model (after each group, at checkpoints and at the end)
  int graphs = 0, saves = 0;
};

class TrainingRun {
 public:
  enum class Note { warning, info };  // info: what the CLI's --quiet hides; warnings are always shown
  using NoteFn = std::function<void(Note, const std::string& text)>;
  enum class Outcome { trained, interrupted, already_trained };

  // Everything before training: the output checks, loading, the memory check, the trial save and the
  // log (in this order, so a refusal comes before any work). Throws sb::Error; a run that fails here
  // leaves nothing (a log it created is removed again).
  explicit TrainingRun(TrainingRunSpec spec, NoteFn on_note = {});
  ~TrainingRun();  // closes the log; removes it when this run created it and saved no model
  TrainingRun(const TrainingRun&) = delete;
  TrainingRun& operator=(const TrainingRun&) = delete;

  // Trains to the end (saving the model: Outcome::trained) or until a stop is requested (after the
  // iteration under way the model is saved resumable: Outcome::interrupted). A model that resume found
  // finished is not touched (Outcome::already_trained). Call once. `on_progress` runs after every
  // iteration, on the calling thread, before that iteration is logged; `stop` (may be empty) is polled
  // after every iteration beside request_stop()'s flag.
  Outcome run(const std::function<void(const RunProgress&)>& on_progress, const std::function<bool()>& stop = {});
  // Asks run() to stop after the current iteration: from any thread, also from the progress callback.
  // Before run(), it stops after its first iteration.
  void request_stop() { stop_flag_.store(true); }

  const Trainer& trainer() const { return *trainer_; }
  const Options& options() const { return opt_; }
  const std::string& output() const { return spec_.output; }
  const std::string& log_path() const { return log_path_; }
  const RunTimes& times() const { return times_; }

 private:
  void save();
  void log_iteration(const Progress& p);
  void note(Note kind, const std::string& text) const {
    if (note_) note_(kind, text);
  }

  TrainingRunSpec spec_;
  NoteFn note_;
  Options opt_;
  std::string log_path_;
  std::unique_ptr<Trainer> trainer_;
  bool already_trained_ = false, ran_ = false;
  bool graphs_fit_ = true;  // false: the GPU estimate fits only without CUDA graphs
  std::atomic<bool> stop_flag_{false};
  std::FILE* log_ = nullptr;
  std::optional<std::pair<dev_t, ino_t>> remove_log_;  // the log this run created, while no model is saved
  std::optional<std::pair<dev_t, ino_t>> ours_;        // the model file this run wrote (or resumed)
  std::chrono::steady_clock::time_point last_save_;
  std::chrono::steady_clock::time_point created_ = std::chrono::steady_clock::now();
  bool unsaved_ = false;  // iterations ran since the last save
  RunTimes times_;
};

}  // namespace sb::model
