// skelblend's embedding API for C++17: open a trained model once (a file or an image in memory), then
// ask it for blends (an id map in the CLI's grammar or JSON, or per-frame weights), variations (a
// motion and a seed) and reconstructions, and read the result back as local rotations (quaternions, or
// Euler angles in each joint's source order), root positions, contacts and BVH / sidecar text, the foot-
// fixed or the raw motion. The bytes are those of `skelblend blend|generate|reconstruct` for the same
// model, map and seed: the CLI runs on the same code (api/session.h). Training too: a Training trains a
// model on clips into a file, with the settings, checkpoints, log and resume of `skelblend train` (the
// same model bytes for the same seed and settings), a progress callback and cancellation. Errors are
// skelblend::Error with a Status and the message the CLI would print. A Model is safe to use from several
// threads at once; each request's result equals the serial one. Versioning and ABI: docs/api.md. Checked
// by tests/api/test_api.cpp and tests/api/test_api_train.cpp.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace skelblend {

// Same numbers as the C API's sb_status (include/skelblend/skelblend.h).
enum class Status : int {
  ok = 0,
  invalid_argument = 1,  // a null pointer, a bad setting, a weight table of the wrong size, a bad index
  io = 2,                // a file that cannot be read or written
  bad_model = 3,         // not a model file, truncated, damaged, newer
  bad_map = 4,           // the map does not parse or names no trained motion
  unknown_motion = 5,    // a motion index or name the model does not hold
  device = 6,            // the device asked for is not available in this build / on this machine
  internal = 7,          // anything else (a bug: please report it with the message)
  cancelled = 8,         // a training run was cancelled (its model is saved, resumable); C API only
};

class Error : public std::runtime_error {
 public:
  Error(Status s, const std::string& message) : std::runtime_error(message), status_(s) {}
  Status status() const { return status_; }

 private:
  Status status_;
};

// "0.1.0": the library's version (the project's).
std::string version();

// Where a model's generator runs. cuda needs a build with CUDA and a usable GPU (else Status::device);
// results come back to the host either way. The same seed gives the same bytes on the same device;
// cpu and cuda results differ by float rounding only.
enum class Device { cpu, cuda };
enum class Pose { fixed, raw };  // the foot-fixed motion (= raw when foot_fix=off) or the generator's own

struct Joint {
  std::string name;
  int parent = -1;                        // a lower index; -1 for the root
  std::array<double, 3> offset{0, 0, 0};  // metres (the root's: its rest position)
  std::string channel_order;              // the source rotation order, "ZYX", ...
};

// A motion's kept skeleton: the joints the model carries, in model order, and its contact joints.
struct Skeleton {
  std::vector<Joint> joints;
  std::vector<int> contacts;  // joint indices, in contact order
};

struct OpenOptions {
  Device device = Device::cpu;
  // §9 inference/export settings "NAME=VALUE", applied in order, as the CLI's --set (foot_fix=off, ...).
  std::vector<std::string> settings;
  // The model's name in messages and sidecars when opened from memory.
  std::string name = "<memory>";
};

namespace detail {
struct ModelImpl;
struct ResultImpl;
struct TrainingImpl;
}  // namespace detail

// One finished request. Cheap to copy (shared, immutable).
class Result {
 public:
  int frames() const;
  int joints() const;
  double frame_time() const;    // seconds per frame of the output
  int skeleton_motion() const;  // the trained motion whose skeleton and rig the output uses
  const Skeleton& skeleton() const;
  bool foot_fixed() const;  // whether the model's foot_fix setting applied the fix
  // frames x joints x 4 (w, x, y, z), local rotations (the root's global), row-major by frame.
  std::vector<double> quaternions(Pose pose = Pose::fixed) const;
  // frames x joints x 3, degrees in each joint's channel order (Skeleton::Joint::channel_order).
  std::vector<double> euler(Pose pose = Pose::fixed) const;
  // frames x 3, metres, world frame (+Y up).
  std::vector<double> root_positions(Pose pose = Pose::fixed) const;
  // contacts x frames: channel 0 of each contact entity as generated (> 0.5 is contact).
  std::vector<double> contacts() const;
  // The BVH file text (full source rig unless export_rig=kept, source units, the CLI's bytes).
  std::string bvh(Pose pose = Pose::fixed) const;
  // The contact CSV text (OUT.contacts.csv).
  std::string contacts_csv() const;
  // The sidecar JSON text; the file names (only their base names are recorded) are those it lists.
  std::string sidecar(const std::string& bvh_file, const std::string& contacts_file,
                      const std::string& raw_file = "") const;
  // Atomic writes that replace an existing file.
  void write_bvh(const std::string& path, Pose pose = Pose::fixed) const;
  void write_text(const std::string& path, const std::string& text) const;

