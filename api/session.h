// The embedding layer under the public API (include/skelblend) and the CLI's inference verbs: open a
// model once (file or in-memory image) with §9 option settings, then answer any number of requests
// (blend from a map or per-frame weights, generate, reconstruct), each returning its sampled result,
// decoded and foot-fixed output and the record its sidecar needs. Errors are sb::Error tagged with the
// caller's verb ("[blend] ...", "[open] ...").
//
// Concurrency: an OpenedModel is never written after open. A request reads the network weights and
// options only: inference runs with gradients off (a thread-local flag), the stage forward with
// training = false never touches the batch-norm running statistics, noise comes from a counter-based
// Philox keyed by the request's seed with its own offset tensor, and the pooled allocator is locked. So
// requests on one OpenedModel from several threads give the bytes of serial requests
// (tests/api/test_api_threads.cpp). On CUDA the model's device data is uploaded and waited for at open,
// and the sampling of concurrent requests takes turns on the GPU (model/infer/sampler.h says why); decoding,
// the foot fix and the outputs still run in parallel on the CPU (tests/cuda/test_cuda_api.cpp).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "api/output.h"
#include "model/train/training_run.h"

namespace sb::api {

// Bad input that is the caller's argument rather than a file's content (the API's bad-argument code).
class ArgumentError : public sb::Error {
 public:
  using sb::Error::Error;
};
// A bad --set / setting: the CLI turns it into a usage error (exit 2).
class SettingError : public ArgumentError {
 public:
  using ArgumentError::ArgumentError;
};
// The device asked for is not in this build or not on this machine (the API's device code).
class DeviceError : public sb::Error {
 public:
  using sb::Error::Error;
};

// Only the §9 inference and export options may be set on a trained model; values are validated as at
// training time. Throws SettingError ("[verb] --set NAME=VALUE: why").
void check_settings(const std::string& verb, const std::vector<std::string>& sets);

struct OpenedModel {
  model::Model model;  // the generator on `device`, everything else on the host
  Device device = Device::CPU;
  std::string path;  // the file (or the name given for a buffer): its base name goes into sidecars
  std::vector<std::pair<std::string, std::string>> overrides;  // options that differ from the stored ones
};

// Loads (file or image), checks and applies `sets` in order, checks skeleton_from against K, and moves
// the generator to `device`. Device::CUDA in a build without CUDA or on a machine without a usable GPU
// is a DeviceError ("[verb] device cuda: ...").
std::shared_ptr<const OpenedModel> open_model(const std::string& verb, const std::string& path,
                                              const std::vector<std::string>& sets, Device device = Device::CPU);
std::shared_ptr<const OpenedModel> open_model_bytes(const std::string& verb, const uint8_t* data, size_t size,
                                                    const std::string& name, const std::vector<std::string>& sets,
                                                    Device device = Device::CPU);
// Throws the DeviceError open_model would, before anything is loaded.
void check_device(const std::string& verb, Device device);

// --motion K: an index 0..K-1 or a clip name. Error: "[verb] motion 7 is not in MODEL (it has 2: a, b)".
int resolve_motion(const std::string& verb, const model::Model& m, const std::string& model_path,
                   const std::string& arg);

// One request's result. `record.map` points at `map`, so an Inference is not copied or moved.
struct Inference {
  Inference() = default;
  Inference(const Inference&) = delete;
  Inference& operator=(const Inference&) = delete;
  model::IdMap map;
  model::SampleResult sample;
  BuiltOutput built;
  OutputRecord record;
};

// blend: `map_arg` is the CLI's --map (the grammar, inline JSON, or a JSON file).
std::unique_ptr<Inference> blend(const OpenedModel& om, const std::string& map_arg, uint64_t seed);
// blend from soft weights (frames x K, row-major; rows normalised).
std::unique_ptr<Inference> blend_weights(const OpenedModel& om, const std::vector<double>& weights, int64_t frames,
                                         uint64_t seed);
// generate: motion k's constant map over `frames` (0: T_k). index/count: position in a series.
std::unique_ptr<Inference> generate(const OpenedModel& om, int motion, int64_t frames, uint64_t seed, int index = 0,
                                    int count = 1);
std::unique_ptr<Inference> reconstruct(const OpenedModel& om, int motion);

// The sidecar of an inference written as `files`.
std::string sidecar_of(const OpenedModel& om, const Inference& inf, const SidecarFiles& files);

// ---- training (model/train/training_run.h: the object `skelblend train` trains through) ----------------------
struct TrainRequest {
  std::vector<std::string> clips;  // PATH or PATH@FROM:TO, the CLI's cut syntax (frames at 30 fps or "2s")
  std::string output;              // the model file (and output + ".log.jsonl")
  std::string preset = "paper";    // as --preset
  std::vector<std::string> sets;   // "NAME=VALUE" as --set (iterations=N and seed=N too), after the preset
  Device device = Device::CPU;
  bool resume = false, force = false;  // as --resume, --force
  double checkpoint_minutes = 5;       // as --checkpoint-minutes
  bool lenient = false;                // as --lenient (clip reading)
  std::string skeleton, take;          // as --skeleton, --take: scene files' skeleton and take, every clip
};

// The request checked and the run prepared (outputs checked, clips loaded, trial save, log opened), ready
// for run(). A bad clip argument, preset, setting, checkpoint interval, or settings given with resume is
// an ArgumentError (SettingError for a setting: "[verb] setting NAME=VALUE: why"), an unavailable device
// a DeviceError; the run's own refusals are sb::Error ("[train] ...").
// One clip argument (its "[clip] ARG: ..." errors as ArgumentError) and the options of a preset and
// settings (SettingError), as prepare_training checks them: for callers that check as arguments come.
model::ClipSource training_clip(const std::string& arg);
model::Options training_options(const std::string& verb, const std::string& preset,
                                const std::vector<std::string>& sets);
std::unique_ptr<model::TrainingRun> prepare_training(const std::string& verb, const TrainRequest& request,
                                                     model::TrainingRun::NoteFn note = {});

}  // namespace sb::api
