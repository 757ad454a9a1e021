// skelblend's embedding API for C++17: open a trained model once (a file or an image in memory), then
// ask it for blends (an id map in the CLI's grammar or JSON, or per-frame weights), variations (a
// motion and a seed) and reconstructions, and read the result back as local rotations (quaternions, or
// Euler angles in each joint's source order), root positions, contacts and BVH / sidecar text, the foot-
// fixed or the raw motion. The bytes are those of `skelblend blend|generate|reconstruct` for the same
// model, map and seed: the CLI runs on the same code (api/session.h). Errors are skelblend::Error with a
// Status and the message the CLI would print. A Model is safe to use from several threads at once;
// each request's result equals the serial one. Versioning and ABI: docs/api.md. Checked by
// tests/api/test_api.cpp.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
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

}  // namespace skelblend