 private:
  friend class Model;
  explicit Result(std::shared_ptr<const detail::ResultImpl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<const detail::ResultImpl> impl_;
};

class Model {
 public:
  static Model open(const std::string& path, const OpenOptions& options = {});
  // `data` holds `size` bytes of a model file (copied; the caller may free it after the call).
  static Model open_buffer(const void* data, size_t size, const OpenOptions& options = {});

  const std::string& id() const;  // the file's CRC-64, hex (recorded in sidecars)
  Device device() const;          // the device it was opened on
  std::vector<std::string> motions() const;
  // An index "0".."K-1" or a clip name; Status::unknown_motion otherwise.
  int find_motion(const std::string& name_or_index) const;
  int frames(int motion) const;         // T_k at the effective rate
  double frame_time(int motion) const;  // seconds per frame
  double fps(int motion) const { return 1.0 / frame_time(motion); }
  Skeleton skeleton(int motion) const;

  // The CLI's --map: grammar ("0:60,ramp:15,1:60", names or indices), inline JSON, or a .json file.
  Result blend(const std::string& map, uint64_t seed = 0) const;
  // weights: frames x motions, row-major, >= 0, normalised per frame.
  Result blend_weights(const std::vector<double>& weights, int64_t frames, uint64_t seed = 0) const;
  // frames = 0: the clip's own length.
  Result generate(int motion, int64_t frames = 0, uint64_t seed = 0) const;
  Result reconstruct(int motion) const;

 private:
  explicit Model(std::shared_ptr<const detail::ModelImpl> impl) : impl_(std::move(impl)) {}
  std::shared_ptr<const detail::ModelImpl> impl_;
};

// ---- training -----------------------------------------------------------------------------------

// After every training iteration.
struct TrainProgress {
  int group = 0, groups = 0;              // 1-based stage group, group count
  std::vector<int> stages;                // the group's 1-based stages
  int64_t iteration = 0, iterations = 0;  // iterations done in the group, per group
  int64_t done = 0;                       // iterations done by this run (since its start or resume)
  double fraction = 0;                    // of the whole training done (by cost)
  double eta_seconds = -1;                // estimated time left (< 0: not known yet)
  double iterations_per_second = 0;
  double critic = 0, gp = 0, adversarial = 0, contact = 0, reconstruction = 0;  // the iteration's losses
};

struct TrainOptions {
  std::string preset = "paper";       // paper | quick | ganimator (`skelblend train --preset`)
  std::vector<std::string> settings;  // "NAME=VALUE" as `--set`, applied in order after the preset:
                                      // iterations=300, seed=7, stages=2, ... (docs/options.md)
  Device device = Device::cpu;
  bool force = false;             // replace the model file and its log (else an existing one is an error)
  bool resume = false;            // continue the interrupted training stored in the model file (no settings then)
  double checkpoint_minutes = 5;  // a checkpoint every this many minutes too (0: only after each group)
  bool lenient = false;           // read clips leniently (`--lenient`: a short last frame, a wrong Frames: count)
  // FBX / glTF / Collada clips: the skeleton and the take to read from each (`--skeleton`, `--take`: a
  // name as `skelblend inspect` lists it, or a take's index); empty: the largest skeleton, the first take.
  std::string skeleton, take;
  std::function<void(const TrainProgress&)> progress;  // on the training thread; may call cancel()
  // What the CLI prints on stderr (clip warnings, the memory estimate, the run's summary).
  std::function<void(const std::string& text, bool warning)> message;
};

enum class TrainOutcome {
  trained,          // every group is trained and the model saved
  cancelled,        // cancel() stopped it after an iteration; the model is saved, resume continues it
  already_trained,  // resume found the model finished and left it alone
};

// One training run of `skelblend train CLIPS -o OUTPUT`: clips are paths with the CLI's cut syntax
// (walk.bvh@2s:8s, walk.bvh@60:240: frames at 30 fps, end exclusive). The outputs are OUTPUT and
// OUTPUT.log.jsonl, checked before any work as the CLI checks them; checkpoints are atomic. Errors
// (from run()): invalid_argument (a bad clip argument, preset or setting), device, io (a clip that cannot
// be read, an output that exists or cannot be written, a run that does not fit in memory), internal.
class Training {
 public:
  Training(std::vector<std::string> clips, std::string output, TrainOptions options = {});
  ~Training();
  Training(Training&&) noexcept;
  Training& operator=(Training&&) noexcept;
  // Checks, loads and trains (on the calling thread); once per Training.
  TrainOutcome run();
  // From any thread, before or during run(): stop after the iteration under way and save the model
  // resumable (before run(), that is after its first iteration), as Ctrl-C does to `skelblend train`.
  void cancel();
  // Where the saved model stands after run(): the 1-based group and the iterations done in it (groups + 1
  // and 0 once every group is trained).
  int group() const;
  int64_t iteration() const;

 private:
  std::unique_ptr<detail::TrainingImpl> impl_;
};

// Training(clips, output, options).run().
TrainOutcome train(const std::vector<std::string>& clips, const std::string& output, const TrainOptions& options = {});

}  // namespace skelblend
