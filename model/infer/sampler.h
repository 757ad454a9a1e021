// Inference (SPEC §9): one forward pass through the pyramid for an id map (generate: a constant map;
// blend: a composed map; reconstruct: z* with motion k's map), and the decoding of the result back to a
// motion on a trained skeleton for export. The pyramid runs on the generator's device (to_device): the
// noise, the id maps and their resampling are made there, and only the output comes back to the host.
// Checked by tests/tools/test_cli_inference.cpp and, on CUDA, tests/cuda/test_cuda_api.cpp.
#pragma once
#include <Eigen/Dense>
#include <string>

#include "io/export.h"
#include "io/features.h"
#include "model/infer/idmap.h"
#include "model/file/model_file.h"

namespace sb::model {

struct SampleResult {
  Eigen::MatrixXd features;  // C x T_out, the raw generator output at 30 fps
  std::vector<int64_t> levels;
  int dominant = 0;  // motion weighted most at frame 0 (root start, skeleton)
};

// Moves an inference model's generator and z* to `device`, uploads the device copies of its conv
// topologies' neighbour lists (otherwise made lazily by the first request) and waits for every copy, so
// requests from any thread (each on its own CUDA stream) find them complete.
void to_device(Model& m, Device device);

// The map context of a model (K, clip names) for the map parser.
MapContext map_context(const Model& m);
// Generate or blend: T_out = map.frames; noise seeded by `seed` (SPEC §9 infer_noise). On CUDA, calls
// from several threads take turns for the pyramid (sampler.cpp, GpuTurn, says why).
SampleResult sample(Model& m, const IdMap& map, uint64_t seed);
// The z* reconstruction of motion k (T_k frames).
SampleResult reconstruct(Model& m, int k);

struct DecodedOutput {
  int skeleton_motion = 0;  // whose skeleton and rig the output uses (skeleton_from)
  io::DecodedMotion decoded;
};
// Features -> local rotations and the root trajectory, root integrated from begin_{k0} (root_start).
DecodedOutput decode_output(const Model& m, const SampleResult& r);
// The BVH of a decoded output with the model's export options (export_rig, dropped_pose, export_units).
io::BvhData export_output(const Model& m, const DecodedOutput& d, const io::Motion& motion, const std::string& path);

}  // namespace sb::model
