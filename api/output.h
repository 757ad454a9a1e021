// The pure half of an inference output (SPEC §9 "Outputs of one command"): decoding a sampled result,
// the foot fix (unless foot_fix=off), the BVH of the fixed and of the raw motion, the contact CSV and the
// sidecar JSON, all as values in memory. Nothing here touches the file system: the CLI
// (tools/output_writer) and the embedding API (api/session, include/skelblend) decide where the texts go,
// so both produce the same bytes from the same model, map and seed. Nothing built depends on the time,
// the host or a directory. Checked by tests/api/test_api.cpp (API = CLI bytes) and
// tests/tools/test_cli_inference.cpp (the files the CLI writes).
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "io/bvh.h"
#include "model/file/model_file.h"
#include "model/infer/foot_fix.h"
#include "model/infer/idmap.h"
#include "model/infer/sampler.h"
#include "model/infer/transition_smooth.h"

namespace sb::api {

// What the sidecar records about how an output came about.
struct OutputRecord {
  std::string verb;
  std::string model_path;  // only its file name goes into the sidecar
  const model::IdMap* map = nullptr;
  std::optional<uint64_t> seed;                                          // none for reconstruct (z* is fixed)
  std::optional<int> motion;                                             // generate / reconstruct
  int index = 0, count = 1;                                              // position in a generate --count series
  std::vector<std::pair<std::string, std::string>> inference_overrides;  // options changed on this command
};

// A sampled result decoded on its skeleton, and foot-fixed when the model's options say so.
struct BuiltOutput {
  model::DecodedOutput decoded;  // the raw generator output (rotations, root, contacts)
  io::Motion final_motion;       // = decoded.decoded.motion unless the foot fix ran
  bool foot_fixed = false;
  model::FootFixReport report;
  // The transition smoothing, run before the foot fix (empty when off or with no switch).
  bool smoothing_on = false;
  double smoothing_target = 0;  // m/frame^3
  std::vector<model::TransitionSmoothWindow> smoothing;
  const model::TrainedMotion& motion_of(const model::Model& m) const { return m.motions[decoded.skeleton_motion]; }
};
// switches: the map's switch points (IdMap::switch_points), where the transition smoothing looks.
BuiltOutput build_output(const model::Model& m, const model::SampleResult& r, const std::vector<double>& switches = {});
// The 99th percentile of |third difference| (m/frame^3) over every frame and joint of the model's training
// clips (eval's source_p99 of a blend of all of them): half of it is the jerk the foot fix always allows.
double training_jerk_p99(const model::Model& m);

// The BVH of the final (raw = false) or the unfixed (raw = true) motion with the model's export options;
// `path` only names the output in messages.
io::BvhData output_bvh(const model::Model& m, const BuiltOutput& b, bool raw, const std::string& path);

// Channel 0 of each contact entity as the generator produced it (before any fix): "frame,NAME,..." rows.
std::string contacts_csv(const model::Model& m, const BuiltOutput& b);

// The file names the sidecar lists (their base names are recorded; raw empty without --keep-raw).
struct SidecarFiles {
  std::string bvh, csv, raw;
};
// The sidecar text (2-space indented JSON and a final newline).
std::string sidecar_json(const model::Model& m, const model::SampleResult& r, const BuiltOutput& b,
                         const OutputRecord& rec, const SidecarFiles& files);

}  // namespace sb::api
