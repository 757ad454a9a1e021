// Writing a motion as one binary glTF 2.0 file (.glb): the BVH hierarchy the exporter made (io/export.h,
// the full source rig or the kept joints) as a node tree with the joints' names and rest offsets, End
// Sites as leaf nodes, the motion as one animation with a rotation channel per joint and a translation
// channel per joint with position channels, sampled on a time accessor at the motion's frame time
// (LINEAR, one key per frame). Positions in metres and +Y up, as glTF requires; per-frame foot contacts
// go into the animation's extras, the sidecar's facts into asset.extras. Nothing here touches the file
// system (callers stage the bytes in an io::OutputSet). Checked by tests/io/test_gltf_writer.cpp
// (structure against the glTF validator's rules, Assimp read-back, same world positions as the BVH) and
// tests/tools/test_view.cpp (three.js GLTFLoader in headless Chromium).
#pragma once
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "io/bvh.h"
#include "io/json.h"
#include "io/motion.h"

namespace sb::io {

struct GltfOptions {
  double metres_per_unit = 1.0;                      // the BVH's unit in metres (glTF is in metres)
  Eigen::Matrix3d up = Eigen::Matrix3d::Identity();  // the BVH's frame -> +Y up (SourceRig::up)
  std::string animation = "motion";                  // the animation's name
  json::Value asset_extras;                          // asset.extras (an object; null: none)
  // Per-frame contact values (frames x names, row-major): animations[0].extras.contacts.
  std::vector<std::string> contact_names;
  std::vector<double> contacts;
};

// The .glb bytes. Throws sb::Error "[gltf] PATH: problem" (PATH is bvh.path) for a motion glTF cannot hold
// (no frames, a non-positive frame time, more than 4 GiB).
std::string format_glb(const BvhData& bvh, const GltfOptions& opt = {});

// GltfOptions::metres_per_unit for a BVH exported from `rig` (io/export.h) in source units (metres = false)
// or metres: a BVH source's unit in metres (its unit scale); for an FBX/glTF/Collada source (a joint with a
// scene_rest) 1, its numbers being the file's own metres as io/scene_reader.h read them, so the output
// lands on the file's rig at its size even where the unit rule scaled the clip for the model.
double gltf_metres_per_unit(const SourceRig& rig, bool metres);

// Whether a path ends in ".glb" (any case).
bool is_glb_path(const std::string& path);

}  // namespace sb::io
